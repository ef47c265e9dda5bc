"""Every re-timed law keeps every limit on any reachable path, by finite differences of the exported
CSV at 1 kHz (not only on the samples): random figure eights, spirals, corners and pauses, with and
without a taught orientation (tests/paths.py). And constant speed means the tool's linear speed."""

import io

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from paths import SHAPES, random_demonstration
from scipy.spatial.transform import Rotation

from app.io import trajectory_csv
from app.robot import PANDA_LIMITS, ExportConfig, PandaModel, robot_trajectory
from app.robot.timing import LIMIT_SHARE
from app.splines import optimize_demonstration

DT = 1e-3
RETIMED = ("scaled", "time-optimal", "constant-speed")


@pytest.fixture(scope="module")
def model():
    return PandaModel()


def _csv_columns(trajectory) -> dict[str, np.ndarray]:
    """The columns as a user reads them back from the downloaded CSV."""
    text = trajectory_csv(trajectory.columns)
    header = text.split("\n", 1)[0].split(",")
    values = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1)
    return {name: values[:, k] for k, name in enumerate(header)}


def _fd_ratios(columns: dict[str, np.ndarray]) -> dict[str, float]:
    """Peak |derivative| / limit by plain forward differences at 1 kHz (independent of app.robot.limits)."""
    q = np.column_stack([columns[f"q{k}"] for k in range(1, 8)])
    p = np.column_stack([columns[k] for k in "xyz"])
    out = {"position": float(max(np.max((q - PANDA_LIMITS.q_max) / 1.0), np.max(PANDA_LIMITS.q_min - q)) + 1.0)}
    joint_limits = (PANDA_LIMITS.dq_max, PANDA_LIMITS.ddq_max, PANDA_LIMITS.dddq_max)
    for order, (name, limit) in enumerate(zip(("velocity", "acceleration", "jerk"), joint_limits, strict=True), 1):
        out[name] = float(np.max(np.abs(np.diff(q, n=order, axis=0)) / DT**order / limit))
        linear = np.linalg.norm(np.diff(p, n=order, axis=0), axis=1) / DT**order
        out[f"cartesian_{name}"] = float(np.max(linear) / PANDA_LIMITS.translation[order - 1])
    if "qw" in columns:
        turned = Rotation.from_quat(np.c_[columns["qx"], columns["qy"], columns["qz"], columns["qw"]])
        omega = (turned[1:] * turned[:-1].inv()).as_rotvec() / DT
        for order, name in enumerate(("velocity", "acceleration", "jerk")):
            rate = np.linalg.norm(np.diff(omega, n=order, axis=0), axis=1) / DT**order
            out[f"rotation_{name}"] = float(np.max(rate) / PANDA_LIMITS.rotation[order])
    return out


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 10_000), shape=st.sampled_from(SHAPES), oriented=st.booleans())
@example(seed=825, shape="spiral", oriented=False)  # time-optimal: an acceleration peak between 1 kHz samples
def test_every_retimed_law_keeps_every_limit_on_any_reachable_path(model, seed, shape, oriented):
    result = optimize_demonstration(random_demonstration(seed, oriented, shape))
    for law in RETIMED:
        trajectory = robot_trajectory(result, ExportConfig(time_law=law, rate_hz=1000.0), model)
        assert trajectory.has_joints, f"seed {seed}: the generated path must be reachable"
        columns = _csv_columns(trajectory)
        assert np.allclose(np.diff(columns["t"]), DT, atol=1e-9)
        ratios = _fd_ratios(columns)
        over = {k: round(v, 4) for k, v in ratios.items() if v > 1.0}
        assert not over, f"{law} on a {shape} (seed {seed}, oriented {oriented}): over the limits {over}"
        speed = np.linalg.norm(np.diff(np.column_stack([columns[k] for k in "xyz"]), axis=0), axis=1) / DT
        assert speed[0] < 0.01 and speed[-1] < 0.01  # at rest at both ends


def _used_near(columns: dict[str, np.ndarray], limit: str, index: int) -> float:
    """How much of the named limit the exported samples use within 10 ms of a sample (finite differences)."""
    window = slice(max(index - 10, 0), index + 11)
    words = limit.split()
    if words[0] == "joint":
        k, order = int(words[1]), 1 if words[2] == "velocity" else 2
        bound = (PANDA_LIMITS.dq_max, PANDA_LIMITS.ddq_max)[order - 1][k - 1]
        return float(np.max(np.abs(np.diff(columns[f"q{k}"][window], n=order)) / DT**order) / bound)
    if limit == "the tool's rotation speed":
        turned = Rotation.from_quat(np.c_[columns["qx"], columns["qy"], columns["qz"], columns["qw"]][window])
        omega = (turned[1:] * turned[:-1].inv()).as_rotvec() / DT
        return float(np.max(np.linalg.norm(omega, axis=1)) / PANDA_LIMITS.rotation[0])
    order = 1 if limit.endswith("velocity") else 2
    p = np.column_stack([columns[k][window] for k in "xyz"])
    bound = PANDA_LIMITS.translation[order - 1] / np.sqrt(3.0)
    return float(np.max(np.abs(np.diff(p, n=order, axis=0))) / DT**order / bound)


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 10_000), shape=st.sampled_from(SHAPES), oriented=st.booleans())
def test_constant_speed_is_the_tools_linear_speed(model, seed, shape, oriented):
    """Never above the speed asked (+2 %); in the cruise, within 2 % of it except in the slowdowns the
    report names, each with its limit, which the exported samples show in use where the tool is slowest."""
    asked = 0.1
    result = optimize_demonstration(random_demonstration(seed, oriented, shape))
    trajectory = robot_trajectory(result, ExportConfig(time_law="constant-speed", speed=asked, rate_hz=1000.0), model)
    columns = _csv_columns(trajectory)
    p = np.column_stack([columns[k] for k in "xyz"])
    speed = np.r_[0.0, np.linalg.norm(np.diff(p, axis=0), axis=1) / DT]  # the speed reaching each sample
    assert np.max(speed) <= 1.02 * asked
    cruising = np.flatnonzero(speed >= 0.98 * asked)
    slowdowns = trajectory.report()["slowdowns"]
    explained = np.zeros(len(speed), dtype=bool)
    for part in slowdowns:
        inside = (columns["t"] >= part["t_start"] - 0.002) & (columns["t"] <= part["t_end"] + 0.002)
        explained |= inside
        if part["limit"] == "the tool's speed ramp":
            continue  # nothing else near its bound: the path's own shape
        # The named limit is in use where the tool is slowest, as much as the report says (its ratio is to the
        # share of the limit the timing used; the samples' differences see it to within 5 %).
        slowest = int(np.flatnonzero(inside)[np.argmin(speed[inside])])
        assert part["ratio"] >= 0.5, part
        assert _used_near(columns, part["limit"], slowest) >= 0.95 * LIMIT_SHARE * part["ratio"], part
    if len(cruising) >= 2:
        cruise = slice(cruising[0], cruising[-1] + 1)
        off = (np.abs(speed[cruise] - asked) > 0.02 * asked) & ~explained[cruise]
        assert np.mean(off) < 0.01, f"{np.mean(off):.1%} of the cruise is off the speed and not named"
