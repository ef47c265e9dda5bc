"""Paper 001 Fig. 2 and eq. (8)-(9): the closest-point cost loses convexity at the osculating centre.

For a point x at deviation d * r along the principal normal of the most curved point mu(s_bar)
(r = 1 / kappa, the osculating radius), the cost c(s) = ||x - mu(s)||^2 of eq. (5) has, for an
arc-length curve, c''(s_bar) = 2 (1 - (x - mu)^T mu'') = 2 (1 - d): the margin of eq. (8). We
measure c'' by central differences of c on the curve's positions and compare it with the margin
computed from the path's second derivative.
"""

from __future__ import annotations

import numpy as np

__all__ = ["DEVIATIONS", "convexity_at_osculating_centre"]

DEVIATIONS = (0.0, 0.5, 0.9, 1.0, 1.1, 1.5)  # d = deviation / r; Fig. 2's p1, p2 inside, p3 at the centre


def convexity_at_osculating_centre(path, step: float = 0.01) -> tuple[dict, dict]:
    """c''(s_bar) by differences and by eq. (8), for points along the normal of the most curved point.

    Args:
        path: an ArcLengthPath.
        step: h of the central difference [m of arc length].

    Returns:
        (measured: a list over d of "cost_second_derivative" and "eq8_margin_times_2"; the curve's s_bar
        and r), (series: cost curves for Fig. 2).
    """
    s_grid = np.linspace(0.05 * path.length, 0.95 * path.length, 400)
    s_bar = float(s_grid[np.argmax(path.curvature(s_grid))])
    mu, second = path.position(s_bar), path.second(s_bar)
    kappa = float(np.linalg.norm(second))
    radius, normal = 1.0 / kappa, second / kappa
    offsets = np.linspace(-0.6 * radius, 0.6 * radius, 241)
    measured: dict = {"s_bar_m": s_bar, "radius_m": radius, "step_m": step, "points": []}
    series: dict = {"offsets": offsets, "radius": radius, "costs": {}}
    for d in DEVIATIONS:
        x = mu + d * radius * normal

        def cost(s, x=x):
            return float(np.sum((x - path.position(s)) ** 2))

        second_derivative = (cost(s_bar + step) - 2 * cost(s_bar) + cost(s_bar - step)) / step**2
        measured["points"].append(
            {
                "deviation_over_radius": d,
                "cost_second_derivative": second_derivative,
                "eq8_margin_times_2": 2.0 * (1.0 - float((x - mu) @ second)),
            }
        )
        series["costs"][f"{d:g}"] = np.array([cost(s_bar + o) for o in offsets]) - cost(s_bar)
    return measured, series
