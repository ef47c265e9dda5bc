"""Virtual-fixture curves and phase laws against closed forms and the paper's findings."""

import numpy as np
import pytest

from app.errors import InvalidParameterError
from app.fixture import (
    Admittance,
    ArcLengthPath,
    GaussNewtonPhase,
    LqtConfig,
    MinimumJerkLqtPhase,
    VirtualMechanismPhase,
    center_reaching_path,
    dsj,
    make_phase_law,
    near_eds,
    run_scenario,
    scenario_lqt,
    spatial_sampling,
    target_following_path,
)

RADIUS = 0.12


@pytest.fixture(scope="module")
def arc():
    return center_reaching_path(RADIUS)


@pytest.fixture(scope="module")
def eight():
    return target_following_path()


def test_spatial_sampling_gives_equal_steps():
    """Resampled points are Delta apart along the polyline (eq. 1)."""
    t = np.linspace(0, 1, 337) ** 2  # uneven timing, including slow parts
    points = np.c_[t, np.sin(3 * t), 0 * t]
    samples = spatial_sampling(points, 0.01)
    steps = np.linalg.norm(np.diff(samples, axis=0), axis=1)
    assert np.all(steps <= 0.01 + 1e-12) and np.median(steps) == pytest.approx(0.01, rel=1e-3)
    assert np.linalg.norm(samples[-1] - points[-1]) < 1e-12


def test_arc_length_parameterization_and_circle_geometry(arc):
    """On a half circle: length pi r, unit speed, curvature 1/r, normal and centre toward the middle."""
    assert arc.length == pytest.approx(np.pi * RADIUS, rel=1e-4)
    s = np.linspace(0.05, arc.length - 0.05, 50)
    np.testing.assert_allclose(np.linalg.norm(arc.tangent(s), axis=1), 1.0, atol=1e-3)
    np.testing.assert_allclose(arc.curvature(s), 1 / RADIUS, rtol=5e-3)
    np.testing.assert_allclose(arc.osculating_center(s), np.tile([0.5, 0.0, 0.35], (50, 1)), atol=5e-4)


def test_path_from_an_optimized_spline_follows_its_geometry():
    """A fixture built from a spline stays on the spline's curve."""
    from app.splines import BSpline

    spline = BSpline(np.array([[0, 0, 0], [0.1, 0.2, 0], [0.3, 0.2, 0.1], [0.4, 0, 0.1], [0.6, 0.1, 0]], float))
    path = ArcLengthPath.from_spline(spline, delta=0.002)
    dense = spline.evaluate(np.linspace(0, 1, 4000))
    on_path = path.position(np.linspace(0, path.length, 300))
    distance = np.min(np.linalg.norm(on_path[:, None, :] - dense[None], axis=2), axis=1)
    assert distance.max() < 5e-4


def test_gauss_newton_converges_to_the_closest_point_away_from_singularities(eight):
    """With the hand still, GN steps reach the global closest point of eq. (5)."""
    rng = np.random.default_rng(0)
    for _ in range(10):
        s_true = rng.uniform(0.1, eight.length - 0.1)
        normal = eight.normal(s_true)
        x = eight.position(s_true) + 0.02 * normal * rng.uniform(-1, 1)
        reference = eight.closest_phase(x)
        law = GaussNewtonPhase(eight, 0.001)
        law.reset(reference + 0.01)
        for _ in range(50):
            state = law.step(x, np.zeros(3))
        assert state.s == pytest.approx(reference, abs=1e-6)


def _phase_rate_near_center(law_class, distance, speed=0.001, **kwargs):
    """Mean phase rate while the hand circles the osculating centre at `distance`, at `speed`."""
    path = center_reaching_path(RADIUS)
    apex = 0.5 * path.length
    center = path.osculating_center(apex)
    outward = (path.position(apex) - center) / RADIUS
    tangent = path.tangent(apex)
    law = law_class(path, 0.001, **kwargs)
    law.reset(apex)
    rates = []
    for k in range(600):
        angle = speed / distance * (k * 0.001)
        x = center + distance * (np.cos(angle) * outward + np.sin(angle) * tangent)
        x_dot = speed * (-np.sin(angle) * outward + np.cos(angle) * tangent)
        rates.append(law.step(x, x_dot).s_dot)
    return float(np.mean(np.abs(rates[400:])))


def test_gauss_newton_phase_rate_grows_without_bound_near_the_osculating_center():
    """GN's phase rate follows eq. (10), v r / d, growing as d -> 0; the LQT's levels off and stays bounded."""
    speed = 0.001
    gn, lqt = [], []
    for distance in (0.06, 0.02, 0.006, 0.002):
        rate = _phase_rate_near_center(GaussNewtonPhase, distance, speed)
        assert rate == pytest.approx(speed * RADIUS / distance, rel=0.05)  # eq. (10)
        gn.append(rate)
    for distance in (0.06, 0.02, 0.006, 0.002, 0.0005):
        lqt.append(_phase_rate_near_center(MinimumJerkLqtPhase, distance, speed, config=LqtConfig(c2=2.0)))
    gn_closest = _phase_rate_near_center(GaussNewtonPhase, 0.0005, speed)
    assert gn[-1] > 25 * gn[0] and gn_closest > 3 * gn[-1]
    assert max(lqt) < gn_closest / 10
    assert lqt[-1] < 1.2 * lqt[-2]  # 4x closer, no faster: the LQT's rate has levelled off


def test_eds_detection(arc):
    """The osculating centre of the half circle is at an EDS; points near the curve are not."""
    center = arc.osculating_center(0.5 * arc.length)
    assert near_eds(arc, center + np.array([0, 0.003, 0]))
    assert not near_eds(arc, arc.position(0.5 * arc.length) + np.array([0, -0.01, 0]))


def test_center_reaching_gn_versus_lqt():
    """Simulated center reaching: GN's peak phase rate >= 10x LQT's, LQT's DSJ(s) >= 100x lower."""
    _, gn, _ = run_scenario("center-reaching", "gn", duration=8.0)
    _, lqt, _ = run_scenario("center-reaching", "lqt", duration=8.0)
    assert gn["max_phase_rate"] >= 10 * lqt["max_phase_rate"]
    assert gn["dsj_phase"] >= 100 * lqt["dsj_phase"]


def test_target_following_errors_are_comparable(eight):
    """In target following the three laws' mean errors are within 30% of one another (Table I: 2.5 +- 1.16,
    2.3 +- 1.31, 2.3 +- 1.26 cm). The LQT holds the hand still over its 0.2 s window, so it lags a
    moving hand a little: about 22% more error than GN here."""
    errors = [run_scenario("target-following", m, eight, duration=10.0)[1]["mean_error_m"] for m in ("gn", "lqt", "vm")]
    assert max(errors) <= 1.3 * min(errors)
    assert max(errors) < 0.1


def test_lqt_reaching_from_rest_is_bell_shaped(arc):
    """From rest toward a still hand, the LQT phase velocity has a single peak (Fig. 3)."""
    target = arc.position(0.15)
    law = MinimumJerkLqtPhase(arc, 0.001, LqtConfig(c2=2.0))
    law.reset(0.0)
    s_dot = np.array([law.step(target, np.zeros(3)).s_dot for _ in range(2500)])
    peak = s_dot.max()
    interior = (s_dot[1:-1] > s_dot[:-2]) & (s_dot[1:-1] >= s_dot[2:]) & (s_dot[1:-1] > 0.1 * peak)
    assert interior.sum() == 1
    assert s_dot.min() > -0.1 * peak  # no reversal worth the name
    assert law.state[0] == pytest.approx(0.15, abs=2e-3)


def test_lower_velocity_weight_makes_the_lqt_reverse(arc):
    """The lower c2, the more the phase velocity turns back before settling (Fig. 3, s3), and it
    does settle on the still hand."""
    target = arc.position(0.15)
    reversal = {}
    for c2 in (2.0, 0.14, 0.02):
        law = MinimumJerkLqtPhase(arc, 0.001, LqtConfig(c2=c2))
        law.reset(0.0)
        s_dot = np.array([law.step(target, np.zeros(3)).s_dot for _ in range(2500)])
        reversal[c2] = s_dot.min() / s_dot.max()
        assert law.state[0] == pytest.approx(0.15, abs=1e-3)
    assert reversal[0.02] < reversal[0.14] < reversal[2.0] <= 0.0
    assert reversal[0.02] < 5 * reversal[2.0]  # a sign change worth the name at low c2, hardly any at high


def test_virtual_mechanism_matches_eq_20(arc):
    """One VM step moves the phase by dt times the closed form of eq. (20)."""
    law = VirtualMechanismPhase(arc, 0.001)
    law.reset(0.2)
    x = arc.position(0.2) + np.array([0.01, 0.0, 0.0])
    x_dot = np.array([0.05, 0.02, 0.0])
    d1 = arc.tangent(0.2)
    expected = d1 @ (200 * (x - arc.position(0.2)) + 15 * x_dot) / (15 * d1 @ d1)
    assert law.step(x, x_dot).s == pytest.approx(0.2 + 0.001 * expected, rel=1e-12)


def test_dsj_of_a_known_polynomial():
    """DSJ of s(t) = a t^3 is tau * sum of (6a)^2 over the samples."""
    dt, a = 0.01, 2.0
    t = np.arange(0, 1 + dt / 2, dt)
    value = dsj(a * t**3, dt, length=1.0)
    n_jerk = len(t) - 3
    assert value == pytest.approx(1.0**5 * n_jerk * 36 * a * a, rel=1e-6)


def test_bad_parameters_are_refused(arc):
    """Unknown laws or bad weights name what is valid."""
    with pytest.raises(InvalidParameterError, match="gn, lqt, vm"):
        make_phase_law("newton", arc)
    with pytest.raises(InvalidParameterError, match="window"):
        LqtConfig(window=1)
    with pytest.raises(InvalidParameterError, match="center-reaching, target-following"):
        run_scenario("dancing", "gn")
    with pytest.raises(InvalidParameterError, match="gn, lqt, vm, gc"):
        run_scenario("center-reaching", "newton")
    with pytest.raises(InvalidParameterError, match="speed"):
        run_scenario("target-following", "gn", speed=-1.0)


def test_scenarios_use_the_papers_lqt_weights():
    """Center reaching: c1 47.8, c2 0.02; target following: c1 400, c2 0.14; both c3 0.01, R 1e-5."""
    center, target = scenario_lqt("center-reaching"), scenario_lqt("target-following")
    assert (center.c1, center.c2, center.c3, center.r) == (47.8, 0.02, 0.01, 1e-5)
    assert (target.c1, target.c2, target.c3, target.r) == (400.0, 0.14, 0.01, 1e-5)


@pytest.mark.parametrize("method", ["gn", "lqt"])
def test_center_reaching_user_reaches_and_crosses_the_osculating_centre(arc, method):
    """Against the fixture's spring the integral-action hand brings the end effector onto the centre
    and past it, into the region where the closest point of the curve jumps."""
    log, report, path = run_scenario("center-reaching", method, duration=4.0)
    center = path.osculating_center(0.5 * path.length)
    start = path.position(0.5 * path.length)
    inward = (center - start) / np.linalg.norm(center - start)
    assert np.min(np.linalg.norm(log.x - center, axis=1)) < 1e-3
    assert np.max((log.x - center) @ inward) > 2e-3  # beyond the centre
    assert report["min_eds_margin"] < 0  # eq. (8) violated there


def test_admittance_reaches_the_terminal_velocity_of_a_constant_force():
    """Without the spring, M x'' + B x' = F settles at x' = F / B (eq. 17 with K = 0)."""
    admittance = Admittance.gravity_compensation()
    x, v = np.zeros(3), np.zeros(3)
    force = np.array([3.0, -1.5, 0.0])
    for _ in range(5000):
        x, v = admittance.step(x, v, force, np.array([9.0, 9.0, 9.0]), 0.001)  # the reference is ignored
    np.testing.assert_allclose(v, force / admittance.damping, rtol=1e-6)


def test_admittance_spring_balances_the_force_at_f_over_k():
    """With the fixture's spring, a constant force holds the end effector F / K from mu(s)."""
    admittance = Admittance()
    x, v = np.zeros(3), np.zeros(3)
    force = np.array([0.0, 4.0, 0.0])
    for _ in range(20000):
        x, v = admittance.step(x, v, force, np.zeros(3), 0.001)
    np.testing.assert_allclose(x, force / admittance.stiffness, atol=1e-9)


def test_gravity_compensation_baseline_is_not_tied_to_the_curve():
    """In GC the phase law only observes: the end effector moves as the free admittance, and the
    figures of Table I are computed as for the fixtures."""
    log, report, path = run_scenario("target-following", "gc", duration=2.0, tremor=0.0, speed=0.07)
    assert report["mean_error_m"] < 0.05
    assert np.isfinite(report["dsj_position"]) and np.isfinite(report["force_off_tangent_mean"])


def test_without_tremor_the_user_force_is_smooth():
    """tremor = 0 removes the 8-12 Hz component: the force's angle rate collapses."""
    _, with_tremor, _ = run_scenario("target-following", "gn", duration=3.0, speed=0.07)
    _, without, _ = run_scenario("target-following", "gn", duration=3.0, speed=0.07, tremor=0.0)
    assert without["force_angle_rate_median"] < with_tremor["force_angle_rate_median"] / 10
    assert without["dsj_position"] < with_tremor["dsj_position"]


def test_dsj_rate_independent_of_a_minimum_jerk_move_is_720():
    """The rate-independent DSJ of x = L (10 r^3 - 15 r^4 + 6 r^5), r = t / T, is 720 at any rate."""
    from app.metrics import dsj, dsj_rate_independent

    for dt in (0.002, 0.0005):  # the sum misses ~3 dt of the end jerk: 1.5 % at 2 ms
        t = np.arange(0.0, 2.0 + dt / 2, dt)
        r = t / 2.0
        x = 0.3 * (10 * r**3 - 15 * r**4 + 6 * r**5)
        assert dsj_rate_independent(x, dt, 0.3) == pytest.approx(720.0, rel=2e-2)
        assert dsj(x, dt, 0.3) == pytest.approx(dsj_rate_independent(x, dt, 0.3) / dt, rel=1e-12)


def test_force_rates_of_a_rotating_and_growing_force():
    """A force turning at w rad/s in a plane while its modulus grows at a N/s gives rates w and a;
    ||F|| - |F_tau| is 0 along the tangent and ||F|| across it."""
    from app.metrics import force_angle_rate, force_magnitude_rate, force_off_tangent

    dt, w, a = 0.001, 2.5, 4.0
    t = np.arange(0, 1, dt)
    magnitude = 1.0 + a * t
    force = magnitude[:, None] * np.c_[np.cos(w * t), np.sin(w * t), 0 * t]
    np.testing.assert_allclose(force_angle_rate(force, dt), w, rtol=1e-6)
    np.testing.assert_allclose(force_magnitude_rate(force, dt), a, rtol=1e-6)
    tangent = np.c_[np.cos(w * t), np.sin(w * t), 0 * t]
    normal = np.c_[-np.sin(w * t), np.cos(w * t), 0 * t]
    np.testing.assert_allclose(force_off_tangent(force, tangent), 0.0, atol=1e-12)
    np.testing.assert_allclose(force_off_tangent(force, normal), magnitude, rtol=1e-12)
    assert np.isnan(force_angle_rate(np.zeros((3, 3)), dt)).all()


def test_near_the_eds_the_force_direction_jumps_under_gn_not_under_lqt():
    """Crossing the osculating centre, GN's force direction changes abruptly (paper 001 Fig. 5(e)):
    the 95th percentile of d angle(F)/dt near the EDS is several times LQT's, while d|F|/dt is similar."""
    _, gn, _ = run_scenario("center-reaching", "gn", duration=4.0)
    _, lqt, _ = run_scenario("center-reaching", "lqt", duration=4.0)
    assert gn["near_eds_fraction"] > 0.2 and lqt["near_eds_fraction"] > 0.2
    assert gn["force_angle_rate_p95_near_eds"] > 5 * lqt["force_angle_rate_p95_near_eds"]
    assert 0.5 < gn["force_rate_median_near_eds"] / lqt["force_rate_median_near_eds"] < 2.0
