"""``guide`` with the LQT's options and the still-target scenario (docs/cli.md)."""

import csv
import json

import numpy as np
import pytest

from app.cli import main


def _guide(tmp_path, *options: str) -> tuple[dict, list[str], np.ndarray]:
    log, report = tmp_path / "log.csv", tmp_path / "r.json"
    assert main(["guide", *options, "--out", str(log), "--report", str(report)]) == 0
    with open(log) as handle:
        rows = list(csv.reader(handle))
    return json.loads(report.read_text()), rows[0], np.array(rows[1:], dtype=float)


def test_still_target_writes_its_log_and_settling_figures(tmp_path, capsys):
    """--scenario still-target writes the log as the others do and the report's settling figures,
    with the LQT's default window and the paper's target-following weights."""
    report, header, body = _guide(tmp_path, "--scenario", "still-target", "--method", "lqt")
    assert header[:3] == ["t", "s", "s_dot"] and len(body) == 3000  # 3 s at 1 kHz
    assert (report["window"], report["c1"], report["c2"], report["c3"]) == (200, 400.0, 0.14, 0.01)
    assert report["scenario"] == "still-target" and 0 < report["settle_time_s"] <= 1.0
    assert -0.2 <= report["velocity_min_over_peak"] <= 0.0
    for key in ("dsj_phase", "dsj_position", "dsj_phase_printed", "dsj_position_printed", "mean_error_m"):
        assert np.isfinite(report[key])
    assert "settles within 1 mm" in capsys.readouterr().out


def test_the_lqt_options_reach_the_law(tmp_path, capsys):
    """--horizon 50 makes the still target swing (it does not settle): the option reached the law, and
    the report and the summary line name the window and weights used."""
    report, _, _ = _guide(
        tmp_path, "--scenario", "still-target", "--method", "lqt", "--horizon", "50", "--c1", "300", "--c3", "0.02"
    )
    assert (report["window"], report["c1"], report["c2"], report["c3"]) == (50, 300.0, 0.14, 0.02)
    assert report["settle_time_s"] is None and report["velocity_min_over_peak"] < -0.2
    assert "T_W 50, c1 300, c2 0.14, c3 0.02" in capsys.readouterr().out


def test_center_reaching_keeps_its_own_weights_unless_told(tmp_path):
    """Center reaching uses c1 = 47.8, c2 = 0.02 (Sec. IV-B); --c2 overrides only c2."""
    report, _, _ = _guide(tmp_path, "--scenario", "center-reaching", "--method", "lqt", "--duration", "0.5")
    assert (report["c1"], report["c2"], report["window"]) == (47.8, 0.02, 200)
    report, _, _ = _guide(
        tmp_path, "--scenario", "center-reaching", "--method", "lqt", "--duration", "0.5", "--c2", "0.5"
    )
    assert (report["c1"], report["c2"]) == (47.8, 0.5)


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--horizon", "1", "horizon must be in [2, 2000] steps, got 1"),
        ("--horizon", "20.5", "horizon must be a whole number in [2, 2000] steps"),
        ("--c1", "-3", "c1 must be >= 0, got -3"),
        ("--c2", "nan", "c2 must be a finite number >= 0"),
        ("--c3", "x", "c3 must be a number >= 0"),
    ],
)
def test_bad_lqt_options_are_refused_with_the_valid_range(tmp_path, capsys, option, value, message):
    """A window or weight out of range exits 2 naming the option and its valid range; nothing is written."""
    args = ["guide", "--scenario", "still-target", "--method", "lqt", option, value]
    with pytest.raises(SystemExit) as exit_info:
        main([*args, "--out", str(tmp_path / "l.csv"), "--report", str(tmp_path / "r.json")])
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "r.json").exists()


def test_lqt_options_warn_with_another_law(tmp_path, capsys):
    """--horizon with gn has no effect, and says so; the report's LQT figures are null."""
    report, _, _ = _guide(
        tmp_path, "--scenario", "still-target", "--method", "gn", "--duration", "1", "--horizon", "80"
    )
    assert report["window"] is None
    assert "--horizon has no effect" in capsys.readouterr().err


def test_help_gives_each_scenarios_defaults(capsys):
    """guide --help lists still-target and each LQT option's default per scenario."""
    with pytest.raises(SystemExit):
        main(["guide", "--help"])
    shown = " ".join(capsys.readouterr().out.split())
    assert "still-target" in shown
    assert "--horizon STEPS" in shown and "200 still target" in shown
    assert "47.8 center reaching, 400 target following, 400 still target" in shown
