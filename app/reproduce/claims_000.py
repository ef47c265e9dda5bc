"""Paper 000's claims that a simulation can address, each with its verdict and why.

Every quote is the paper's text verbatim; the check is ours and states its thresholds.
"""

from __future__ import annotations

import math

from app.reproduce.paper import paper_values
from app.reproduce.rows import percent_change
from app.reproduce.verdicts import (
    NOT_REPRODUCED,
    NOT_TESTABLE,
    PARTLY,
    REPRODUCED,
    claim,
    differs_by,
    order_verdict,
    within_points,
)

__all__ = ["DELTA_POINTS", "claims_000"]

DELTA_POINTS = 25.0  # a per-joint change agrees with the paper's printed Delta % within 25 points
LOWERED_PERCENT = -5.0  # "reduced" needs a change of at least -5 %
LEVELS = ("minimum", "intermediate", "highest")


def _fmt(values) -> str:
    return ", ".join(f"{v:.4g}" for v in values)


def _verdict(ok: bool) -> str:
    return REPRODUCED if ok else NOT_REPRODUCED


def _table2(p0: dict) -> list[dict]:
    t2 = p0["table2"]
    change = {k: percent_change(t2["original"][k], t2["optimized"][k]) for k in t2["original"] if k in t2["optimized"]}
    peaks = change["peak_speed"] <= -25.0 and change["peak_acceleration"] <= -25.0
    gap = change["mean_speed"] - change["path_length_m"]
    shorter = change["path_length_m"] <= LOWERED_PERCENT and abs(gap) <= 5.0
    return [
        claim(
            "000",
            "Sec. VI-B, Table II",
            "peak values of both velocity and acceleration are considerably lowered by the optimization process "
            "(-63.20% and -92.98%, respectively)",
            "peak speed and peak acceleration change <= -25 %",
            _verdict(peaks),
            f"peak speed {change['peak_speed']:+.1f} %, peak acceleration {change['peak_acceleration']:+.1f} %",
            "Both peaks fall as in the paper; the sizes differ because our demonstration is another, synthetic one."
            if peaks
            else "A peak does not fall by a quarter on our demonstration.",
        ),
        claim(
            "000",
            "Sec. VI-B",
            "this decrease can be explained by a reduction of the total traveled distance",
            "path length change <= -5 % and mean speed change within 5 points of it",
            _verdict(shorter),
            f"mean speed {change['mean_speed']:+.1f} % (paper -19.79 %), path length {change['path_length_m']:+.1f} %",
            "With the same duration the mean speed is the path length over the time, and the spline's path is "
            "shorter: the tremor's wiggles are gone."
            if shorter
            else "The mean speed does not follow the path length.",
        ),
    ]


def _table3(p0: dict) -> list[dict]:
    one = p0["table3_one_n"]
    j2_keys = ("approximated", "constrained_half_rho", "constrained_rho", "constrained_double_rho", "smoothing")
    j2 = [one[k]["J2"] for k in j2_keys]
    j2_verdict = order_verdict(j2, increasing=False)
    j1_keys = ("constrained_half_rho", "constrained_rho", "constrained_double_rho", "smoothing")
    j1 = [one[k]["J1"] for k in j1_keys]
    j1_verdict = order_verdict(j1, increasing=True)
    tie = one["constrained_rho"]["J2"] / one["smoothing"]["J2"]
    return [
        claim(
            "000",
            "Sec. VI-B, Table III",
            "by reducing the size of the bound ρ with respect to the initial value denoted by ρ^* , the approximation "
            "error J_1 decreases, while the term J_2 becomes larger",
            "on one basis, each step at least 5 % apart: J2(lambda = 0) > J2(rho*/2) > J2(rho*) > J2(2 rho*) > "
            "J2(smoothing); partly if only some steps are",
            j2_verdict,
            f"J2 on one basis (N + 1 = {one['smoothing']['n_control_points']}): {_fmt(j2)}; J2(rho*) / J2(smoothing) "
            f"= {tie:.3g} (paper 6.6)",
            "J2 falls step by step from the approximating to the smoothing spline: on this sample the tube constrains "
            "the spline, so the constrained rows are not ties with the smoothing one."
            if j2_verdict == REPRODUCED
            else "Some neighbouring rows are within 5 % of each other (a tie) or reversed.",
        ),
        claim(
            "000",
            "Sec. VI-B, Table III",
            "by considering $\\rho = 2\\rho^*$, the approximation error grows, but the smoothness of the curve is "
            "improved, being J_2 smaller",
            "on one basis, each step at least 5 % apart: J1(rho*/2) < J1(rho*) < J1(2 rho*) < J1(smoothing) (the "
            "approximating spline's J1 is the least on one basis by construction, so it is not tested)",
            j1_verdict,
            f"J1 on one basis: {_fmt(j1)} (approximating {one['approximated']['J1']:.4g})",
            "J1 grows as the tube widens."
            if j1_verdict == REPRODUCED
            else "J1 is what the constrained problem trades for J2, not what it minimizes: some neighbouring rows "
            "are within 5 % or reversed on our sample.",
        ),
    ]


def _table1(p0: dict) -> list[dict]:
    t1, paper = p0["table1"], paper_values()
    changes, printed, names = [], [], []
    for key, name in (("pav_tracking_error", "error"), ("pav_torque_without_gravity", "torque")):
        paper_key = "pav_torque" if key == "pav_torque_without_gravity" else key
        for i, (a, b) in enumerate(zip(t1["original"][key], t1["optimized"][key], strict=True)):
            changes.append(percent_change(a, b))
            printed.append(paper[f"p000.table1.delta.{paper_key}.{i}"].value)
            names.append(f"{name} joint {i + 1}")
    with_gravity = [
        percent_change(a, b) for a, b in zip(t1["original"]["pav_torque"], t1["optimized"]["pav_torque"], strict=True)
    ]
    not_lowered = [n for n, c in zip(names, changes, strict=True) if c > LOWERED_PERCENT]
    close = within_points(changes, printed, DELTA_POINTS)
    far = [
        f"{n} ({c:+.0f} % vs {p:+.0f} %)" for n, c, p, ok in zip(names, changes, printed, close, strict=True) if not ok
    ]
    agreement = REPRODUCED if all(close) else (PARTLY if sum(close) >= len(close) / 2 else NOT_REPRODUCED)
    return [
        claim(
            "000",
            "Sec. V-A, Table I",
            "the tracking errors are reduced by [-57.34%, -86.30%], while the commanded torques by [-7.69%, -72.11%]",
            "all 14 changes <= -5 % (torques without gravity)",
            _verdict(not not_lowered and bool(changes)),
            f"errors {min(changes[:7]):+.0f} % to {max(changes[:7]):+.0f} %, torques without gravity "
            f"{min(changes[7:]):+.0f} % to {max(changes[7:]):+.0f} % (with gravity {min(with_gravity):+.0f} % to "
            f"{max(with_gravity):+.0f} %)" + (f"; not lowered: {', '.join(not_lowered)}" if not_lowered else ""),
            "Every joint's peak error and gravity-free torque falls."
            if not not_lowered
            else "Not every peak falls by 5 %: there the peak is set by the start of the motion or a slow segment "
            "rather than by the trajectory's roughness.",
        ),
        claim(
            "000",
            "Table I",
            "for the Original and the Optimized Trajectory Obtained in Experiment #1 for Subject S1",
            f"each of the 14 per-joint changes within {DELTA_POINTS:g} points of the paper's printed Delta % (torque "
            "without gravity); partly if at least half are",
            agreement,
            f"{sum(close)} of {len(close)} within {DELTA_POINTS:g} points"
            + (f"; outside: {', '.join(far)}" if far else ""),
            "The per-joint changes follow the paper's."
            if agreement == REPRODUCED
            else "Our demonstration is another path on a simulated Panda without friction or sensor noise, so which "
            "joints gain most differs; the gravity load is removed, but the joints that the path barely moves keep "
            "a peak set by their small motion.",
        ),
    ]


def _jerk(p0: dict) -> list[dict]:
    jerk = p0["jerk"]
    orders = [math.log10(jerk[k]["demonstration"]["mav"] / jerk[k]["optimized"]["mav"]) for k in (*LEVELS, "all")]
    verdict = REPRODUCED if min(orders) >= 5 else (PARTLY if min(orders) >= 3 else NOT_REPRODUCED)
    optimized = [jerk[k]["optimized"]["mav"] for k in LEVELS]
    optimized_mhav = [jerk[k]["optimized"]["mhav_printed"] for k in LEVELS]
    spread = max(optimized) / min(optimized)
    spread_mhav = max(optimized_mhav) / min(optimized_mhav) if min(optimized_mhav) > 0 else math.inf
    demonstrated = [jerk[k]["demonstration"]["mav"] for k in LEVELS]
    demonstrated_mhav = [jerk[k]["demonstration"]["mhav_printed"] for k in LEVELS]
    return [
        claim(
            "000",
            "Sec. VI-D, Fig. 21(c)-(d)",
            "the jerk amplitude was tremendously reduced by five to six orders of magnitude",
            "log10(MAV demonstrated / MAV optimized) >= 5 at every level; partly if >= 3",
            verdict,
            "orders of magnitude (minimum, intermediate, highest, all): " + ", ".join(f"{o:.2f}" for o in orders),
            f"Our demonstration's jerk is taken by finite differences at {p0['rate_hz']:.0f} Hz and its tremor is "
            "1-3 mm; the paper does not give the demonstration's sampling rate, and the finite-difference jerk of "
            "the same tremor grows as the cube of the rate, so the ratio depends on it.",
        ),
        claim(
            "000",
            "Sec. VI-D, Fig. 21(c)-(d)",
            "with no statistically significant difference among the trajectory sections related to the different "
            "levels of stiffness",
            "optimized jerk MAV and MHAV (as printed) of the three levels each within a factor 2",
            _verdict(spread <= 2.0 and spread_mhav <= 2.0),
            f"optimized MAV {_fmt(optimized)} m/s^3 (x{spread:.2f}), MHAV as printed {_fmt(optimized_mhav)} m/s^3 "
            f"(x{spread_mhav:.2f})",
            "The optimized jerk is about the same at every level."
            if spread <= 2.0 and spread_mhav <= 2.0
            else "The optimized spline keeps a level-dependent jerk on our demonstration: the tube of the highest "
            "level bends it at the gates.",
        ),
        claim(
            "000",
            "Sec. VI-D, Fig. 21(a)-(b)",
            "during the teaching of trajectory paths with higher stiffness, the subject performed less sharp "
            "trajectories with statistical evidence",
            "none: the synthetic generator makes it true",
            NOT_TESTABLE,
            f"demonstrated MAV {_fmt(demonstrated)} m/s^3, MHAV as printed {_fmt(demonstrated_mhav)} m/s^3 "
            "(minimum, intermediate, highest)",
            "This is a finding about people; our demonstration's tremor is scaled by (1.2 - 0.6 sigma) and its "
            "strokes are planned per zone by the generator (app/synthetic.py), so any ordering we measured would "
            "restate the generator, not test the claim.",
        ),
    ]


def _orientation_and_semg(p0: dict) -> list[dict]:
    ori, gaps, st = p0["orientation"], p0["orientation"]["two_way"], p0["stiffness"]
    ori_ok = ori["max_violation_ratio"] <= 1 + 1e-6 and differs_by(
        ori["angular_jerk_mav_demonstration"], 10 * ori["angular_jerk_mav_optimized"], 0.0
    )
    sides = ("left", "right")
    close = all(gaps[s]["optimized_gap_m"] < 0.0025 for s in sides)
    no_closer = all(gaps[s]["optimized_gap_m"] <= gaps[s]["demonstrated_gap_m"] for s in sides)
    gap_verdict = (REPRODUCED if no_closer else PARTLY) if close else NOT_REPRODUCED
    return [
        claim(
            "000",
            "Sec. V-B, Fig. 17",
            "this approach tends to eliminate all the oscillations that affect the considered signals",
            "orientation max deviation / rho <= 1 + 1e-6, and angular jerk MAV below a tenth of the demonstration's",
            _verdict(ori_ok),
            f"max deviation / rho {ori['max_violation_ratio']:.6f} ({ori['max_deviation_deg']:.3f} deg), angular jerk "
            f"MAV {ori['angular_jerk_mav_demonstration']:.3g} -> {ori['angular_jerk_mav_optimized']:.3g} rad/s^3",
            "The orientation stays in its 0.1-1 degree box and loses the hand's wobble."
            if ori_ok
            else "The orientation leaves its bounds or keeps its oscillations.",
        ),
        claim(
            "000",
            "Sec. V-B, Fig. 16",
            "The fact that the two-way trajectories are almost coincident is worth noting.",
            "mean gap between the optimized return and outbound legs of each excursion, more than 2 cm from its "
            "turns, below 2.5 mm (rho_min / 2); partly if the demonstrated legs are closer still",
            gap_verdict,
            "; ".join(
                f"{s}: {1000 * gaps[s]['demonstrated_gap_m']:.2f} mm demonstrated, "
                f"{1000 * gaps[s]['optimized_gap_m']:.2f} mm optimized"
                for s in sides
            ),
            "The optimized legs nearly coincide and closer than the demonstrated ones."
            if gap_verdict == REPRODUCED
            else "The optimized legs nearly coincide, but our synthetic hand plans one line out and back, so its "
            "legs coincide up to its tremor already; the position spline's "
            f"{ori['position_n_control_points']} control points (Alg. 1 stops there: the smoothing spline already "
            "meets every position tolerance) bow slightly differently on the two passes."
            if gap_verdict == PARTLY
            else "The optimized legs lie apart by more than half the tightest tolerance.",
        ),
        claim(
            "000",
            "Sec. V-A, Fig. 12",
            "the user is able to adequately modulate the stiffness in accordance with the requested levels during the "
            "kinesthetic teaching",
            "none: the sEMG is synthesized from the requested profile",
            NOT_TESTABLE,
            f"correlation of the sEMG stiffness with the generating profile {st['semg_correlation']:.3f}, RMS error "
            f"{st['semg_rms_error']:.3f}",
            "The claim is about a person's ability to modulate stiffness; our sEMG is generated from the requested "
            "profile, so recovering it checks the filter chain (tested in tests/), not the claim.",
        ),
    ]


def _splines(p0: dict) -> list[dict]:
    ct, pick = p0["constraint_types"], p0["pick_and_place"]
    times = {k: ct[k]["solve_seconds"] for k in ("ball", "box", "cylinder")}
    ratio = times["cylinder"] / (0.5 * (times["ball"] + times["box"]))
    similar = max(times["ball"], times["box"]) / min(times["ball"], times["box"])
    time_ok = 1.5 <= ratio <= 3.0 and similar <= 1.5
    spread = {q: max(ct[k][q] for k in ct) / min(ct[k][q] for k in ct) for q in ("J1", "J2")}
    sweep = pick["j1_against_n"]
    j1 = [v for v in sweep["J1"] if v is not None]
    fig5_ok = j1[-1] < 1e-3 * j1[0] and sweep["rises"] >= 3
    a, c, s = pick["approximating"], pick["constrained"], pick["smoothing"]
    fig6_ok = differs_by(c["J2"], s["J2"]) and s["max_violation_ratio"] > 1.05 and c["max_violation_ratio"] <= 1 + 1e-6
    second = [s["mean_second_derivative"], c["mean_second_derivative"], a["mean_second_derivative"]]
    fig7_ok = (
        order_verdict(second, increasing=True) == REPRODUCED
        and c["mean_second_derivative"] <= 0.75 * pick["input"]["mean_second_derivative"]
    )
    return [
        claim(
            "000",
            "Sec. III-B",
            "ball- and polyhedron-type constraints lead to similar computation times, while the more complex "
            "constraint based on cylinders leads to a duration that is approximately double",
            "cylinder solve time / mean of ball and box in [1.5, 3], ball / box within a factor 1.5",
            _verdict(time_ok),
            "solve "
            + ", ".join(f"{k} {v:.2f} s" for k, v in times.items())
            + f" (cylinder x{ratio:.2f}; ball/box x{similar:.2f})",
            "As in the paper."
            if time_ok
            else "Our solver is a working-set QP, not the paper's solver, and times "
            "are measured in a shared run; the cylinder's cost relative to the ball depends on both.",
        ),
        claim(
            "000",
            "Sec. III-B",
            "the variation is rather marginal, and from this point of view, the three methods are almost equivalent",
            "J1 and J2 of ball, box and cylinder each within a factor 1.25",
            _verdict(spread["J1"] <= 1.25 and spread["J2"] <= 1.25),
            ", ".join(
                f"{k}: J1 {ct[k]['J1']:.4g}, J2 {ct[k]['J2']:.4g}, N + 1 = {ct[k]['n_control_points']}" for k in ct
            ),
            "The three constraint types give similar J1 and J2."
            if spread["J1"] <= 1.25 and spread["J2"] <= 1.25
            else "On our winding sample the constraint types bound different sets (the box admits up to sqrt(3) rho "
            "on a diagonal, the cylinder allows rho along the path), and the tube acts at many samples, so J1 and J2 "
            "differ by more than a quarter.",
        ),
        claim(
            "000",
            "Sec. III-C, Fig. 5",
            "this error decreases as N grows, even if the trend is not strictly monotonic, and many local minima are "
            "present",
            "pick-and-place stand-in: J1 at N + 1 = 145 below 1e-3 of J1 at N + 1 = 4, with at least 3 rises between",
            _verdict(fig5_ok),
            f"J1 {j1[0]:.3g} at N + 1 = 4, {j1[-1]:.3g} at N + 1 = {sweep['n_control_points'][-1]}; "
            f"{sweep['rises']} rises",
            "As in Fig. 5: fixed knot spacing moves the knots with N."
            if fig5_ok
            else "J1 falls monotonically or does not reach the interpolation at N + 1 = n + 1.",
        ),
        claim(
            "000",
            "Sec. III-C, Fig. 6",
            "It is clear that the unconstrained trajectory is the smoothest one, but it collides with the obstacles "
            "being not included in the feasible region.",
            "lambda = 0.01: J2(constrained) > J2(smoothing) by 5 %, smoothing's max deviation / rho > 1.05, "
            "constrained's <= 1",
            _verdict(fig6_ok),
            f"J2 smoothing {s['J2']:.4g}, constrained {c['J2']:.4g}, approximating {a['J2']:.4g}; max deviation / rho "
            f"smoothing {s['max_violation_ratio']:.3g}, constrained {c['max_violation_ratio']:.4g}",
            "As in Fig. 6." if fig6_ok else "On our stand-in the smoothing spline stays in the feasible region.",
        ),
        claim(
            "000",
            "Sec. III-C, Fig. 7",
            "the constrained B-spline curve exhibits intermediate values between the unconstrained smoothing B-spline "
            "and the approximating B-spline, with a substantial reduction with respect to the input trajectory",
            "mean ||d2s/du2||: smoothing < constrained < approximating (5 % apart), constrained <= 0.75 x the input's",
            _verdict(fig7_ok),
            f"mean ||d2s/du2|| smoothing {second[0]:.4g}, constrained {second[1]:.4g}, approximating {second[2]:.4g}, "
            f"input {pick['input']['mean_second_derivative']:.4g} m",
            "As in Fig. 7." if fig7_ok else "The constrained spline's second derivative is not between the others'.",
        ),
        claim(
            "000",
            "Sec. III-C",
            "the minimum value of N that guarantees the compliance of the approximating B-spline trajectory with all "
            "the constraints",
            "none: the paper's input and bounds are not published",
            NOT_TESTABLE,
            f"our stand-in: N = {pick['N']} (paper: 14)",
            "The minimum N depends on the input trajectory and its bounds; the paper shows them only as a picture "
            "(Fig. 4), so the value 14 cannot be recomputed.",
        ),
    ]


def claims_000(measured: dict) -> list[dict]:
    """Paper 000's claims with verdicts."""
    p0 = measured["p000"]
    return [*_table2(p0), *_table3(p0), *_table1(p0), *_jerk(p0), *_orientation_and_semg(p0), *_splines(p0)]
