"""The command line of docs/cli.md."""

import csv
import json

import numpy as np
import pytest
from support import ROOT, demonstration_file, run_app, run_cli

from app.cli import main
from app.io import demonstration_csv
from app.splines import Demonstration
from app.synthetic import tilted_welding


@pytest.fixture()
def demo_file(tmp_path, course_demo):
    return demonstration_file(tmp_path, course_demo)


def _read_csv(path):
    with open(path) as handle:
        rows = list(csv.reader(handle))
    return rows[0], np.array(rows[1:], dtype=float)


def test_optimize_writes_contract_csv_and_report(demo_file, tmp_path, course_demo):
    """The CSV has the contract's columns and stays inside the tolerance; the report has its keys."""
    out, report = tmp_path / "traj.csv", tmp_path / "report.json"
    assert main(["optimize", str(demo_file), "--out", str(out), "--report", str(report), "--constraint", "ball"]) == 0
    header, body = _read_csv(out)
    assert header == ["t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az"] + [f"q{k}" for k in range(1, 8)]
    np.testing.assert_allclose(body[:, 0], course_demo.t)
    from app.robot import PandaModel

    model = PandaModel()
    for row in body[::97]:  # the joint columns put the Panda's tool on the trajectory
        np.testing.assert_allclose(model.tool_pose(row[10:17])[0], row[1:4], atol=1e-4)
    rho = course_demo.position_tolerance(__import__("app.splines", fromlist=["x"]).OptimizationConfig())
    dev = np.linalg.norm(body[:, 1:4] - course_demo.position, axis=1)
    assert np.all(dev <= rho * (1 + 1e-6))
    data = json.loads(report.read_text())
    for key in (
        "degree",
        "knots",
        "control_points",
        "n_samples",
        "n_control_points",
        "lambda",
        "constraint",
        "J1",
        "J2",
        "max_violation_ratio",
        "feasible",
        "search_seconds",
        "solve_seconds",
        "solver",
    ):
        assert key in data
    assert data["degree"] == 3 and data["constraint"] == "ball" and data["feasible"] is True
    assert len(data["knots"]) == data["n_control_points"] + 4
    assert data["n_samples"] == course_demo.n_samples


def test_rate_option_resamples_and_orientation_adds_columns(tmp_path):
    """--rate gives evenly spaced rows over the demonstration; orientation adds quaternion and omega."""
    w = tilted_welding(n_samples=600, duration=6.0, seed=4)
    path = tmp_path / "tilt.csv"
    path.write_text(demonstration_csv(Demonstration(w.t, w.position, w.quaternion, w.stiffness)))
    out, report = tmp_path / "traj.csv", tmp_path / "r.json"
    assert main(["optimize", str(path), "--out", str(out), "--rate", "50", "--report", str(report)]) == 0
    header, body = _read_csv(out)
    assert header[10:17] == ["qw", "qx", "qy", "qz", "wx", "wy", "wz"] and header[17:] == [f"q{k}" for k in range(1, 8)]
    np.testing.assert_allclose(np.diff(body[:, 0]), 0.02, atol=1e-9)
    assert body[0, 0] == w.t[0] and body[-1, 0] <= w.t[-1]
    np.testing.assert_allclose(np.linalg.norm(body[:, 10:14], axis=1), 1.0, atol=1e-12)
    assert "orientation" in json.loads(report.read_text())


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--rho-min", "0.03"], "rho_min (0.03 m) must not be larger than rho_max"),
        (["--constraint", "cube"], "valid constraints are: box, ball, cylinder"),
    ],
)
def test_bad_parameters_exit_nonzero_with_one_line(demo_file, args, message):
    """Bad input: non-zero exit status and a single line on stderr."""
    proc = run_cli("optimize", str(demo_file), *args)
    assert proc.returncode != 0
    assert message in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("", "empty"),
        ("t,x,y\n0,1,2\n", "missing column(s) z"),
        ("t,x,y,z\n0,0,0,0\n1,1,1,1\n2,2,2,2\n", "at least 4 samples"),
        ("t,x,y,z,stiffness\n0,0,0,0,0\n1,1,nan,1,0\n2,2,2,2,0\n3,3,3,3,0\n", "NaN or inf"),
        ("t,x,y,z,stiffness\n0,0,0,0,0\n1,1,1,1,0\n1,2,2,2,0\n3,3,3,3,0\n", "strictly increasing"),
        ("t,x,y,z\n0,0,a,0\n", "not a number"),
    ],
)
def test_bad_files_exit_nonzero_with_one_line(tmp_path, content, message):
    """Unreadable demonstrations give a one-line message naming the problem."""
    path = tmp_path / "bad.csv"
    path.write_text(content)
    proc = run_cli("optimize", str(path))
    assert proc.returncode != 0
    assert message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_negative_lambda_is_refused_by_the_parser(demo_file):
    """The parser rejects lambda < 0 in one line that names the valid range."""
    proc = run_cli("optimize", str(demo_file), "--lambda", "-1")
    assert proc.returncode != 0 and "lambda must be in [0, 1000]" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_calibrate_stiffness_and_optimize_with_semg(tmp_path):
    """calibrate -> stiffness -> optimize --semg on the shipped synthetic recordings."""
    rec = ROOT / "recordings"
    cal, stiff, report = tmp_path / "cal.json", tmp_path / "stiff.csv", tmp_path / "r.json"
    assert main(["calibrate", str(rec / "mvc_calibration_synthetic_semg.csv"), "--out", str(cal)]) == 0
    data = json.loads(cal.read_text())
    assert set(data) >= {"e_max", "channels", "rate_hz", "windows"} and data["channels"] == 8
    assert len(data["windows"]) == 3
    semg = rec / "obstacle_course_synthetic_semg.csv"
    assert main(["stiffness", str(semg), "--calibration", str(cal), "--out", str(stiff), "--rate", "100"]) == 0
    header, body = _read_csv(stiff)
    assert header == ["t", "sigma"] and np.allclose(np.diff(body[:, 0]), 0.01)
    demo = rec / "obstacle_course_synthetic.csv"
    args = ["optimize", str(demo), "--semg", str(semg), "--calibration", str(cal), "--report", str(report)]
    assert main(args) == 0
    assert json.loads(report.read_text())["feasible"] is True


def test_semg_without_calibration_is_refused(tmp_path):
    """--semg needs --calibration: a one-line message, non-zero exit."""
    rec = ROOT / "recordings"
    proc = run_cli(
        "optimize",
        str(rec / "obstacle_course_synthetic.csv"),
        "--semg",
        str(rec / "obstacle_course_synthetic_semg.csv"),
    )
    assert proc.returncode != 0 and "--semg and --calibration go together" in proc.stderr


def test_guide_writes_log_and_report(tmp_path, demo_file):
    """guide writes a log CSV and a report with the contract's keys, also on an optimized path."""
    report_path = tmp_path / "opt.json"
    assert main(["optimize", str(demo_file), "--report", str(report_path)]) == 0
    log, report = tmp_path / "log.csv", tmp_path / "g.json"
    args = [
        "guide",
        "--scenario",
        "target-following",
        "--method",
        "vm",
        "--path",
        str(report_path),
        "--out",
        str(log),
        "--report",
        str(report),
        "--duration",
        "2",
    ]
    assert main(args) == 0
    data = json.loads(report.read_text())
    for key in ("dsj_phase", "dsj_position", "mean_error_m", "max_phase_rate", "duration_s"):
        assert key in data and np.isfinite(data[key])
    header, body = _read_csv(log)
    assert header[:4] == ["t", "s", "s_dot", "s_ddot"] and len(body) == 2000


def test_guide_writes_null_for_figures_that_do_not_apply(tmp_path):
    """Target following never nears an EDS: its near-EDS figures are null in valid JSON, exit 0."""
    report = tmp_path / "g.json"
    args = ["guide", "--scenario", "target-following", "--method", "gn", "--duration", "2"]
    assert main([*args, "--out", str(tmp_path / "g.csv"), "--report", str(report)]) == 0
    data = json.loads(report.read_text())
    assert data["near_eds_fraction"] == 0.0 and data["force_angle_rate_p95_near_eds"] is None


def test_serve_passes_its_options_to_the_server():
    """`python -m app serve --help` is the server's own help (the same as server.py); in a process of its own,
    the smoke test of `python -m app` itself (the other command-line tests call app.cli.main in this one)."""
    proc = run_app("serve", "--help")
    assert proc.returncode == 0 and "--recordings" in proc.stdout and "--viser-port" in proc.stdout
