"""What the faces show of an export, without a server: one name per time law, the limiting quantity, red above 1."""

from __future__ import annotations

import numpy as np
import pytest

from app.errors import InvalidParameterError
from app.gui.scene import decimate
from app.gui.use_panels import checked_rate, checked_speed, limits_html
from app.robot import TIME_LAWS
from app.robot.limits import LIMIT_KEYS, LimitRatios
from app.selection import download_name

PARAMETERS = {"rho_min": 0.005, "rho_max": 0.025, "lambda": 1e-5, "constraint": "cylinder"}


def test_each_time_law_names_its_own_file():
    names = {download_name("rec", "r1", PARAMETERS, "trajectory.csv", 100.0, law, 0.1) for law in TIME_LAWS}
    assert len(names) == len(TIME_LAWS)
    fast, slow = (
        download_name("rec", "r1", PARAMETERS, "trajectory.csv", None, "constant-speed", v) for v in (0.2, 0.05)
    )
    assert fast != slow and "constant-speed-0.2mps" in fast


@pytest.mark.parametrize("seed", range(5))
def test_the_limiting_quantity_is_the_largest_ratio_and_its_joint(seed):
    rng = np.random.default_rng(seed)
    per_joint = rng.uniform(0, 2, (4, 7))
    values = {key: float(per_joint[k].max()) if k < 4 else float(rng.uniform(0, 2)) for k, key in enumerate(LIMIT_KEYS)}
    limiting = LimitRatios(values, per_joint).limiting()
    assert limiting["ratio"] == max(values.values())
    row = LIMIT_KEYS.index(limiting["quantity"])
    assert limiting["joint"] == (int(np.argmax(per_joint[row])) + 1 if row < 4 else None)


def test_no_joints_no_limiting_joint():
    values = dict.fromkeys(LIMIT_KEYS, float("nan")) | {"cartesian_velocity": 0.5}
    limiting = LimitRatios(values, np.full((4, 7), np.nan)).limiting()
    assert limiting == {"quantity": "cartesian_velocity", "joint": None, "ratio": 0.5}


def test_ratios_over_one_are_red_and_named():
    report = {
        "time_law": "demonstration",
        "duration_s": 6.0,
        "limit_ratios": {"velocity": 0.4, "acceleration": 13.7, "jerk": None},
        "limiting": {"quantity": "acceleration", "joint": 2, "ratio": 13.7},
    }
    html = limits_html(report)
    assert "acceleration of joint 2: 13.70x its limit" in html
    rows = html.split("<table>")[1].split("<tr")[1:]
    red = [row for row in rows if "c62828" in row]
    assert len(rows) == 2 and len(red) == 1 and "acceleration" in red[0]
    assert "jerk" not in html  # unknown ratios are not shown


@pytest.mark.parametrize("text", ["abc", "nan", "-1", "1e9"])
def test_panel_fields_refuse_with_the_valid_range_and_never_clamp(text):
    with pytest.raises(InvalidParameterError, match=r"\(0, "):
        checked_speed(text)
    with pytest.raises(InvalidParameterError, match="2000"):
        checked_rate(text)


def test_empty_and_zero_mean_the_timing_s_own_samples():
    assert checked_rate("") is None and checked_rate("0") is None and checked_rate(0) is None
    assert checked_rate("250") == 250.0 and checked_speed("") is None and checked_speed("0.2") == 0.2


def test_plot_decimation_of_a_constant_series_is_bounded():
    assert len(decimate(57_000, 2000, np.ones(57_000))) <= 2000
