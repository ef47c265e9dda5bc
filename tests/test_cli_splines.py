"""The spline options of the command line: --control-points, --tangent, --cylinder-along, --semg-alignment."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from app.cli import main
from app.io import demonstration_csv

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture()
def demo_file(tmp_path, course_demo):
    path = tmp_path / "demo.csv"
    path.write_text(demonstration_csv(course_demo))
    return path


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
def test_bad_spline_options_exit_nonzero_with_one_line(demo_file, args, message):
    """A bad value: non-zero exit status and one line naming the valid ones."""
    proc = subprocess.run(
        [sys.executable, "-m", "app", "optimize", str(demo_file), *args], capture_output=True, text=True, cwd=ROOT
    )
    assert proc.returncode != 0
    assert message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_semg_alignment_is_accepted(demo_file, tmp_path):
    """--semg-alignment causal is a valid option of optimize."""
    assert _report(demo_file, tmp_path, "--semg-alignment", "causal")["feasible"]
