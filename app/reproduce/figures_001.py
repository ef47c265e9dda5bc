"""Paper 001's figures: convexity (Fig. 2), still target (Fig. 3), center reaching (Fig. 5),
target following (Fig. 6), DSJ (Table I) and the phase's acceleration by curvature."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import MaxNLocator

from app.metrics import force_off_tangent, moving_average
from app.reproduce.figures import COLORS, LABELS, legend_below, legend_outside, png, readable
from app.reproduce.guidance_runs import FORCE_WINDOW
from app.reproduce.paper import paper_values

__all__ = ["FIGURES_001"]


def convexity(series: dict, measured: dict):
    s, m = series["p001"]["convexity"], measured["p001"]["convexity"]
    fig, ax = plt.subplots(figsize=(8, 4))
    for key, cost in s["costs"].items():
        ax.plot(100 * s["offsets"], 1e4 * cost, lw=1.2, label=f"deviation {key} r")
    ax.axhline(0, color="k", lw=0.6)
    ax.set(xlabel="s - s_bar [cm]", ylabel="c(s) - c(s_bar) [cm^2]")
    legend_outside(ax)
    readable(ax)
    return png(fig), (
        "Fig. 2: the closest-point cost c(s) = ||x - mu(s)||^2 of eq. (5) around the most curved point mu(s_bar) of "
        f"the target-following curve (osculating radius r = {100 * m['radius_m']:.1f} cm), for x moved along the "
        "principal normal by the given fraction of r; at r (the osculating centre) the cost is flat, beyond it s_bar "
        "is a local maximum."
    )


def still_target(series: dict, measured: dict):
    f3 = series["p001"]["fig3"]
    fig, ax = plt.subplots(figsize=(8, 4))
    for key, value in f3.items():
        ax.plot(value["t"], value["s_dot"], lw=1.2, label=f"c2 = {key}")
    ax.axhline(0, color="k", lw=0.6)
    ax.set(xlabel="t [s]", ylabel="s_dot [m/s]")
    legend_outside(ax)
    readable(ax)
    window = measured["p001"]["fig3"][0]["window"]
    return png(fig), (
        "Fig. 3: the LQT phase velocity toward a still hand (the still-target scenario, no tremor) for three c2; "
        f"c1 = 400, c3 = 0.01, R = 1e-5, T_W = {window} steps at 1 kHz."
    )


def _force_angle(force: np.ndarray, reference: np.ndarray, min_force: float = 1.0) -> np.ndarray:
    """Signed angle of F from a reference direction in the x-y plane [rad]; NaN below min_force [N]."""
    cross = reference[0] * force[:, 1] - reference[1] * force[:, 0]
    angle = np.arctan2(cross, force[:, :2] @ reference[:2])
    return np.where(np.linalg.norm(force, axis=1) >= min_force, angle, np.nan)


def center_reaching(series: dict, measured: dict):
    logs, rates = series["p001"]["center"], series["p001"]["center_rates"]
    cr = measured["p001"]["center_reaching"]
    center = np.array(cr["osculating_center"])
    fig = plt.figure(figsize=(14, 7.5))
    grid = fig.add_gridspec(2, 3, wspace=0.45, hspace=0.6)
    ax = fig.add_subplot(grid[0, 0])
    window = slice(0, min(6000, len(logs["gn"].t)))  # the first 6 s, as Fig. 5(b)
    for law in ("gn", "lqt"):
        ax.plot(logs[law].x[window, 0], logs[law].x[window, 1], color=COLORS[law], lw=0.8, label=LABELS[law])
    ax.plot(*center[:2], "k+", ms=12, label="osculating centre")
    ax.xaxis.set_major_locator(MaxNLocator(3))
    ax.set(xlabel="x [m]", ylabel="y [m]", title="(b) end effector, first 6 s")
    legend_below(ax)
    dist = fig.add_subplot(grid[1, 0])
    for law in ("gn", "lqt", "vm"):
        error = np.linalg.norm(logs[law].x - logs[law].target, axis=1)
        dist.plot(logs[law].t, 100 * error, color=COLORS[law], lw=0.8, label=LABELS[law])
    dist.set(xlabel="t [s]", ylabel="||x - goal|| [cm]", yscale="log", title="(b) distance from the hand's goal")
    legend_below(dist)
    start = logs["gn"].x[0]
    reach = (center - start) / np.linalg.norm(center - start)
    a1, a2 = fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, 1])
    for law in ("gn", "lqt"):
        force = moving_average(logs[law].force, FORCE_WINDOW)
        t = logs[law].t[FORCE_WINDOW - 1 :]
        a1.plot(t, np.linalg.norm(force, axis=1), color=COLORS[law], lw=0.8, label=LABELS[law])
        a2.plot(t, _force_angle(force, reach), color=COLORS[law], lw=0.8, label=LABELS[law])
    a1.set(ylabel="|F| [N]", xlabel="t [s]", title="(c) force modulus")
    a2.set(ylabel="angle(F) from the reach [rad]", xlabel="t [s]", title="(c) force argument")
    b1, b2 = fig.add_subplot(grid[0, 2]), fig.add_subplot(grid[1, 2])
    laws = [law for law in ("gn", "lqt", "vm") if law in rates]
    b1.boxplot(
        [rates[law][0] for law in laws], tick_labels=[LABELS[law] for law in laws], showfliers=False, whis=(5, 95)
    )
    b1.set(ylabel="d|F|/dt near the EDS [N/s]", title="(d) all runs, near the EDS")
    b2.boxplot(
        [rates[law][1] for law in laws], tick_labels=[LABELS[law] for law in laws], showfliers=False, whis=(5, 95)
    )
    b2.set(yscale="log", ylabel="d angle(F)/dt near the EDS [rad/s]", title="(e) all runs, near the EDS")
    readable(ax, dist, a1, a2, b1, b2)
    settings = measured["p001"]["settings"]
    return png(fig), (
        "Fig. 5, center reaching: simulated users push toward the osculating centre of a half circle (r = "
        f"{100 * cr['radius_m']:.0f} cm); LQT c1 = 47.8, c2 = 0.02, c3 = 0.01, R = 1e-5; tremor "
        f"{1000 * settings['tremor_m']:.1f} mm. (b) the first 6 s of user 1, and the end effector's "
        "distance from the hand's goal (VM coincides with LQT); (c) "
        f"force smoothed over {FORCE_WINDOW} samples (20 ms), its argument measured in the plane of the curve from "
        "the reach direction (shown where |F| >= 1 N); (d), (e) samples where the margin of eq. (8) is below 0.2, "
        f"all {settings['center_users']} users, boxes 25-75 %, whiskers 5-95 %."
    )


def target_following(series: dict, measured: dict):
    logs = series["p001"]["target"]
    fig = plt.figure(figsize=(15, 8))
    grid = fig.add_gridspec(2, 3, wspace=0.45, hspace=0.4)
    ax = fig.add_subplot(grid[:, 0], projection="3d")
    any_log = next(iter(logs.values()))
    ax.plot(*any_log.target.T, color="k", lw=1.5, label="target on mu")
    for law in ("gc", "vm", "lqt", "gn"):
        ax.plot(*logs[law].x.T, color=COLORS[law], lw=0.6, label=LABELS[law])
    ax.set(xlabel="x [m]", ylabel="y [m]", zlabel="z [m]", title="(b) end effector")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.02), ncol=3)
    laws = list(logs)
    c, d = fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, 1])
    norms, off = [], []
    for law in laws:
        log = logs[law]
        force = moving_average(log.force, FORCE_WINDOW)
        norms.append(np.linalg.norm(force, axis=1))
        tangent = np.gradient(log.reference, axis=0)
        tangent = np.where(np.linalg.norm(tangent, axis=1, keepdims=True) > 0, tangent, [[1.0, 0.0, 0.0]])
        off.append(force_off_tangent(force, tangent[FORCE_WINDOW - 1 :]))
    c.boxplot(norms, tick_labels=[LABELS[law] for law in laws], showfliers=False, whis=(5, 95))
    c.set(ylabel="||F|| [N]", title="(c) force norm")
    d.boxplot(off, tick_labels=[LABELS[law] for law in laws], showfliers=False, whis=(5, 95))
    d.set(ylabel="||F|| - |F_tau| [N]", title="(d) force off the tangent")
    e1, e2 = fig.add_subplot(grid[0, 2]), fig.add_subplot(grid[1, 2])
    for law, style, order in (("vm", "-", 1), ("lqt", "-", 2), ("gn", "--", 3)):  # GN dashed on top of VM
        log = logs[law]
        window = slice(max(0, len(log.t) - 3000), len(log.t))  # the last 3 s, after the LQT's start-up
        e1.plot(log.t[window], log.s_dot[window], color=COLORS[law], ls=style, lw=0.8, zorder=order, label=LABELS[law])
        e2.plot(log.t[window], log.s_ddot[window], color=COLORS[law], ls=style, lw=0.8, zorder=order, label=LABELS[law])
    e1.set(ylabel="s_dot [m/s]", xlabel="t [s]", title="(e) phase velocity, last 3 s")
    e2.set(ylabel="s_ddot [m/s^2]", xlabel="t [s]", title="(e) phase acceleration, last 3 s")
    legend_outside(e1)
    readable(c, d, e1, e2)
    settings = measured["p001"]["settings"]
    return png(fig), (
        f"Fig. 6, target following of one simulated user: the target moves at {100 * settings['target_speed_m_s']:g} "
        f"cm/s along a {settings['target_path_length_m']:.2f} m figure-eight for {settings['target_duration_s']:g} s, "
        f"tremor {1000 * settings['tremor_m']:.1f} mm; LQT c1 = 400, c2 = 0.14, c3 = 0.01, R = 1e-5. (c), (d) force "
        f"smoothed over {FORCE_WINDOW} samples, boxes 25-75 %, whiskers 5-95 %; (e) GN is dashed because it "
        "coincides with VM."
    )


def dsj_bars(series: dict, measured: dict):
    paper, tf = paper_values(), measured["p001"]["target_following"]
    laws = ("gn", "lqt", "vm", "gc")
    x = np.arange(4)
    fig, (a, b) = plt.subplots(1, 2, figsize=(13, 3.8))
    a.bar(
        x[:3] - 0.27,
        [tf[k]["with_tremor"]["dsj_phase_printed"] for k in laws[:3]],
        0.27,
        label="ours, as printed",
        color="tab:blue",
    )
    a.bar(
        x[:3], [tf[k]["with_tremor"]["dsj_phase"] for k in laws[:3]], 0.27, label="ours, of the jerk", color="tab:cyan"
    )
    a.bar(x[:3] + 0.27, [paper[f"p001.table1.{k}.dsj_phase"].value for k in laws[:3]], 0.27, label="paper", color="0.6")
    a.set_xticks(x[:3], [LABELS[k] for k in laws[:3]])
    a.set(yscale="log", ylabel="DSJ(s) [-]")
    b.bar(
        x - 0.27,
        [tf[k]["with_tremor"]["dsj_position_printed"] for k in laws],
        0.27,
        label="ours, as printed",
        color="tab:blue",
    )
    b.bar(x, [tf[k]["with_tremor"]["dsj_position"] for k in laws], 0.27, label="ours, of the jerk", color="tab:cyan")
    b.bar(x + 0.27, [paper[f"p001.table1.{k}.dsj_position"].value for k in laws], 0.27, label="paper", color="0.6")
    b.set_xticks(x, [LABELS[k] for k in laws])
    b.set(yscale="log", ylabel="DSJ(x) [-]")
    legend_outside(b)
    readable(a, b)
    fig.subplots_adjust(wspace=0.3)
    settings = measured["p001"]["settings"]
    return png(fig), (
        "Table I's DSJ per law in target following with tremor: eq. (21) as printed (tau times the sum of squared "
        "second derivatives, tau = T^5 / L^2), the same sum of the squared jerk, and the paper's; ours with T = "
        f"{settings['target_duration_s']:g} s, L = {settings['target_path_length_m']:.2f} m, x smoothed over 20 "
        "samples."
    )


def vibration(series: dict, measured: dict):
    tf = measured["p001"]["target_following"]
    laws = ("gn", "lqt", "vm")
    x = np.arange(3)
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.8), sharey=True)
    for ax, condition, title in (
        (axes[0], "with_tremor", "with tremor"),
        (axes[1], "without_tremor", "without tremor"),
    ):
        high = [tf[k][f"vibration_{condition}"]["s_ddot_rms_high_curvature"] for k in laws]
        low = [tf[k][f"vibration_{condition}"]["s_ddot_rms_low_curvature"] for k in laws]
        ax.bar(x - 0.2, high, 0.4, label="most curved quarter", color="tab:orange")
        ax.bar(x + 0.2, low, 0.4, label="least curved quarter", color="tab:gray")
        ax.set_xticks(x, [LABELS[k] for k in laws])
        ax.set(yscale="log", title=title)
        readable(ax)
    axes[0].set_ylabel("RMS s_ddot [m/s^2]")
    legend_outside(axes[1])
    return png(fig), (
        "The phase's acceleration (differences of s_dot) where the figure-eight is most and least curved (top and "
        f"bottom quartile of the curvature at s_t), after the first {measured['p001']['settings']['startup_s']:g} s "
        "of target following."
    )


FIGURES_001 = (
    ("fig2", "Paper 001, Fig. 2: the closest-point cost near the osculating centre", convexity),
    ("fig3", "Paper 001, Fig. 3: LQT phase velocity toward a still target", still_target),
    ("fig5", "Paper 001, Fig. 5: center reaching near the EDS", center_reaching),
    ("fig6", "Paper 001, Fig. 6: target following", target_following),
    ("dsj", "Paper 001, Table I: DSJ of phase and position", dsj_bars),
    ("vibration", "Paper 001, Sec. IV-C: phase acceleration by curvature", vibration),
)
