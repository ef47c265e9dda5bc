"""The panel's plots (uPlot): stiffness and tolerance, speed, acceleration, deviation, guidance phase.

Every plot's x axis is time in seconds from the start of the demonstration (uPlot's default x
scale reads numbers as calendar dates; it is switched off here), and every plot has a fixed
height, so a plot inside a folder never collapses to its legend. Long takes are decimated for
drawing (at most ``POINTS`` samples a series, each bin's extremes kept), and a new optimization
of the same demonstration resends only the series that changed (:class:`PlotSet`).
"""

from __future__ import annotations

import numpy as np

from app.gui.scene import COLOURS, decimate
from app.splines import OptimizationResult

__all__ = ["PLOT_HEIGHT", "POINTS", "PlotSet", "phase_plot", "result_plot_data", "result_plots"]

PLOT_HEIGHT = 170  # [px]
POINTS = 2000  # at most this many samples a series


def _rgb(key: str) -> str:
    r, g, b = COLOURS[key]
    return f"rgb({r},{g},{b})"


def _plot(gui, title: str, t: np.ndarray, curves, x_label: str = "t [s]", y_labels=None):
    """One uPlot: time on x; one y axis labelled with its unit, or one axis per curve (left, then right).

    Args:
        curves: (label, colour, values) per curve.
        y_labels: the y axis label (one string, shared by every curve), or one label per curve, each curve
            then on a scale of its own (sigma [0-1] and rho [mm] never share an axis).
    """
    import viser.uplot as uplot

    own = isinstance(y_labels, (list, tuple))
    series = [uplot.Series(label=x_label)]
    axes = [uplot.Axis(label=x_label)]
    scales = {"x": uplot.Scale(time=False)}
    for k, (label, colour, _) in enumerate(curves):
        if own:
            key = f"y{k}"
            scales[key] = uplot.Scale(auto=True)
            series.append(uplot.Series(label=label, stroke=colour, width=1.5, scale=key))
            axes.append(
                uplot.Axis(scale=key, label=y_labels[k], side=3 if k == 0 else 1, stroke=colour, grid={"show": k == 0})
            )
        else:
            series.append(uplot.Series(label=label, stroke=colour, width=1.5))
    if not own:
        axes.append(uplot.Axis(label=y_labels or ""))
    return gui.add_uplot(
        (np.asarray(t, float), *(np.asarray(values, float) for _, _, values in curves)),
        tuple(series),
        title=title,
        scales=scales,
        axes=tuple(axes),
        height=PLOT_HEIGHT,
    )


_TITLES = ("Stiffness sigma and tolerance rho", "Speed", "Acceleration", "Deviation / tolerance (must stay <= 1)")
_Y_LABELS = (("sigma [0-1]", "rho [mm]"), "speed [m/s]", "acceleration [m/s^2]", "deviation / rho [1]")


def result_plot_data(result: OptimizationResult, limit: int = POINTS, derivatives=None) -> list[tuple]:
    """The four plots' curves: per plot, a tuple of (label, colour, values) and the shared time axis.

    Args:
        derivatives: ``[s, s', s'']`` of the position spline at the samples' u, if already evaluated.

    Returns:
        One ``(t, curves)`` per plot, decimated to at most about ``limit`` samples, extremes kept.
    """
    demo = result.demonstration
    sigma = demo.sigma(result.config)
    rho_mm = result.position.tolerance * 1000
    spline, duration = result.position.spline, demo.duration
    _, velocity, acceleration = derivatives or spline.evaluate_derivatives(demo.u, 2)
    speed = np.linalg.norm(velocity, axis=1) / duration
    accel = np.linalg.norm(acceleration, axis=1) / duration**2
    raw_speed, raw_accel = _raw_motion(demo)
    ratio = result.position.ratios
    grey, green = "rgb(150,150,150)", _rgb("constrained")
    plots = [
        (("sigma [0-1]", "rgb(220,30,30)", sigma), ("rho [mm]", "rgb(40,90,230)", rho_mm)),
        (("demonstration [m/s]", grey, raw_speed), ("optimized [m/s]", green, speed)),
        (("demonstration [m/s^2]", grey, raw_accel), ("optimized [m/s^2]", green, accel)),
        (("deviation / rho", "rgb(120,60,160)", ratio),),
    ]
    t = demo.t - demo.t[0]
    out = []
    for curves in plots:
        idx = decimate(len(t), limit, *(values for _, _, values in curves))
        out.append((t[idx], tuple((label, colour, np.asarray(values, float)[idx]) for label, colour, values in curves)))
    return out


_RAW: list = []  # (demonstration, speed, acceleration) of the last demonstration plotted


def _raw_motion(demo) -> tuple[np.ndarray, np.ndarray]:
    """The demonstration's own speed [m/s] and acceleration [m/s^2] by differences (kept for the last one)."""
    if _RAW and _RAW[0][0] is demo:
        return _RAW[0][1], _RAW[0][2]
    velocity = np.gradient(demo.position, demo.t, axis=0)
    out = (np.linalg.norm(velocity, axis=1), np.linalg.norm(np.gradient(velocity, demo.t, axis=0), axis=1))
    _RAW[:] = [(demo, *out)]
    return out


def result_plots(gui, result: OptimizationResult, limit: int = POINTS) -> list:
    """Add the four plots of one optimization to the current container; returns their handles."""
    return [
        _plot(gui, title, t, curves)
        for title, (t, curves) in zip(_TITLES, result_plot_data(result, limit), strict=True)
    ]


class PlotSet:
    """The plots of the shown optimization: added once per demonstration, then only changed series resent.

    Args:
        gui: the GUI API the plots are added to (inside the caller's container).
    """

    def __init__(self, gui) -> None:
        self.gui = gui
        self.handles: list = []
        self._data: list[tuple] = []
        self._demo = None

    def show(self, result: OptimizationResult, derivatives=None) -> None:
        """Plot an optimization (call inside the plots' folder); derivatives: see :func:`result_plot_data`."""
        data = [
            (t, *(values for _, _, values in curves)) for t, curves in result_plot_data(result, POINTS, derivatives)
        ]
        if self._demo is not result.demonstration or len(self.handles) != len(data):
            self.clear()
            self.handles = result_plots(self.gui, result)
        else:
            for handle, old, new in zip(self.handles, self._data, data, strict=True):
                if len(old) != len(new) or any(not np.array_equal(a, b) for a, b in zip(old, new, strict=True)):
                    handle.data = new
        self._data, self._demo = data, result.demonstration

    def clear(self) -> None:
        for handle in self.handles:
            handle.remove()
        self.handles, self._data, self._demo = [], [], None


def phase_plot(gui, history: np.ndarray):
    """The guidance phase of the last seconds: history Shape (k, 3) of (t [s], s [m], s_dot [m/s])."""
    t = history[:, 0] - history[-1, 0]
    return _plot(
        gui,
        "Phase along the path",
        t,
        (("s [m]", _rgb("constrained"), history[:, 1]), ("s_dot [m/s]", "rgb(240,140,0)", history[:, 2])),
        x_label="t [s] (0 = now)",
        y_labels=("s [m]", "s_dot [m/s]"),
    )
