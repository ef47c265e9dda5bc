"""The reproduction report: structure, self-containment, and every row recomputed from results.json."""

import base64
import json
import re

import numpy as np
import pytest

from app.cli import main
from app.reproduce import OPERATIONS, default_recordings, evaluate, paper_values, reproduce, resolve
from app.reproduce.html import format_number


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduction")
    assert main(["reproduce", "--out", str(out), "--quick"]) == 0
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    page = (out / "index.html").read_text(encoding="utf-8")
    return out, results, page


def test_the_command_writes_both_files(report):
    """`python -m app reproduce --quick` writes a whole page and results.json; the function returns the same."""
    out, results, page = report
    assert results["quick"] is True and results["command"].endswith("--quick")
    assert page.startswith("<!DOCTYPE html>") and page.rstrip().endswith("</html>")
    assert reproduce.__module__ == "app.reproduce.report"
    assert sorted(p.name for p in out.iterdir()) == ["index.html", "results.json"]  # atomic: no parts left


def test_every_row_is_recomputed_from_results_json(report):
    """Each row's 'ours' and 'paper' follow from the numbers it names, by the operation it names."""
    _, results, _ = report
    rows = [row for table in results["tables"] for row in table["rows"]]
    assert len(rows) > 100
    for row in rows:
        assert row["op"] in OPERATIONS
        ours = evaluate(row["op"], [resolve(results["measured"], path) for path in row["ours_from"]])
        assert ours == pytest.approx(row["ours"], rel=1e-12, abs=0), row
        if row["paper_from"]:
            paper = evaluate(row["op"], [results["paper"][key]["value"] for key in row["paper_from"]])
            assert paper == pytest.approx(row["paper"], rel=1e-12), row
        else:
            assert row["paper"] is None


def test_the_papers_values_are_cited_and_all_used(report):
    """Every typed-in number carries its table and row, and some row compares against it."""
    _, results, _ = report
    used = {key for table in results["tables"] for row in table["rows"] for key in row["paper_from"]}
    for key, value in paper_values().items():
        cited = results["paper"][key]
        assert cited["value"] == value.value and cited["source"][:3] in ("000", "001") and cited["row"]
        if not key.startswith("p000.jerk."):  # the jerk's orders of magnitude are quoted by a claim
            assert key in used, key


def test_the_required_tables_and_figures_are_present(report):
    """Both papers' tables, the claims and the figures the issue asks for."""
    _, results, _ = report
    tables = {table["id"] for table in results["tables"]}
    assert {
        "p000-table1",
        "p000-table2",
        "p000-table3",
        "p000-table3-one-n",
        "p000-jerk",
        "p000-control-points",
        "p001-table1",
        "p001-fig5",
        "p001-settings",
    } <= tables
    figures = {figure["id"] for figure in results["figures"]}
    assert {
        "stiffness-tolerance",
        "table1",
        "table3",
        "control-points",
        "j1-n",
        "orientation",
        "jerk",
        "fig5",
        "fig6",
        "dsj",
    } <= figures
    for claim in results["claims"]:
        assert claim["verdict"] in ("reproduced", "partly", "not reproduced")
        if claim["verdict"] != "reproduced":
            assert claim["explanation"].endswith(".")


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
        assert row["ours"] == row["paper"]


def test_peak_speed_matches_an_independent_computation(report):
    """Table II's demonstrated peak speed equals numpy's central differences on the CSV itself."""
    _, results, _ = report
    data = np.loadtxt(default_recordings() / "obstacle_course_synthetic.csv", delimiter=",", skiprows=1)
    speed = np.linalg.norm(np.gradient(data[:, 1:4], data[:, 0], axis=0), axis=1)
    assert results["measured"]["p000"]["table2"]["original"]["peak_speed"] == pytest.approx(speed.max(), rel=1e-12)
