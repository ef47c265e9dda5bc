"""The spline options of the command line: --control-points, --tangent, --cylinder-along, --semg-alignment."""

import json

import pytest
from support import demonstration_file

from app.cli import main


@pytest.fixture()
def demo_file(tmp_path, course_demo):
    return demonstration_file(tmp_path, course_demo)


def _report(demo_file, tmp_path, *options):
    report = tmp_path / "report.json"
    assert main(["optimize", str(demo_file), "--report", str(report), "--no-joints", *options]) == 0
    return json.loads(report.read_text())


def test_control_points_minimal_reports_both_counts_and_both_metrics(demo_file, tmp_path):
    """--control-points minimal: N + 1 <= Alg. 1's, both in the report, with the metrics of Alg. 1's spline."""
    paper = _report(demo_file, tmp_path, "--constraint", "ball")
    minimal = _report(demo_file, tmp_path, "--constraint", "ball", "--control-points", "minimal")
    assert paper["n_control_points_paper"] == paper["n_control_points"]
    assert minimal["n_control_points_paper"] == paper["n_control_points"]
    assert minimal["n_control_points"] <= minimal["n_control_points_paper"]
    assert minimal["paper"]["n_control_points"] == paper["n_control_points"]
    assert minimal["paper"]["J2"] == pytest.approx(paper["J2"], rel=1e-9)
    assert minimal["feasible"] and minimal["max_violation_ratio"] <= 1 + 1e-6
    assert set(minimal["metrics"]) == {"demonstration", "optimized", "paper"}


def test_tangent_and_cylinder_along_reach_the_report(demo_file, tmp_path):
    """--tangent paper and --cylinder-along 2 are the ones used."""
    report = _report(demo_file, tmp_path, "--tangent", "paper", "--cylinder-along", "2")
    assert report["tangent"] == "paper" and report["cylinder_along"] == 2.0
    assert report["feasible"]
    assert _report(demo_file, tmp_path)["tangent"] == "smooth"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--control-points", "fewest"], "paper | minimal"),
        (["--tangent", "raw"], "smooth | paper"),
        (["--cylinder-along", "0"], "cylinder_along must be in (0, 100]"),
        (["--semg-alignment", "ahead"], "centred | causal"),
    ],
)
def test_bad_spline_options_exit_nonzero_with_one_line(demo_file, args, message, capsys):
    """A bad value: non-zero exit status and one line naming the valid ones (in process: argparse exits)."""
    try:
        code = main(["optimize", str(demo_file), *args])
    except SystemExit as exit_:
        code = exit_.code
    assert code not in (0, None)
    stderr = capsys.readouterr().err
    assert message in stderr and len(stderr.strip().splitlines()) == 1, stderr


def test_semg_alignment_is_accepted(demo_file, tmp_path):
    """--semg-alignment causal is a valid option of optimize."""
    assert _report(demo_file, tmp_path, "--semg-alignment", "causal")["feasible"]
