"""The reproduction report as users read it (docs/reproduction, the committed full run, which
tests/unit/test_reproduce_provenance.py holds to the current code): structure, self-containment,
verdicts that can fail, and numbers recomputed independently of the production code. The command
itself runs in tests/integration/test_reproduce_command.py."""

import base64
import copy
import json
import os
import re
from pathlib import Path

import numpy as np
import pytest

from app.reproduce import VERDICTS, build_claims, default_recordings, paper_values, resolve
from app.reproduce.html import format_number
from app.reproduce.spline_experiments import pick_and_place_input
from tests.conftest import lsq_deviations

PAPERS = Path(os.environ.get("EMG_STUDIO_PAPERS", "/work/shared/papers"))
# The operations a row may name, written out here rather than taken from the production table.
_OPS = {
    "value": lambda a: a,
    "cm": lambda a: a * 100.0,
    "mm": lambda a: a * 1000.0,
    "ms": lambda a: a * 1000.0,
    "percent_change": lambda a, b: (b / a - 1.0) * 100.0,
    "ratio": lambda a, b: a / b,
    "log10_ratio": lambda a, b: np.log10(a) - np.log10(b),
}


REPORT = Path(__file__).resolve().parents[2] / "docs" / "reproduction"


def read_report(out: Path) -> tuple[Path, dict, str]:
    """A report folder's results.json (parsed) and index.html."""
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    return out, results, (out / "index.html").read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def report():
    return read_report(REPORT)


def _claim(claims: list[dict], source: str, fragment: str) -> dict:
    matches = [c for c in claims if c["source"] == source and fragment in c["quote"]]
    assert len(matches) == 1, (source, fragment, [c["quote"] for c in claims if c["source"] == source])
    return matches[0]


def _normalized(text: str) -> str:
    return re.sub(r"\s+", " ", text).strip()


def test_every_row_is_recomputed_from_results_json(report):
    """Each cell follows from the numbers it names by the operation it names, recomputed with this test's own ops."""
    check_rows(report[1])


def check_rows(results: dict) -> None:
    """Every row of a report's tables recomputed from the numbers it names with this module's own ops."""
    rows = [row for table in results["tables"] for row in table["rows"]]
    assert len(rows) > 200
    for row in rows:
        values = [resolve(results["measured"], path) for path in row["ours_from"]]
        if any(v is None for v in values):
            assert row["ours"] is None, row
        else:
            assert _OPS[row["op"]](*values) == pytest.approx(row["ours"], rel=1e-9, abs=1e-300), row
        if row["paper_from"]:
            theirs = [results["paper"][key]["value"] for key in row["paper_from"]]
            assert _OPS[row["paper_op"]](*theirs) == pytest.approx(row["paper"], rel=1e-9), row
        else:
            assert row["paper"] is None


def test_the_papers_values_are_cited_and_used(report):
    """Every typed-in number carries its table and row, and some row compares against it."""
    _, results, _ = report
    used = {key for table in results["tables"] for row in table["rows"] for key in row["paper_from"]}
    for key, value in paper_values().items():
        cited = results["paper"][key]
        assert cited["value"] == value.value and cited["source"][:3] in ("000", "001") and cited["row"]
        if not key.startswith("p000.jerk."):  # the jerk's orders of magnitude are quoted by a claim
            assert key in used, key


@pytest.mark.skipif(not PAPERS.is_dir(), reason="the papers' text is not on this machine")
def test_every_quote_is_in_its_paper(report):
    """Each claim's quote appears verbatim (up to white space) in the paper it is attributed to."""
    _, results, _ = report
    texts = {p.name[:3]: _normalized(p.read_text(encoding="utf-8")) for p in PAPERS.glob("00*.txt")}
    for claim in results["claims"]:
        assert _normalized(claim["quote"]) in texts[claim["paper"]], claim["quote"]


@pytest.mark.skipif(not PAPERS.is_dir(), reason="the papers' text is not on this machine")
def test_table1_delta_is_the_papers_printed_column(report):
    """The paper's Delta % in Table I rows is the printed column, read here from the paper's text."""
    _, results, _ = report
    text = next(PAPERS.glob("000_*.txt")).read_text(encoding="utf-8")
    block = text[text.index("TABLE I PAV") :]
    rows = re.findall(r"^([1-7])\t(\S+)\t(\S+)\t(\S+)\t(\S+)\t(\S+)\t(\S+)$", block, re.M)[:7]
    assert len(rows) == 7
    cells = {
        (row["row"], row["column"]): row["paper"] for table in results["tables"] if table["id"] == "p000-table1"
        for row in table["rows"]
    }  # fmt: skip
    for joint, *columns in rows:
        assert cells[(f"joint {joint}", "PAV tracking error, Delta")] == pytest.approx(float(columns[2]))
        assert cells[(f"joint {joint}", "PAV torque, Delta")] == pytest.approx(float(columns[5]))
        assert cells[(f"joint {joint}", "PAV torque without gravity, tau - g(q), Delta")] == pytest.approx(
            float(columns[5])
        )


def test_tables_figures_and_verdicts_are_complete(report):
    """Both papers' tables and figures; every figure captioned beyond its title; every claim explained."""
    _, results, _ = report
    tables = {table["id"] for table in results["tables"]}
    assert {"p000-table1", "p000-table2", "p000-table3", "p000-table3-one-n", "p000-jerk", "p000-pick-and-place",
            "p000-constraint-types", "p000-two-way", "p001-table1", "p001-fig5", "p001-fig3", "p001-convexity",
            "p001-vibration", "p001-settings"} <= tables  # fmt: skip
    figures = {figure["id"]: figure for figure in results["figures"]}
    assert {"stiffness-tolerance", "table1", "table3", "pick-and-place", "two-way", "orientation", "jerk", "fig2",
            "fig3", "fig5", "fig6", "dsj", "vibration"} <= set(figures)  # fmt: skip
    for figure in figures.values():
        assert len(figure["caption"]) > 80 and figure["caption"].endswith("."), figure["id"]
    for claim in results["claims"]:
        assert claim["verdict"] in VERDICTS
        assert claim["explanation"].endswith("."), claim
    assert {c["verdict"] for c in results["claims"]} >= {"reproduced", "not testable in simulation"}


def test_contradicting_numbers_turn_verdicts(report):
    """Fed numbers that contradict a claim, its verdict is no longer 'reproduced'."""
    _, results, _ = report
    measured = copy.deepcopy(results["measured"])
    one = measured["p000"]["table3_one_n"]
    one["constrained_rho"]["J2"] = one["constrained_double_rho"]["J2"] = one["smoothing"]["J2"]  # the old ties
    one["constrained_half_rho"]["J1"] = 2 * one["constrained_rho"]["J1"]  # the old reversal
    tf = measured["p001"]["target_following"]
    tf["lqt"]["with_tremor"]["dsj_phase_printed"] = 10 * tf["gn"]["with_tremor"]["dsj_phase_printed"]
    for entry in measured["p001"]["fig3"]:
        entry["velocity_min_over_peak"] = 0.0  # never reverses
    measured["p000"]["stiffness"]["semg_correlation"] = 1.0
    claims = build_claims(measured)
    assert _claim(claims, "Sec. VI-B, Table III", "J_2 becomes larger")["verdict"] != "reproduced"
    assert _claim(claims, "Sec. VI-B, Table III", "approximation error grows")["verdict"] != "reproduced"
    assert _claim(claims, "Sec. IV-C, Table I", "improvement in smoothness")["verdict"] == "not reproduced"
    assert _claim(claims, "Sec. III, Fig. 3", "changes its sign")["verdict"] == "not reproduced"
    semg = _claim(claims, "Sec. V-A, Fig. 12", "adequately modulate")
    assert semg["verdict"] == "not testable in simulation"  # by construction, whatever the numbers say


def test_the_page_is_self_contained_and_shows_every_row(report):
    """No external resource; every figure is an inlined PNG; every 'ours' number appears as printed."""
    _, results, page = report
    assert not re.search(r"(src|href)\s*=\s*['\"]?(https?:)?//", page)
    images = re.findall(r"data:image/png;base64,([A-Za-z0-9+/=]+)", page)
    assert len(images) == len(results["figures"])
    for data in images:
        assert base64.b64decode(data)[:8] == b"\x89PNG\r\n\x1a\n"
    for table in results["tables"]:
        for row in table["rows"]:
            assert f"<span class='ours'>{format_number(row['ours'])}</span>" in page


def test_lqt_weights_are_the_papers_per_scenario(report):
    """Center reaching runs c2 = 0.02, target following c2 = 0.14 (paper 001 Sec. IV-B, IV-C)."""
    _, results, _ = report
    rows = next(t for t in results["tables"] if t["id"] == "p001-settings")["rows"]
    for row in rows:
        if row["paper_from"]:
            assert row["ours"] == row["paper"]


def test_table2_matches_numpy_on_the_csv(report):
    """Table II's demonstrated peak speed and the path length equal numpy's on the CSV itself."""
    _, results, _ = report
    data = np.loadtxt(default_recordings() / "obstacle_course_synthetic.csv", delimiter=",", skiprows=1)
    speed = np.linalg.norm(np.gradient(data[:, 1:4], data[:, 0], axis=0), axis=1)
    original = results["measured"]["p000"]["table2"]["original"]
    assert original["peak_speed"] == pytest.approx(speed.max(), rel=1e-12)
    assert original["path_length_m"] == pytest.approx(np.sum(np.linalg.norm(np.diff(data[:, 1:4], axis=0), axis=1)))


def test_pick_and_place_j1_sweep_matches_scipy(report):
    """Fig. 5's J1 against N + 1 equals scipy's least-squares spline on the same stand-in input."""
    _, results, _ = report
    sweep = results["measured"]["p000"]["pick_and_place"]["j1_against_n"]
    u, q, _ = pick_and_place_input()
    first = sweep["J1"][0]
    for count, j1 in list(zip(sweep["n_control_points"], sweep["J1"], strict=True))[::10]:
        expected = float(np.sum(lsq_deviations(u, q, count) ** 2))
        # Near interpolation (N + 1 -> 145) the normal equations are ill-conditioned: compare against J1(4) there.
        tolerance = {"rel": 1e-6} if count <= 120 else {"abs": 1e-5 * first}
        assert j1 == pytest.approx(expected, **tolerance), count


def test_convexity_follows_the_closed_form(report):
    """c''(s_bar) by differences equals 2 (1 - d) for a point d r along the normal (arc-length curve)."""
    _, results, _ = report
    for point in results["measured"]["p001"]["convexity"]["points"]:
        assert point["cost_second_derivative"] == pytest.approx(2 * (1 - point["deviation_over_radius"]), abs=0.08)
