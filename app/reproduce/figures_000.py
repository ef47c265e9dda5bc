"""Paper 000's figures: stiffness and tube, paths, Table I and III, pick-and-place, orientation, jerk."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from app.reproduce.figures import legend_below, legend_outside, png, readable
from app.reproduce.paper import paper_values
from app.reproduce.rows import percent_change

__all__ = ["FIGURES_000"]


def stiffness_tolerance(series: dict, measured: dict):
    s, st = series["p000"], measured["p000"]["stiffness"]
    fig, (a, b) = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True)
    a.plot(s["t"], s["stiffness_truth"], color="0.6", lw=3, label="requested (generating profile)")
    a.plot(s["t"], s["stiffness_semg"], color="tab:orange", lw=1, label="from sEMG (MVC-calibrated)")
    a.plot(s["t"], s["stiffness"], color="k", lw=0.8, ls="--", label="demonstration's column")
    a.set_ylabel("stiffness sigma [-]")
    legend_outside(a)
    b.fill_between(s["t"], 0, 1000 * s["tolerance"], color="tab:blue", alpha=0.2, label="tolerance rho_j (eq. 3)")
    b.plot(s["t"], 1000 * s["deviation"], color="tab:blue", lw=0.8, label="||s(u_j) - q_j||, optimized")
    b.set(ylabel="distance [mm]", xlabel="t [s]")
    legend_outside(b)
    readable(a, b)
    over = int(np.sum(s["deviation"] > s["tolerance"] * (1 + 1e-9)))
    caption = (
        "Top: the stiffness the task asks for, the one estimated from the shipped sEMG, and the demonstration's "
        "stiffness column. Bottom: the tolerance rho_j from it (rho 5-25 mm, lambda 1e-5, "
        f"{st['constraint']} constraints) and the Euclidean distance of the optimized spline from each sample. "
        f"The distance exceeds rho_j at {over} of {len(s['t'])} samples (at most {st['max_deviation_over_rho']:.3f} "
        "rho_j): the cylinder bounds the error across the path by rho_j and along it by rho_j separately, so its "
        "Euclidean norm may reach sqrt(2) rho_j; every sample meets its cylinder (max violation ratio "
        f"{st['max_violation_ratio']:.4f})."
    )
    return png(fig), caption


def paths_and_speed(series: dict, measured: dict):
    s = series["p000"]
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.2))
    a.plot(s["position"][:, 0], s["position"][:, 1], color="tab:red", lw=0.8, label="demonstrated")
    a.plot(s["optimized"][:, 0], s["optimized"][:, 1], color="k", lw=1.2, label="constrained smoothing B-spline")
    a.set(xlabel="x [m]", ylabel="y [m]")
    a.set_aspect("equal")
    legend_outside(a)
    raw, optimized = s["speed"]
    u = (s["t"] - s["t"][0]) / (s["t"][-1] - s["t"][0])
    b.plot(u, raw, color="tab:red", lw=0.6, label="demonstrated (finite differences)")
    b.plot(u, optimized, color="k", lw=1.2, label="optimized (closed form)")
    b.set(xlabel="u [-]", ylabel="speed [m/s]")
    legend_outside(b)
    readable(a, b)
    fig.subplots_adjust(wspace=0.9)
    return png(fig), (
        "Left: the obstacle course seen from above, the demonstration and the constrained smoothing B-spline "
        "(rho 5-25 mm, lambda 1e-5, cylinders). Right: the speed along the normalized time u, by finite differences "
        "for the demonstration and in closed form for the spline."
    )


def joint_table(series: dict, measured: dict):
    t1, paper = measured["p000"]["table1"], paper_values()
    joints = np.arange(1, 8)
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.8))
    panels = (
        ("pav_tracking_error", "PAV tracking error", (("pav_tracking_error", "ours", "tab:blue"),)),
        (
            "pav_torque",
            "PAV torque",
            (
                ("pav_torque", "ours, with gravity", "tab:cyan"),
                ("pav_torque_without_gravity", "ours, tau - g(q)", "tab:blue"),
            ),
        ),
    )
    for ax, (paper_key, label, ours) in zip(axes, panels, strict=True):
        width = 0.8 / (len(ours) + 1)
        for k, (key, name, color) in enumerate(ours):
            change = [percent_change(a, b) for a, b in zip(t1["original"][key], t1["optimized"][key], strict=True)]
            ax.bar(joints - 0.4 + width * (k + 0.5), change, width, label=name, color=color)
        printed = [paper[f"p000.table1.delta.{paper_key}.{i}"].value for i in range(7)]
        ax.bar(joints - 0.4 + width * (len(ours) + 0.5), printed, width, label="paper (printed Delta %)", color="0.6")
        ax.axhline(0, color="k", lw=0.8)
        ax.set(xlabel="joint", ylabel=f"{label} change [%]")
        legend_outside(ax)
        readable(ax)
    fig.subplots_adjust(wspace=0.9)
    return png(fig), (
        "Change of the peak absolute joint tracking error (left) and torque (right) from the demonstrated to the "
        "optimized trajectory, executed on the simulated Panda with its joint impedance controller; the torque "
        "with and without the gravity load g(q) of the Pinocchio model, beside the paper's printed Delta % column."
    )


def execution_traces(series: dict, measured: dict):
    s = series["p000"]
    fig, axes = plt.subplots(3, 2, figsize=(12, 7), sharex=True)
    rows = (
        ("execution_error", 1000.0, "q* - q [mrad]"),
        ("execution_torque", 1.0, "tau [N m]"),
        ("execution_torque_without_gravity", 1.0, "tau - g(q) [N m]"),
    )
    for col, label in enumerate(("demonstrated", "optimized")):
        for row, (key, scale, unit) in enumerate(rows):
            axes[row, col].plot(s["execution_t"], scale * s[key][col], lw=0.6)
            axes[row, 0].set_ylabel(unit)
        axes[0, col].set_title(label)
        axes[-1, col].set_xlabel("t [s]")
    axes[0, 1].legend([f"joint {i}" for i in range(1, 8)], fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    readable(*axes.ravel())
    return png(fig), (
        "Joint tracking errors, commanded torques and torques without gravity along the execution of the "
        "demonstrated (left) and the optimized (right) trajectory on the simulated Panda (1 kHz physics)."
    )


def table3_plane(series: dict, measured: dict):
    paper = paper_values()
    keys = ("approximated", "constrained_half_rho", "constrained_rho", "constrained_double_rho", "smoothing")
    labels = ("lambda = 0", "rho*/2", "rho*", "2 rho*", "smoothing")
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for table, marker, name in (
        ("table3", "s", "ours, Alg. 1's N + 1 per row"),
        ("table3_one_n", "o", "ours, one N + 1"),
    ):
        t3 = measured["p000"][table]
        ax.plot([t3[k]["J1"] for k in keys], [t3[k]["J2"] for k in keys], marker=marker, label=name)
    ax.plot(
        [paper[f"p000.table3.{k}.J1"].value for k in keys],
        [paper[f"p000.table3.{k}.J2"].value for k in keys],
        marker="^", color="0.5", label="paper",
    )  # fmt: skip
    t3 = measured["p000"]["table3_one_n"]
    for k, label in zip(keys, labels, strict=True):
        ax.annotate(label, (t3[k]["J1"], t3[k]["J2"]), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.set(xscale="log", yscale="log", xlabel="J1 [m^2]", ylabel="J2 [m^2]")
    legend_outside(ax)
    readable(ax)
    return png(fig), (
        "Table III's five splines as points (J1, J2): ours on the obstacle course with Alg. 1's N + 1 per row and "
        "with one N + 1 for all, and the paper's (subject S1). lambda = 1e-5, rho* = 5-25 mm, cylinders."
    )


def control_points(series: dict, measured: dict):
    cp = measured["p000"]["control_points"]
    fig, ax = plt.subplots(figsize=(6, 3.8))
    ax.plot(np.array(cp["rho_max_m"]) * 1000, cp["n_control_points"], "o-")
    ax.set(xscale="log", yscale="log", xlabel="rho_max [mm] (rho_min = rho_max / 5)", ylabel="N + 1 [-]")
    readable(ax)
    return png(fig), (
        "Our sweep (the paper has none): the N + 1 that Alg. 1 finds on the obstacle course as the whole tolerance "
        "range is scaled, lambda = 1e-5, cylinders."
    )


def pick_and_place(series: dict, measured: dict):
    s, m = series["p000"]["pick_and_place"], measured["p000"]["pick_and_place"]
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(14, 4))
    a.plot(s["points"][:, 1], s["points"][:, 2], "r.", ms=3, label="input q_j (145)")
    styles = (("approximating", "tab:orange", "s_a, approximating"), ("smoothing", "tab:green", "s_s, smoothing"),
              ("constrained", "k", "s_c, constrained"))  # fmt: skip
    for name, color, label in styles:
        a.plot(s[name][0][:, 1], s[name][0][:, 2], color=color, lw=1.2, label=label)
        c.plot(s["u"], np.linalg.norm(s[name][2], axis=1), color=color, lw=1.0, label=label)
    y, z, rho = s["points"][:, 1], s["points"][:, 2], s["tolerance"]
    a.fill_between(y, z - rho, z + rho, color="0.85", lw=0, label="feasible region, q_j +- rho_j in z")
    a.set(xlabel="y [m]", ylabel="z [m]")
    legend_below(a, ncol=2)
    sweep = m["j1_against_n"]
    b.plot(sweep["n_control_points"], sweep["J1"], ".-", lw=0.8)
    b.set(yscale="log", xlabel="N + 1 [-]", ylabel="J1, approximating spline [m^2]")
    c.plot(s["u"], np.linalg.norm(s["input_derivatives"][1], axis=1), color="r", lw=0.5, label="input (differences)")
    c.set(yscale="log", xlabel="u [-]", ylabel="||d2s/du2|| [m]")
    legend_below(c, ncol=2)
    readable(a, b, c)
    fig.subplots_adjust(wspace=0.35)
    return png(fig), (
        "Our stand-in for the pick-and-place example of Sec. III-C (the paper's input is not published): 145 "
        "samples with wobble and an involuntary movement, tolerance 4 mm at the pick and the place, 8 mm over the "
        f"obstacle (the grey band shows q_j +- rho_j in z), "
        f"30 mm elsewhere, ball constraints. Left (Fig. 6): the paths, Alg. 1's N = {m['N']}, lambda = "
        f"{m['lambda']:g}. Middle (Fig. 5): J1 of the approximating spline against N + 1 from 4 to 145. Right "
        "(Fig. 7): the norm of the second derivative with respect to u."
    )


def orientation(series: dict, measured: dict):
    o = series["p000"]["orientation"]
    fig, axes = plt.subplots(3, 1, figsize=(10, 6), sharex=True)
    for axis, (ax, name) in enumerate(zip(axes, ("r_x", "r_y", "r_z"), strict=True)):
        demonstrated = np.degrees(o["demonstrated"][:, axis])
        band = np.degrees(o["tolerance"])
        ax.fill_between(
            o["u"], demonstrated - band, demonstrated + band, color="tab:blue", alpha=0.2, lw=0, label="bounds"
        )
        ax.plot(o["u"], demonstrated, color="tab:red", lw=0.6, label="demonstrated")
        ax.plot(o["u"], np.degrees(o["optimized"][:, axis]), color="k", lw=1.0, label="optimized")
        ax.set_ylabel(f"{name} [deg]")
    legend_outside(axes[0])
    axes[-1].set_xlabel("u [-]")
    readable(*axes)
    return png(fig), (
        "The tilted welding demonstration's orientation as a rotation vector relative to its mean orientation (the "
        "coordinates the box constraint bounds), demonstrated and optimized, with the bounds of 0.1-1 degree from "
        "the stiffness, against the normalized time u."
    )


def two_way(series: dict, measured: dict):
    o = series["p000"]["orientation"]
    at_left, at_home, at_right = o["split"]
    legs = (
        (slice(0, at_left + 1), "-", "out, left"),
        (slice(at_left, at_home + 1), "--", "back, left"),
        (slice(at_home, at_right + 1), "-", "out, right"),
        (slice(at_right, None), "--", "back, right"),
    )
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), sharey=True)
    for ax, key, title in ((axes[0], "position", "(a) demonstrated"), (axes[1], "position_optimized", "(b) optimized")):
        for leg, style, label in legs:
            ax.plot(o[key][leg, 1], o[key][leg, 2], ls=style, lw=0.9, label=label)
        ax.set(xlabel="y [m]", title=title)
    axes[0].set_ylabel("z [m]")
    legend_outside(axes[1])
    readable(*axes)
    gaps = measured["p000"]["orientation"]["two_way"]
    return png(fig), (
        "Fig. 16: the tilted welding path in the y-z plane, each excursion's outbound leg solid and its return "
        "dashed; mean gap between the legs "
        + ", ".join(
            f"{s} {1000 * gaps[s]['demonstrated_gap_m']:.2f} -> {1000 * gaps[s]['optimized_gap_m']:.2f} mm"
            for s in ("left", "right")
        )
        + " (demonstrated -> optimized)."
    )


def jerk_levels(series: dict, measured: dict):
    jerk = measured["p000"]["jerk"]
    levels = ("minimum", "intermediate", "highest")
    x = np.arange(3)
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.8))
    for ax, stat, label in (
        (axes[0], "mav", "jerk MAV [m/s^3]"),
        (axes[1], "mhav_printed", "jerk MHAV as printed [m/s^3]"),
    ):
        ax.bar(x - 0.2, [jerk[k]["demonstration"][stat] for k in levels], 0.4, label="demonstrated", color="tab:red")
        ax.bar(x + 0.2, [jerk[k]["optimized"][stat] for k in levels], 0.4, label="optimized", color="k")
        ax.set_xticks(x, levels)
        ax.set(yscale="log", ylabel=label, xlabel="requested stiffness level")
        readable(ax)
    legend_outside(axes[1])
    fig.subplots_adjust(wspace=0.35)
    return png(fig), (
        "Fig. 21 (a)-(d) on one synthetic demonstration: jerk MAV (left) and MHAV (right; the mean of the rectified "
        "jerk values above 1.5 times their interquartile range, as Sec. VI-D defines it) per requested stiffness "
        "level, demonstrated (finite differences at 100 Hz) and optimized (closed form)."
    )


# (id, title, function returning (png, caption))
FIGURES_000 = (
    (
        "stiffness-tolerance",
        "Paper 000, Fig. 10 / 12: stiffness and tolerance along the demonstration",
        stiffness_tolerance,
    ),
    ("paths", "Paper 000, Fig. 10-11: demonstrated and optimized path and speed", paths_and_speed),
    ("table1", "Paper 000, Table I: change of the peak joint error and torque", joint_table),
    ("execution", "Paper 000, Fig. 13: joint errors and torques on the simulated Panda", execution_traces),
    ("table3", "Paper 000, Table III: J1 against J2", table3_plane),
    ("control-points", "Paper 000, Alg. 1: N + 1 against the tolerance (our sweep)", control_points),
    ("pick-and-place", "Paper 000, Figs. 5-7: the pick-and-place example", pick_and_place),
    ("orientation", "Paper 000, Fig. 17: orientation of the tilted welding demonstration", orientation),
    ("two-way", "Paper 000, Fig. 16: the two-way welding path", two_way),
    ("jerk", "Paper 000, Fig. 21: jerk MAV and MHAV by stiffness level", jerk_levels),
)
