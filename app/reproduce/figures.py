"""The report's figures with matplotlib (Agg backend), each returned as PNG bytes.

One function per figure of the papers that the simulation can redraw; each takes the arrays the
runs returned and the measured numbers.
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from app.metrics import moving_average  # noqa: E402
from app.reproduce.comparison import percent_change  # noqa: E402
from app.reproduce.guidance_runs import FORCE_WINDOW  # noqa: E402

__all__ = ["FIGURES", "render_figures"]

COLORS = {"gn": "tab:red", "lqt": "tab:blue", "vm": "tab:green", "gc": "tab:purple"}


def _png(fig) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    return buffer.getvalue()


def stiffness_tolerance(series: dict, measured: dict) -> bytes:
    """Paper 000 Fig. 10 / 12: stiffness, tolerance and deviation along the demonstration."""
    s = series["p000"]
    fig, (a, b) = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    a.plot(s["t"], s["stiffness_truth"], color="0.6", lw=3, label="requested (generating profile)")
    a.plot(s["t"], s["stiffness_semg"], color="tab:orange", lw=1, label="from sEMG (MVC-calibrated)")
    a.plot(s["t"], s["stiffness"], color="k", lw=0.8, ls="--", label="demonstration's column")
    a.set_ylabel("stiffness sigma [-]")
    a.legend(loc="upper right", fontsize=8)
    b.fill_between(s["t"], 0, 1000 * s["tolerance"], color="tab:blue", alpha=0.2, label="tolerance rho_j (eq. 3)")
    b.plot(s["t"], 1000 * s["deviation"], color="tab:blue", lw=0.8, label="||s(u_j) - q_j|| optimized")
    b.set(ylabel="[mm]", xlabel="t [s]")
    b.legend(loc="upper right", fontsize=8)
    return _png(fig)


def paths_and_speed(series: dict, measured: dict) -> bytes:
    """Paper 000 Fig. 10-11: the demonstrated and the optimized path, and their speed."""
    s = series["p000"]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    a.plot(s["position"][:, 0], s["position"][:, 1], color="tab:red", lw=0.8, label="demonstrated")
    a.plot(s["optimized"][:, 0], s["optimized"][:, 1], color="k", lw=1.2, label="constrained smoothing B-spline")
    a.set(xlabel="x [m]", ylabel="y [m]")
    a.set_aspect("equal")
    a.legend(fontsize=8)
    raw, optimized = s["speed"]
    u = (s["t"] - s["t"][0]) / (s["t"][-1] - s["t"][0])
    b.plot(u, raw, color="tab:red", lw=0.6, label="demonstrated (finite differences)")
    b.plot(u, optimized, color="k", lw=1.2, label="optimized (closed form)")
    b.set(xlabel="u [-]", ylabel="speed [m/s]")
    b.legend(fontsize=8)
    return _png(fig)


def joint_table(series: dict, measured: dict) -> bytes:
    """Paper 000 Table I / Fig. 13: PAV per joint, original against optimized, ours and the paper's."""
    from app.reproduce.paper import paper_values

    t1 = measured["p000"]["table1"]
    paper = paper_values()
    joints = np.arange(1, 8)
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    for ax, key, label in zip(axes, ("pav_tracking_error", "pav_torque"), ("tracking error", "torque"), strict=True):
        ours = [percent_change(a, b) for a, b in zip(t1["original"][key], t1["optimized"][key], strict=True)]
        theirs = [
            percent_change(
                paper[f"p000.table1.original.{key}.{i}"].value, paper[f"p000.table1.optimized.{key}.{i}"].value
            )
            for i in range(7)
        ]
        ax.bar(joints - 0.2, ours, 0.4, label="ours", color="tab:blue")
        ax.bar(joints + 0.2, theirs, 0.4, label="paper", color="0.6")
        ax.axhline(0, color="k", lw=0.8)
        ax.set(xlabel="joint", ylabel=f"PAV {label} change [%]")
        ax.legend(fontsize=8)
    return _png(fig)


def execution_traces(series: dict, measured: dict) -> bytes:
    """Paper 000 Fig. 13: joint tracking errors and torques along the execution."""
    s = series["p000"]
    fig, axes = plt.subplots(2, 2, figsize=(11, 5), sharex=True)
    for col, (label, index) in enumerate((("original", 0), ("optimized", 1))):
        axes[0, col].plot(s["execution_t"], 1000 * s["execution_error"][index], lw=0.6)
        axes[0, col].set_title(label)
        axes[1, col].plot(s["execution_t"], s["execution_torque"][index], lw=0.6)
        axes[1, col].set_xlabel("t [s]")
    axes[0, 0].set_ylabel("q* - q [mrad]")
    axes[1, 0].set_ylabel("tau [N m]")
    axes[0, 1].legend([f"joint {i}" for i in range(1, 8)], fontsize=7, ncol=2)
    return _png(fig)


def table3_plane(series: dict, measured: dict) -> bytes:
    """Paper 000 Table III as points in the (J1, J2) plane."""
    from app.reproduce.paper import paper_values

    paper = paper_values()
    keys = ("approximated", "constrained_half_rho", "constrained_rho", "constrained_double_rho", "smoothing")
    labels = ("lambda = 0", "rho*/2", "rho*", "2 rho*", "smoothing")
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for table, marker, name in (
        ("table3", "s", "ours, Alg. 1's N + 1 per row"),
        ("table3_one_n", "o", "ours, one N + 1"),
    ):
        t3 = measured["p000"][table]
        ax.plot([t3[k]["J1"] for k in keys], [t3[k]["J2"] for k in keys], marker=marker, label=name)
    ax.plot(
        [paper[f"p000.table3.{k}.J1"].value for k in keys],
        [paper[f"p000.table3.{k}.J2"].value for k in keys],
        marker="^",
        color="0.5",
        label="paper",
    )
    t3 = measured["p000"]["table3_one_n"]
    for k, label in zip(keys, labels, strict=True):
        ax.annotate(label, (t3[k]["J1"], t3[k]["J2"]), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.set(xscale="log", yscale="log", xlabel="J1 [m^2]", ylabel="J2")
    ax.legend(fontsize=8)
    return _png(fig)


def control_points(series: dict, measured: dict) -> bytes:
    """Paper 000 Alg. 1: N + 1 against the tolerance."""
    cp = measured["p000"]["control_points"]
    fig, ax = plt.subplots(figsize=(6, 3.8))
    ax.plot(np.array(cp["rho_max_m"]) * 1000, cp["n_control_points"], "o-")
    ax.set(xscale="log", yscale="log", xlabel="rho_max [mm] (rho_min = rho_max / 5)", ylabel="N + 1")
    return _png(fig)


def j1_against_n(series: dict, measured: dict) -> bytes:
    """Paper 000 Fig. 5: J1 of the approximating spline against N + 1."""
    sweep = measured["p000"]["j1_against_n"]
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    ax.plot(sweep["n_control_points"], sweep["J1"], ".-", lw=0.8)
    ax.set(yscale="log", xlabel="N + 1", ylabel="J1 of the approximating spline [m^2]")
    return _png(fig)


def orientation(series: dict, measured: dict) -> bytes:
    """Paper 000 Fig. 17: the orientation along u, demonstrated and optimized, with its bounds."""
    o = series["p000"]["orientation"]
    fig, axes = plt.subplots(3, 1, figsize=(9, 6), sharex=True)
    for axis, (ax, name) in enumerate(zip(axes, ("r_x", "r_y", "r_z"), strict=True)):
        demonstrated = np.degrees(o["demonstrated"][:, axis])
        band = np.degrees(o["tolerance"])
        ax.fill_between(o["u"], demonstrated - band, demonstrated + band, color="tab:blue", alpha=0.2, lw=0)
        ax.plot(o["u"], demonstrated, color="tab:red", lw=0.6, label="demonstrated")
        ax.plot(o["u"], np.degrees(o["optimized"][:, axis]), color="k", lw=1.0, label="optimized")
        ax.set_ylabel(f"{name} [deg]")
    axes[0].legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("u [-]")
    return _png(fig)


def jerk_levels(series: dict, measured: dict) -> bytes:
    """Paper 000 Fig. 21: jerk MAV by stiffness level, demonstrated and optimized."""
    jerk = measured["p000"]["jerk"]
    levels = ("minimum", "intermediate", "highest")
    x = np.arange(3)
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    ax.bar(x - 0.2, [jerk[k]["demonstration"]["mav"] for k in levels], 0.4, label="demonstrated", color="tab:red")
    ax.bar(x + 0.2, [jerk[k]["optimized"]["mav"] for k in levels], 0.4, label="optimized", color="k")
    ax.set_xticks(x, levels)
    ax.set(yscale="log", ylabel="jerk MAV [m/s^3]", xlabel="requested stiffness level")
    ax.legend(fontsize=8)
    return _png(fig)


def lqt_reaching(series: dict, measured: dict) -> bytes:
    """Paper 001 Fig. 3: LQT phase velocity from rest for several c2."""
    f3 = series["p001"]["fig3"]
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    for key, value in f3.items():
        if key != "t":
            ax.plot(f3["t"], value["s_dot"], label=f"c2 = {key}")
    ax.axhline(0, color="k", lw=0.6)
    ax.set(xlabel="t [s]", ylabel="s_dot [m/s]")
    ax.legend(fontsize=8)
    return _png(fig)


def _force_angle(force: np.ndarray, reference: np.ndarray, min_force: float = 1.0) -> np.ndarray:
    """Signed angle of F from a reference direction in the x-y plane [rad]; NaN below min_force [N]."""
    cross = reference[0] * force[:, 1] - reference[1] * force[:, 0]
    angle = np.arctan2(cross, force[:, :2] @ reference[:2])
    return np.where(np.linalg.norm(force, axis=1) >= min_force, angle, np.nan)


def center_reaching(series: dict, measured: dict) -> bytes:
    """Paper 001 Fig. 5: end effector near the osculating centre, |F| and angle(F), force rates."""
    logs = series["p001"]["center"]
    rates = series["p001"]["center_rates"]
    center = np.array(measured["p001"]["center_reaching"]["osculating_center"])
    fig = plt.figure(figsize=(12, 7))
    grid = fig.add_gridspec(2, 3, wspace=0.45)
    ax = fig.add_subplot(grid[:, 0])
    window = slice(0, min(6000, len(logs["gn"].t)))  # the first 6 s, as Fig. 5(b)
    start = logs["gn"].x[0]
    reach = (center - start) / np.linalg.norm(center - start)
    for law in ("gn", "lqt"):
        ax.plot(logs[law].x[window, 0], logs[law].x[window, 1], color=COLORS[law], lw=0.8, label=law.upper())
    ax.plot(*center[:2], "k+", ms=12, label="osculating centre")
    ax.set_aspect("equal")
    ax.set(xlabel="x [m]", ylabel="y [m]")
    ax.legend(fontsize=8)
    ax.set_title("(b) end effector")
    a1, a2 = fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, 1])
    for law in ("gn", "lqt"):
        log = logs[law]
        force = moving_average(log.force, FORCE_WINDOW)
        t = log.t[FORCE_WINDOW - 1 :]
        a1.plot(t, np.linalg.norm(force, axis=1), color=COLORS[law], lw=0.8, label=law.upper())
        a2.plot(t, _force_angle(force, reach), color=COLORS[law], lw=0.8, label=law.upper())
    a1.set_ylabel("|F| [N]")
    a1.set_title("(c) force modulus and argument")
    a2.set(ylabel="angle(F) from the reach direction [rad]", xlabel="t [s]")
    a1.legend(fontsize=8)
    b1, b2 = fig.add_subplot(grid[0, 2]), fig.add_subplot(grid[1, 2])
    laws = [law for law in ("gn", "lqt", "vm") if law in rates]
    b1.boxplot([rates[law][0] for law in laws], tick_labels=[law.upper() for law in laws], showfliers=False)
    b1.set_ylabel("d|F|/dt near the EDS [N/s]")
    b1.set_title("(d), (e) over all runs, near the EDS")
    b2.boxplot(
        [rates[law][1] for law in laws], tick_labels=[law.upper() for law in laws], showfliers=False, whis=(5, 95)
    )
    b2.set(yscale="log", ylabel="d angle(F)/dt near the EDS [rad/s]")
    return _png(fig)


def target_following(series: dict, measured: dict) -> bytes:
    """Paper 001 Fig. 6: paths, force and off-curve force, phase derivatives."""
    logs = series["p001"]["target"]
    fig = plt.figure(figsize=(12, 7))
    grid = fig.add_gridspec(2, 3, wspace=0.4)
    ax = fig.add_subplot(grid[:, 0], projection="3d")
    any_log = next(iter(logs.values()))
    ax.plot(*any_log.target.T, color="k", lw=1.5, label="mu")
    for law, log in logs.items():
        ax.plot(*log.x.T, color=COLORS[law], lw=0.6, label=law.upper())
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title("(b) end effector")
    from app.metrics import force_off_tangent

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
    c.boxplot(norms, tick_labels=[law.upper() for law in laws], showfliers=False)
    c.set_ylabel("||F|| [N]")
    c.set_title("(c), (d)")
    d.boxplot(off, tick_labels=[law.upper() for law in laws], showfliers=False)
    d.set_ylabel("||F|| - |F_tau| [N]")
    e1, e2 = fig.add_subplot(grid[0, 2]), fig.add_subplot(grid[1, 2])
    for law in ("gn", "vm", "lqt"):
        log = logs[law]
        window = slice(max(0, len(log.t) - 3000), len(log.t))  # the last 3 s, after the LQT's start-up
        e1.plot(log.t[window], log.s_dot[window], color=COLORS[law], lw=0.6, label=law.upper())
        e2.plot(log.t[window], log.s_ddot[window], color=COLORS[law], lw=0.6, label=law.upper())
    e1.set_ylabel("s_dot [m/s]")
    e1.set_title("(e) phase derivatives, last 3 s")
    e2.set_ylabel("s_ddot [m/s^2]")
    e2.set_yscale("symlog", linthresh=0.1)
    e2.set_xlabel("t [s]")
    e1.legend(fontsize=8)
    return _png(fig)


def dsj_bars(series: dict, measured: dict) -> bytes:
    """Paper 001 Table I: DSJ(s) and DSJ(x) per law, ours (with and without tremor) and the paper's."""
    from app.reproduce.paper import paper_values

    paper = paper_values()
    tf = measured["p001"]["target_following"]
    laws = ("gn", "lqt", "vm", "gc")
    x = np.arange(4)
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 3.8))
    a.bar(x[:3] - 0.2, [tf[k]["with_tremor"]["dsj_phase"] for k in laws[:3]], 0.4, label="ours", color="tab:blue")
    a.bar(x[:3] + 0.2, [paper[f"p001.table1.{k}.dsj_phase"].value for k in laws[:3]], 0.4, label="paper", color="0.6")
    a.set_xticks(x[:3], [k.upper() for k in laws[:3]])
    a.set(yscale="log", ylabel="DSJ(s), eq. (21) as printed")
    a.legend(fontsize=8)
    b.bar(x - 0.27, [tf[k]["with_tremor"]["dsj_position"] for k in laws], 0.27, label="ours, tremor", color="tab:blue")
    b.bar(x, [tf[k]["without_tremor"]["dsj_position"] for k in laws], 0.27, label="ours, no tremor", color="tab:cyan")
    b.bar(x + 0.27, [paper[f"p001.table1.{k}.dsj_position"].value for k in laws], 0.27, label="paper", color="0.6")
    b.set_xticks(x, [k.upper() for k in laws])
    b.set(yscale="log", ylabel="DSJ(x), eq. (21) as printed")
    b.legend(fontsize=8)
    return _png(fig)


# (id, title, caption, function)
FIGURES = (
    (
        "stiffness-tolerance",
        "Paper 000, Fig. 10 / 12: stiffness and tolerance along the demonstration",
        "Top: the stiffness the task asks for, the one estimated from the shipped sEMG, and the demonstration's "
        "column. Bottom: the tolerance rho_j mapped from it and the optimized spline's deviation, which stays "
        "inside.",
        stiffness_tolerance,
    ),
    ("paths", "Paper 000, Fig. 10-11: demonstrated and optimized path and speed", "", paths_and_speed),
    ("table1", "Paper 000, Table I: change of the peak joint error and torque", "", joint_table),
    ("execution", "Paper 000, Fig. 13: joint errors and torques on the simulated Panda", "", execution_traces),
    ("table3", "Paper 000, Table III: J1 against J2", "", table3_plane),
    ("control-points", "Paper 000, Alg. 1: N + 1 against the tolerance", "", control_points),
    ("j1-n", "Paper 000, Fig. 5: J1 against N + 1", "", j1_against_n),
    (
        "orientation",
        "Paper 000, Fig. 17: orientation of the tilted welding demonstration",
        "Rotation vector relative to the mean orientation (the coordinates the box constraint bounds), "
        "demonstrated and optimized; the band is the tolerance of 0.1-1 degree from the stiffness.",
        orientation,
    ),
    ("jerk", "Paper 000, Fig. 21: jerk MAV by stiffness level", "", jerk_levels),
    (
        "fig3",
        "Paper 001, Fig. 3: LQT phase velocity for several c2",
        "From rest toward a still hand 0.15 m along the curve; c1 = 400, c3 = 0.01, R = 1e-5, T_W = 50 at 1 kHz.",
        lqt_reaching,
    ),
    (
        "fig5",
        "Paper 001, Fig. 5: center reaching near the EDS",
        "Force smoothed over 20 samples (20 ms), as x before DSJ(x); its argument is its angle in the plane of the "
        "curve from the direction of the reach (shown where |F| >= 1 N). Box plots: samples where the margin of "
        "eq. (8) is below 0.2, all simulated users; whiskers 5-95 %.",
        center_reaching,
    ),
    ("fig6", "Paper 001, Fig. 6: target following", "", target_following),
    ("dsj", "Paper 001, Table I: DSJ of phase and position", "", dsj_bars),
)


def render_figures(series: dict, measured: dict) -> list[dict]:
    """Every figure as {"id", "title", "caption", "png"} (PNG bytes)."""
    return [
        {"id": fid, "title": title, "caption": caption, "png": draw(series, measured)}
        for fid, title, caption, draw in FIGURES
    ]
