"""Robot-ready exports from the command line: --time-law, --speed, --place, --out .mcap."""

import io
import json
from pathlib import Path

import numpy as np
import pytest
from support import ROOT, run_cli

from app.io import read_trajectory_mcap

DEMO = ROOT / "recordings" / "obstacle_course_synthetic.csv"


def _optimize(*args, cwd=ROOT):
    return run_cli("optimize", str(DEMO), *args, cwd=cwd)


def _csv(path: Path) -> dict[str, np.ndarray]:
    text = path.read_text()
    header = text.split("\n", 1)[0].split(",")
    values = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1)
    return {name: values[:, k] for k, name in enumerate(header)}


def test_constant_speed_export_and_its_report(tmp_path):
    """--time-law constant-speed --speed 0.05: the CSV moves at <= 0.05 m/s, the report names law and duration."""
    out, report = tmp_path / "t.csv", tmp_path / "r.json"
    proc = _optimize(
        "--time-law", "constant-speed", "--speed", "0.05", "--rate", "100", "--out", str(out), "--report", str(report)
    )
    assert proc.returncode == 0, proc.stderr
    c = _csv(out)
    speed = np.linalg.norm(np.diff(np.c_[c["x"], c["y"], c["z"]], axis=0), axis=1) / 0.01
    assert speed.max() <= 0.05 * 1.03 and np.median(speed) > 0.045
    data = json.loads(report.read_text())
    assert data["time_law"] == "constant-speed" and data["duration_s"] == pytest.approx(c["t"][-1], abs=1e-6)
    assert all(v <= 1 for v in data["limit_ratios"].values())
    assert "time law constant-speed" in proc.stdout


def test_mcap_by_suffix(tmp_path):
    """--out TRAJ.mcap writes ROS 2 MCAP with one JointTrajectory point per sample at --rate."""
    out = tmp_path / "traj.mcap"
    proc = _optimize("--time-law", "time-optimal", "--rate", "200", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    messages = read_trajectory_mcap(out.read_bytes())
    trajectory = messages["/joint_trajectory"]
    end = trajectory.points[-1].time_from_start
    assert len(trajectory.points) == round((end.sec + end.nanosec * 1e-9) * 200) + 1
    assert len(messages["/path"].poses) == len(trajectory.points)


def test_out_of_reach_placement_warns_and_exports_cartesian_only(tmp_path):
    """--place moving the path out of reach: exit 0, a warning naming the sample, no q columns."""
    out = tmp_path / "t.csv"
    proc = _optimize("--place", "0.2,0,0", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    # Sample 3607 (the fourth lane of gates, moved to x = 0.76 m): scipy's bounded least squares from 60
    # starts cannot reach it with the tool down, and reaches the earlier samples nearest the reach's edge.
    assert "sample 3607" in proc.stderr and "out of the Panda's reach" in proc.stderr
    c = _csv(out)
    assert "q1" not in c and c["x"][0] == pytest.approx(0.39 + 0.2, abs=0.01)  # the first sample, moved


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--time-law", "fast"], "valid: demonstration, scaled, time-optimal, constant-speed"),
        (["--place", "1,2"], "X,Y,Z[,YAW_DEG]"),
        (["--speed", "0"], "speed must be in (0, 1.7] m/s"),
    ],
)
def test_bad_export_options_exit_nonzero_with_one_line(args, message):
    """Bad export options: non-zero exit and a single line that says what is valid."""
    proc = _optimize(*args)
    assert proc.returncode != 0
    assert message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_execute_applies_the_placement(tmp_path):
    """execute --place runs the placed demonstration; a path out of reach is refused with the sample named."""
    out = tmp_path / "r.json"
    proc = run_cli("execute", str(DEMO), "--place", "0,0,0.05", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert json.loads(out.read_text())["placement"]["translation"] == [0.0, 0.0, 0.05]
    proc = run_cli("execute", str(DEMO), "--place", "2,0,0", "--out", str(out))
    assert proc.returncode != 0 and "out of reach" in proc.stderr


def test_guidance_follows_the_placed_path(tmp_path):
    """guide --path REPORT.json uses the report's placement: the reference curve is moved by it."""
    logs = {}
    for name, place in (("plain", "0,0,0"), ("placed", "0.05,-0.02,0.01")):
        report = tmp_path / f"{name}.json"
        assert _optimize("--place", place, "--report", str(report)).returncode == 0
        log = tmp_path / f"{name}.csv"
        proc = run_cli(
            "guide", "--scenario", "center-reaching", "--method", "gn", "--path", str(report),
            "--duration", "1", "--out", str(log), "--report", str(tmp_path / "g.json"),
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        logs[name] = _csv(log)
    first = {k: np.array([logs[k][f"mu_{a}"][0] for a in "xyz"]) for k in logs}
    np.testing.assert_allclose(first["placed"] - first["plain"], [0.05, -0.02, 0.01], atol=1e-9)
