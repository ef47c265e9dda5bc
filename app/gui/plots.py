"""The panel's plots (uPlot): stiffness and tolerance, speed, acceleration, deviation, guidance phase.

Every plot's x axis is time in seconds from the start of the demonstration (uPlot's default x
scale reads numbers as calendar dates; it is switched off here), and every plot has a fixed
height, so a plot inside a folder never collapses to its legend.
"""

from __future__ import annotations

import numpy as np

from app.gui.scene import COLOURS
from app.splines import OptimizationResult

__all__ = ["PLOT_HEIGHT", "phase_plot", "result_plots"]

PLOT_HEIGHT = 170  # [px]


def _rgb(key: str) -> str:
    r, g, b = COLOURS[key]
    return f"rgb({r},{g},{b})"


def _plot(gui, title: str, t: np.ndarray, curves, x_label: str = "t [s]"):
    import viser.uplot as uplot

    series = (
        uplot.Series(label=x_label),
        *(uplot.Series(label=label, stroke=colour, width=1.5) for label, colour, _ in curves),
    )
    axes = (uplot.Axis(label=x_label), uplot.Axis())
    return gui.add_uplot(
        (np.asarray(t, float), *(np.asarray(values, float) for _, _, values in curves)),
        series,
        title=title,
        scales={"x": uplot.Scale(time=False)},
        axes=axes,
        height=PLOT_HEIGHT,
    )


def result_plots(gui, result: OptimizationResult, limit: int = 1500) -> list:
    """Add the four plots of one optimization to the current container; returns their handles."""
    demo = result.demonstration
    step = max(1, demo.n_samples // limit)
    t = demo.t[::step] - demo.t[0]
    sigma = demo.sigma(result.config)[::step]
    rho_mm = result.position.tolerance[::step] * 1000
    columns = result.sample(demo.t[::step])
    speed = np.hypot(np.hypot(columns["vx"], columns["vy"]), columns["vz"])
    accel = np.hypot(np.hypot(columns["ax"], columns["ay"]), columns["az"])
    raw_velocity = np.gradient(demo.position, demo.t, axis=0)
    raw_speed = np.linalg.norm(raw_velocity, axis=1)[::step]
    raw_accel = np.linalg.norm(np.gradient(raw_velocity, demo.t, axis=0), axis=1)[::step]
    ratio = result.position.ratios[::step]
    return [
        _plot(
            gui,
            "Stiffness sigma and tolerance rho",
            t,
            (("sigma [0-1]", "rgb(220,30,30)", sigma), ("rho [mm]", "rgb(40,90,230)", rho_mm)),
        ),
        _plot(
            gui,
            "Speed",
            t,
            (("demonstration [m/s]", "rgb(150,150,150)", raw_speed), ("optimized [m/s]", _rgb("constrained"), speed)),
        ),
        _plot(
            gui,
            "Acceleration",
            t,
            (
                ("demonstration [m/s^2]", "rgb(150,150,150)", raw_accel),
                ("optimized [m/s^2]", _rgb("constrained"), accel),
            ),
        ),
        _plot(gui, "Deviation / tolerance (must stay <= 1)", t, (("deviation / rho", "rgb(120,60,160)", ratio),)),
    ]


def phase_plot(gui, history: np.ndarray):
    """The guidance phase of the last seconds: history Shape (k, 3) of (t [s], s [m], s_dot [m/s])."""
    t = history[:, 0] - history[-1, 0]
    return _plot(
        gui,
        "Phase along the path",
        t,
        (("s [m]", _rgb("constrained"), history[:, 1]), ("s_dot [m/s]", "rgb(240,140,0)", history[:, 2])),
        x_label="t [s] (0 = now)",
    )
