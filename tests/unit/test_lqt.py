"""The minimum-jerk LQT of paper 001 (eq. 12-16, Alg. 1): the O(T_W) step against the dense eq. (16),
the window that lets a still target settle (Fig. 3), and the figures of the still-target run."""

import numpy as np
import pytest

from app.errors import InvalidParameterError
from app.fixture import (
    DEFAULT_WINDOW,
    ArcLengthPath,
    LqtConfig,
    MinimumJerkLqtPhase,
    center_reaching_path,
    dense_lqt_commands,
    dsj,
    dsj_printed,
    guidance_report,
    run_scenario,
    settle_time,
    target_following_path,
    velocity_min_over_peak,
)
from app.fixture.guidance import GuidanceLog


@pytest.fixture(scope="module")
def eight():
    return target_following_path()


@pytest.mark.parametrize("window", [DEFAULT_WINDOW, 30])
def test_riccati_step_gives_the_commands_of_the_dense_eq_16(eight, window):
    """From random states, hands and warm starts, the O(T_W) step's commands equal the dense eq. (16)
    solve's to 1e-12 of their size, after the same number of Gauss-Newton iterations."""
    rng = np.random.default_rng(7)
    config = LqtConfig(window=window)
    law = MinimumJerkLqtPhase(eight, 0.001, config)
    for _ in range(6):
        s0 = rng.uniform(0.1, eight.length - 0.1)
        state = np.array([s0, rng.normal(0, 0.1), rng.normal(0, 0.5)])
        x = eight.position(s0 + rng.uniform(-0.05, 0.05)) + rng.normal(0, 0.01, 3)
        x_dot = rng.normal(0, 0.1, 3)
        warm = rng.normal(0, 10.0, window - 1)
        fast, fast_iterations = law.solve_window(state, warm, x, x_dot)
        dense, dense_iterations = dense_lqt_commands(eight, 0.001, config, state, x, x_dot, warm)
        assert fast_iterations == dense_iterations
        np.testing.assert_allclose(fast, dense, rtol=0, atol=1e-12 * np.max(np.abs(dense)))
        assert not np.allclose(fast, warm)  # the step did move the commands


def test_a_step_applies_the_first_command_and_shifts_the_rest(eight):
    """step() moves the phase by eq. (13) under the window's first command and keeps the others,
    shifted, as the next warm start (Alg. 1 lines 8-10)."""
    law = MinimumJerkLqtPhase(eight, 0.001, LqtConfig(window=40))
    law.reset(0.3)
    x, x_dot = eight.position(0.32), np.array([0.02, 0.0, 0.0])
    commands, _ = law.solve_window(law.state, law.commands, x, x_dot)
    state = law.step(x, x_dot)
    dt = 0.001
    assert state.s_ddot == pytest.approx(dt * commands[0], rel=1e-12)
    assert state.s == pytest.approx(0.3, abs=1e-15)  # s and s_dot move one step later (eq. 13 from rest)
    np.testing.assert_allclose(law.commands, np.r_[commands[1:], commands[-1]], rtol=1e-12)


def test_still_target_settles_with_the_default_window():
    """At the paper's c2 = 0.14 and T_W = 200 the phase settles on a held point within 1 mm in under
    1 s, its velocity turning back by at most 0.2 of its peak (Fig. 3)."""
    log, report, path = run_scenario("still-target", "lqt")
    assert (report["window"], report["c1"], report["c2"], report["c3"]) == (DEFAULT_WINDOW, 400.0, 0.14, 0.01)
    assert report["settle_time_s"] <= 1.0
    assert abs(report["velocity_min_over_peak"]) <= 0.2
    held = path.position(0.15)
    assert np.linalg.norm(path.position(log.s[-1]) - held) < 1e-3  # it settles on the held point


def test_a_short_window_does_not_settle():
    """With T_W = 50 the receding horizon overshoots the held point and swings about it: no settling
    within 1 mm in 1 s, and the phase velocity reverses by more than 0.2 of its peak."""
    _, report, _ = run_scenario("still-target", "lqt", lqt=LqtConfig(window=50))
    assert report["window"] == 50
    assert not report["settle_time_s"] <= 1.0  # NaN (never) or later
    assert report["velocity_min_over_peak"] < -0.2


def test_still_target_report_has_no_lqt_figures_for_another_law():
    """For GN the LQT's window and weights are None; the settling figures are there."""
    _, report, _ = run_scenario("still-target", "gn", duration=1.5)
    assert report["window"] is None and report["c2"] is None
    assert np.isfinite(report["settle_time_s"]) and -1.0 <= report["velocity_min_over_peak"] <= 0.0


def _line_log(s: np.ndarray, dt: float) -> GuidanceLog:
    k = len(s)
    zeros = np.zeros((k, 3))
    return GuidanceLog(np.arange(k) * dt, s, np.gradient(s, dt), zeros[:, 0], zeros, zeros, zeros, zeros, zeros[:, 0])


@pytest.fixture(scope="module")
def line():
    return ArcLengthPath.from_points(np.c_[np.linspace(0, 1, 200), np.zeros(200), np.zeros(200)], 0.005)


def test_settle_time_of_an_exponential_approach(line):
    """s = 0.5 + 0.01 exp(-(t - 0.2) / 0.1) from t = 0.2 s on a straight line settles within 1 mm at
    0.1 ln 10 s after 0.2 s; a 5 mm swing that never stops never settles."""
    dt = 0.001
    t = np.arange(0, 3.0, dt)
    s = 0.5 + 0.01 * np.exp(-np.clip(t - 0.2, 0, None) / 0.1)
    assert settle_time(_line_log(s, dt), line, since=0.2) == pytest.approx(0.1 * np.log(10), abs=2 * dt)
    swinging = 0.5 + 0.005 * np.sin(2 * np.pi * 1.3 * t)
    assert np.isnan(settle_time(_line_log(swinging, dt), line, since=0.2))


def test_velocity_min_over_peak_of_known_profiles():
    """sin over 1.5 periods reverses fully (-1); a bell never reverses (0); a reach toward lower s is
    measured the same way."""
    t = np.linspace(0, 3 * np.pi, 3001)
    assert velocity_min_over_peak(np.sin(t)) == pytest.approx(-1.0, abs=1e-6)
    bell = np.sin(np.linspace(0, np.pi, 101)) ** 2
    assert velocity_min_over_peak(bell) == 0.0
    dip = bell - 0.3 * np.sin(np.linspace(0, np.pi, 101) * 2).clip(0) * (np.arange(101) > 50)
    assert velocity_min_over_peak(-dip) == pytest.approx(velocity_min_over_peak(dip))
    assert velocity_min_over_peak(np.zeros(5)) == 0.0


def test_dsj_printed_of_a_parabola_is_exact():
    """Eq. (21) as printed, of s = a t^2: tau * (k - 2) * (2 a)^2, the second difference being exact."""
    dt, a = 0.01, 3.0
    t = np.arange(0, 2 + dt / 2, dt)
    duration = t[-1]
    expected = duration**5 / 0.5**2 * (len(t) - 2) * (2 * a) ** 2
    assert dsj_printed(a * t**2, dt, length=0.5) == pytest.approx(expected, rel=1e-9)


def _square_integral(a: float, b: float, w: float, cosine: bool) -> float:
    """Closed form of the integral of sin^2(w t) (or cos^2) over [a, b]."""
    sign = 1.0 if cosine else -1.0
    return (b - a) / 2 + sign * (np.sin(2 * w * b) - np.sin(2 * w * a)) / (4 * w)


@pytest.mark.parametrize("dt", [0.001, 0.0005])
def test_both_dsj_forms_of_a_sine_match_their_integrals(dt):
    """s = A sin(w t): dt * DSJ is tau A^2 w^4 times the integral of sin^2 as printed (second derivative),
    tau A^2 w^6 times that of cos^2 with the jerk, over the span the differences cover (quadrature)."""
    amplitude, w, duration, length = 0.02, 2 * np.pi * 1.5, 2.0, 0.3
    t = np.arange(0, duration + dt / 2, dt)
    s = amplitude * np.sin(w * t)
    tau = duration**5 / length**2
    # Second differences are centred on t_1 .. t_{k-2}; third differences on t_0 + 1.5 dt, ...: each
    # sum is the midpoint rule of the integral over the span half a step beyond those centres.
    printed = tau * amplitude**2 * w**4 * _square_integral(dt / 2, duration - dt / 2, w, cosine=False)
    jerk = tau * amplitude**2 * w**6 * _square_integral(dt, duration - dt, w, cosine=True)
    assert dt * dsj_printed(s, dt, length) == pytest.approx(printed, rel=1e-4)
    assert dt * dsj(s, dt, length) == pytest.approx(jerk, rel=1e-4)


def test_guidance_report_gives_both_dsj_forms_of_the_run():
    """The report's DSJ keys are the metrics of the logged phase (and the 20-sample smoothed x)."""
    log, report, path = run_scenario("still-target", "gn", duration=1.0)
    assert report["dsj_phase"] == pytest.approx(dsj(log.s, 0.001, path.length), rel=1e-12)
    assert report["dsj_phase_printed"] == pytest.approx(dsj_printed(log.s, 0.001, path.length), rel=1e-12)
    again = guidance_report(log, path, 0.001)
    assert again["dsj_position_printed"] == report["dsj_position_printed"] > 0


def test_lqt_config_refuses_bad_values_naming_the_range():
    """A window below 2 or not whole, a negative weight, R <= 0 are refused with the valid range."""
    with pytest.raises(InvalidParameterError, match=r"window must be in \[2, 2000\] steps, got 1"):
        LqtConfig(window=1)
    with pytest.raises(InvalidParameterError, match="window must be a whole number"):
        LqtConfig(window=2.5)
    with pytest.raises(InvalidParameterError, match="c2 must be >= 0"):
        LqtConfig(c2=-0.1)
    with pytest.raises(InvalidParameterError, match="r must be > 0"):
        LqtConfig(r=0.0)
    with pytest.raises(InvalidParameterError, match="finite"):
        LqtConfig(c1=float("nan"))


def test_solve_window_refuses_commands_of_the_wrong_length():
    """The warm start must have T_W - 1 commands."""
    law = MinimumJerkLqtPhase(center_reaching_path(), 0.001, LqtConfig(window=10))
    with pytest.raises(ValueError, match=r"shape \(9,\)"):
        law.solve_window(law.state, np.zeros(10), np.zeros(3), np.zeros(3))
