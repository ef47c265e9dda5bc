"""Paper 001's claims that a simulation can address, each with its verdict and why.

Every quote is the paper's text verbatim; the check is ours and states its thresholds. DSJ
verdicts read eq. (21) as printed (the second derivative); the jerk form is in the evidence.
"""

from __future__ import annotations

import math

from app.reproduce.paper import paper_values
from app.reproduce.verdicts import NOT_REPRODUCED, PARTLY, REPRODUCED, claim, differs_by, order_verdict

__all__ = ["claims_001"]

CONTROL_PERIOD_S = 0.001  # our phase laws run at 1 kHz, the simulated admittance's rate


def _verdict(ok: bool) -> str:
    return REPRODUCED if ok else NOT_REPRODUCED


def _laws(tf: dict, key: str, laws=("gn", "lqt", "vm", "gc")) -> dict:
    return {law: tf[law]["with_tremor"][key] for law in laws}


def _listed(values: dict, fmt: str = ".3g", unit: str = "") -> str:
    return ", ".join(f"{k.upper()} {v:{fmt}}{unit}" for k, v in values.items())


def _dsj(p1: dict) -> list[dict]:
    tf, paper = p1["target_following"], paper_values()
    printed = _laws(tf, "dsj_phase_printed", ("gn", "lqt", "vm"))
    jerk = _laws(tf, "dsj_phase", ("gn", "lqt", "vm"))
    orders = math.log10(printed["gn"] / printed["lqt"])
    paper_orders = math.log10(paper["p001.table1.gn.dsj_phase"].value / paper["p001.table1.lqt.dsj_phase"].value)
    between = order_verdict([printed["gn"], printed["vm"], printed["lqt"]], increasing=False)
    x_printed = _laws(tf, "dsj_position_printed")
    x_ok = all(differs_by(x_printed[k], x_printed["lqt"], 0.25) for k in ("gn", "vm", "gc"))
    return [
        claim(
            "001",
            "Sec. IV-C, Table I",
            "The results in Table I show an improvement in smoothness with the proposed LQT algorithm.",
            "DSJ(s) as printed: log10(GN / LQT) >= 2",
            _verdict(orders >= 2),
            f"{orders:.1f} orders as printed (paper {paper_orders:.1f}); DSJ(s) as printed {_listed(printed)}; of the "
            f"jerk {_listed(jerk)}",
            "LQT's phase is the smoothest by orders of magnitude."
            if orders >= 2
            else "In simulation the LQT phase is not orders of magnitude smoother than GN's.",
        ),
        claim(
            "001",
            "Table I",
            "$(1.22 \\pm 3.446)e+11$",
            "DSJ(s) as printed: GN > VM > LQT, each step at least 5 % apart; partly if one step is",
            between,
            f"DSJ(s) as printed {_listed(printed)}",
            "VM lies between GN and LQT."
            if between == REPRODUCED
            else "Our VM (eq. 20 with the admittance's K and B) passes the user's tangential velocity straight into "
            "s_dot, so the tremor reaches its phase almost as it reaches GN's.",
        ),
        claim(
            "001",
            "Sec. V",
            "Results also highlights that incorporating the proposed LQT framework has the advantage, over a GN and VM "
            "implementations, of generating smoother trajectories",
            "DSJ(x) as printed: LQT at least 25 % below GN, VM and GC",
            _verdict(x_ok),
            f"DSJ(x) as printed, with tremor: {_listed(x_printed)}",
            "LQT's end effector is the smoothest."
            if x_ok
            else "In simulation the end effector's second derivative comes from the user's hand through the "
            "admittance; away from an EDS the fixture's spring passes on the phase's jitter only as K times a tiny "
            "step of mu(s), so DSJ(x) is about the same for every law. The paper's differences may need effects we do "
            "not model (sensor noise fed back through the force, the real robot's dynamics).",
        ),
    ]


def _following(p1: dict) -> list[dict]:
    tf = p1["target_following"]
    errors = _laws(tf, "mean_error_m")
    force = _laws(tf, "force_mean")
    after = {law: tf[law]["force_mean_after_startup"] for law in tf}
    off = _laws(tf, "force_off_tangent_mean")
    gc_force = all(differs_by(force["gc"], force[k], 0.10) for k in ("gn", "lqt", "vm"))
    gc_off = all(differs_by(off["gc"], off[k], 0.10) for k in ("gn", "lqt", "vm"))
    vib = {law: tf[law]["vibration_with_tremor"] for law in ("gn", "lqt", "vm")}
    vm_ratio = vib["vm"]["s_ddot_rms_high_curvature"] / vib["vm"]["s_ddot_rms_low_curvature"]
    vm_ok = vm_ratio >= 1.25 and differs_by(
        vib["vm"]["s_ddot_rms_high_curvature"], vib["lqt"]["s_ddot_rms_high_curvature"], 0.25
    )
    steps = {
        law: (tf[law]["with_tremor"]["step_seconds_median"], tf[law]["with_tremor"]["step_seconds_p99"])
        for law in ("gn", "lqt", "vm")
    }
    lqt_median, lqt_p99 = steps["lqt"]
    step_verdict = (
        REPRODUCED if lqt_p99 < CONTROL_PERIOD_S else (PARTLY if lqt_median < CONTROL_PERIOD_S else NOT_REPRODUCED)
    )
    lag = p1["settings"]["startup_s"]
    return [
        claim(
            "001",
            "Sec. IV-C, Table I",
            "it is straightforward to see that in the four cases the robot succeeded to follow $\\mu_t$ with a "
            "limited error $e$",
            "largest mean error <= 1.25 x the smallest",
            _verdict(max(errors.values()) <= 1.25 * min(errors.values())),
            _listed({k: 100 * v for k, v in errors.items()}, ".2f", " cm"),
            "Our errors are smaller than the paper's because the simulated user tracks the target perfectly except "
            "for a reaction delay and tremor.",
        ),
        claim(
            "001",
            "Sec. IV-C, Fig. 6(c)",
            "The outcome, on average, is a significant larger effort required for the GC case, described in Fig. 6(c) "
            "with the norm of the acquired force measurements.",
            "mean ||F||: GC at least 10 % above GN, LQT and VM",
            _verdict(gc_force),
            f"mean ||F|| {_listed(force, '.3g', ' N')}; after the first {lag:g} s {_listed(after, '.3g', ' N')}",
            "As in Fig. 6(c)."
            if gc_force
            else "Our simulated user is a spring toward a target on the curve, so without a fixture (GC) it needs "
            "no force to stay on the curve, and the GC robot renders the same light admittance. LQT's larger mean "
            "lasts after the start-up and lies along the tangent (the off-tangent force of Fig. 6(d) is about the "
            "same for every law), as when its phase trails the hand and the fixture's spring resists the motion.",
        ),
        claim(
            "001",
            "Sec. IV-C, Fig. 6(d)",
            "they exhibit substantial lower effort requirements if compared to the GC case",
            "mean ||F|| - |F_tau|: GC at least 10 % above GN, LQT and VM",
            _verdict(gc_off),
            _listed(off, ".3g", " N"),
            "As in Fig. 6(d)."
            if gc_off
            else "Our simulated user's force points at a target on the curve, so without a fixture nothing pushes "
            "the end effector off it; a person holding a real arm's inertia and friction on the curve is not "
            "modelled.",
        ),
        claim(
            "001",
            "Sec. IV-C, Fig. 6(e)",
            "the VM algorithm in (20) showed slight vibration, especially in regions with high curvature",
            "VM's RMS s_ddot in the most curved quarter >= 1.25 x in the least curved, and >= 1.25 x LQT's there",
            _verdict(vm_ok),
            f"VM most/least curved {vm_ratio:.2f}; RMS s_ddot in the most curved quarter "
            + _listed({k: v["s_ddot_rms_high_curvature"] for k, v in vib.items()}, ".3g", " m/s^2"),
            "VM vibrates where the curve bends most."
            if vm_ok
            else "Our VM has no vibration of its own that grows with curvature: its s_ddot is the tremor passed "
            "through eq. (20), about the same along the curve.",
        ),
        claim(
            "001",
            "Sec. I",
            "a real-time application of the proposed framework in a human-robot interaction setup",
            f"LQT phase update, 99th percentile < the {1000 * CONTROL_PERIOD_S:g} ms control period; partly if only "
            "the median is",
            step_verdict,
            "median / 99th percentile per update: "
            + ", ".join(f"{k.upper()} {1000 * a:.3f} / {1000 * b:.3f} ms" for k, (a, b) in steps.items()),
            "Timed in this run with the other runs sharing the cores; the paper gives neither its control rate nor "
            "its step time.",
        ),
    ]


def _center(p1: dict) -> list[dict]:
    cr = p1["center_reaching"]
    error = {law: cr[law]["mean_error_m"] for law in ("gn", "lqt", "vm")}
    angle = cr["gn"]["pooled_force_angle_rate_p95_near_eds"] / cr["lqt"]["pooled_force_angle_rate_p95_near_eds"]
    rate = cr["gn"]["pooled_force_rate_median_near_eds"] / cr["lqt"]["pooled_force_rate_median_near_eds"]
    phase = cr["gn"]["max_phase_rate"] / cr["lqt"]["max_phase_rate"]
    points = p1["convexity"]["points"]
    second = {p["deviation_over_radius"]: p["cost_second_derivative"] for p in points}
    flat = abs(second[1.0]) <= 0.05 * second[0.0]
    signs = all(v > 0 for d, v in second.items() if d < 1.0) and all(v < 0 for d, v in second.items() if d > 1.0)
    agree = all(abs(p["cost_second_derivative"] - p["eq8_margin_times_2"]) <= 0.1 for p in points)
    return [
        claim(
            "001",
            "Sec. IV-B, Fig. 5(b)",
            "reaching the center of $\\gamma(\\hat{s})$ is not problematic in the LQT case, while it becomes "
            "complicated for the GN case",
            "mean distance of the end effector from the hand's goal (at and past the centre): GN at least 50 % "
            "above LQT",
            _verdict(differs_by(error["gn"], error["lqt"], 0.5)),
            _listed({k: 100 * v for k, v in error.items()}, ".3f", " cm"),
            "Under GN the phase jumps near the centre and the fixture's spring pulls the end effector off the goal; "
            "LQT's phase moves smoothly, so the hand gets where it wants."
            if differs_by(error["gn"], error["lqt"], 0.5)
            else "GN's user reaches the goal as well as LQT's.",
        ),
        claim(
            "001",
            "Sec. IV-B, Fig. 5(e)",
            "the GN case exhibits larger variations of the rate of change of $\\angle \\mathbf{F}$",
            "95th percentile of d angle(F)/dt near the EDS: GN >= 5 x LQT",
            _verdict(angle >= 5),
            f"GN / LQT = {angle:.1f}; medians {cr['gn']['pooled_force_angle_rate_median_near_eds']:.3g} and "
            f"{cr['lqt']['pooled_force_angle_rate_median_near_eds']:.3g} rad/s",
            "As in the paper's box plots the difference is in the spread: the medians are close, the upper tail "
            "under GN is far higher.",
        ),
        claim(
            "001",
            "Sec. IV-B, Fig. 5(d)",
            "the rate of change of $\\|\\mathbf{F}\\|$ is similar for both algorithms",
            "median d|F|/dt near the EDS within a factor 2",
            _verdict(0.5 <= rate <= 2.0),
            f"GN / LQT = {rate:.2f}",
            "Similar, as in the paper." if 0.5 <= rate <= 2.0 else "The force magnitude rates differ by more than 2x.",
        ),
        claim(
            "001",
            "Sec. II, eq. (10)",
            "implies $\\dot{s}_t^* \\rightarrow \\infty$",
            "max |s_dot| in center reaching: GN >= 100 x LQT",
            _verdict(phase >= 100),
            f"GN {cr['gn']['max_phase_rate']:.3g} m/s, LQT {cr['lqt']['max_phase_rate']:.3g} m/s",
            "GN's phase rate is amplified by 1 / margin near the EDS; LQT's is bounded by its jerk cost.",
        ),
        claim(
            "001",
            "Sec. II, Fig. 2, eq. (8)-(9)",
            "Note that the cost function loses local convexity once the deviation reaches the center of the "
            "osculating circle $p_3$ .",
            "c''(s_bar) by central differences: > 0 for deviations below r, < 0 above, |c''| at r <= 5 % of c'' on "
            "the curve, and within 0.1 of 2 x the margin of eq. (8) everywhere",
            _verdict(flat and signs and agree),
            "c'' = " + ", ".join(f"{d:g} r: {v:.3f}" for d, v in sorted(second.items())),
            "The closest-point cost is flat at the osculating centre and concave beyond it, as eq. (8) says."
            if flat and signs and agree
            else "The cost's curvature does not change sign at the osculating centre.",
        ),
    ]


def _fig3(p1: dict) -> list[dict]:
    f3 = {entry["c2_requested"]: entry for entry in p1["fig3"]}
    low, paper_c2 = f3[0.02], f3[0.14]
    dips = [f3[c2]["velocity_min_over_peak"] for c2 in (2.0, 0.14, 0.02)]
    reverse = (
        low["velocity_min_over_peak"] < -0.05
        and low["velocity_min_over_peak"] < paper_c2["velocity_min_over_peak"] - 0.05
    )
    settle = paper_c2["settle_time_s"]
    bell = (
        abs(paper_c2["velocity_min_over_peak"]) <= 0.2
        and settle is not None
        and math.isfinite(settle)
        and settle <= 1.0
    )
    return [
        claim(
            "001",
            "Sec. III, Fig. 3",
            "As a consequence, the velocity profile changes its sign before reaching zero",
            "still target: min(s_dot) / peak < -0.05 at c2 = 0.02 and at least 0.05 below its value at c2 = 0.14",
            _verdict(reverse),
            "min / peak at c2 = 2, 0.14, 0.02: " + ", ".join(f"{v:.3f}" for v in dips),
            "Lowering c2 leaves the velocity error less damped and s_dot reverses before it settles."
            if reverse
            else "The reversal does not grow as c2 falls.",
        ),
        claim(
            "001",
            "Sec. III, Fig. 3",
            "the proposed framework achieves the characteristic bell-shaped profile which characterizes human "
            "reaching tasks",
            "still target at c2 = 0.14: |min(s_dot) / peak| <= 0.2 and the phase's point within 1 mm of its final "
            "position within 1 s of the hold",
            _verdict(bell),
            f"c2 = 0.14: min / peak {paper_c2['velocity_min_over_peak']:.3f}, settles in "
            + (f"{settle:.2f} s" if settle is not None and math.isfinite(settle) else "never")
            + f" (T_W = {paper_c2['window']})",
            "One bell, and the phase comes to rest."
            if bell
            else "The LQT does not settle on a still target within "
            "1 s at the paper's c2, or it reverses by more than a fifth of its peak.",
        ),
    ]


def claims_001(measured: dict) -> list[dict]:
    """Paper 001's claims with verdicts."""
    p1 = measured["p001"]
    return [*_dsj(p1), *_following(p1), *_center(p1), *_fig3(p1)]
