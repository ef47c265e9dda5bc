"""Draw docs/overview.svg: a demonstration coloured by stiffness, its tolerance and the optimized spline.

    python docs/make_figure.py

Plain SVG written by hand, so the figure needs nothing beyond the project's own dependencies.
"""

from pathlib import Path

import numpy as np

from app.io import read_demonstration
from app.splines import OptimizationConfig, optimize_demonstration

ROOT = Path(__file__).resolve().parents[1]


def _colour(sigma: float) -> str:
    """Relaxed (blue) through intermediate (amber) to stiff (red)."""
    stops = np.array([[40, 90, 230], [240, 180, 0], [220, 30, 30]], float)
    k = min(int(sigma * 2), 1)
    r, g, b = stops[k] + (stops[k + 1] - stops[k]) * (sigma * 2 - k)
    return f"rgb({r:.0f},{g:.0f},{b:.0f})"


def main() -> None:
    demo = read_demonstration(ROOT / "recordings" / "obstacle_course_synthetic.csv")
    config = OptimizationConfig()
    result = optimize_demonstration(demo, config)
    rho = result.position.tolerance
    xy = demo.position[:, [1, 0]] * np.array([1, -1])  # top view: y to the right, x up
    spline = result.position.spline.evaluate(np.linspace(0, 1, 3000))[:, [1, 0]] * np.array([1, -1])
    smooth = result.position.smoothing.evaluate(np.linspace(0, 1, 3000))[:, [1, 0]] * np.array([1, -1])
    lo, hi = xy.min(axis=0) - 0.04, xy.max(axis=0) + 0.04
    width, height = 900, int(900 * (hi[1] - lo[1]) / (hi[0] - lo[0]))
    scale = width / (hi[0] - lo[0])

    def px(p):
        return (p[..., 0] - lo[0]) * scale, (p[..., 1] - lo[1]) * scale

    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height + 50}" '
        f'viewBox="0 0 {width} {height + 50}" font-family="sans-serif" font-size="14">',
        '<rect width="100%" height="100%" fill="white"/>',
    ]
    x, y = px(xy)
    for k in range(0, len(x), 6):
        radius, colour = rho[k] * scale, _colour(demo.stiffness[k])
        parts.append(f'<circle cx="{x[k]:.1f}" cy="{y[k]:.1f}" r="{radius:.1f}" fill="{colour}" fill-opacity="0.06"/>')
    for k in range(0, len(x), 3):
        parts.append(f'<circle cx="{x[k]:.1f}" cy="{y[k]:.1f}" r="1.2" fill="{_colour(demo.stiffness[k])}"/>')
    for curve, colour, dash in ((smooth, "#999", "6,4"), (spline, "black", "")):
        cx, cy = px(curve)
        path = " ".join(f"{a:.1f},{b:.1f}" for a, b in zip(cx, cy, strict=True))
        parts.append(
            f'<polyline points="{path}" fill="none" stroke="{colour}" stroke-width="1.6" stroke-dasharray="{dash}"/>'
        )
    pos = result.position
    lines = [
        "Top view. Samples and tolerance discs rho_j coloured by stiffness (blue relaxed, amber, red stiff);",
        f"dashed: unconstrained smoothing spline; black: constrained spline, N + 1 = {pos.spline.n_control_points}, "
        f"max deviation / rho = {pos.max_violation_ratio:.6f}, lambda = {config.lam:g}, cylinder.",
    ]
    for row, line in enumerate(lines):
        parts.append(f'<text x="10" y="{height + 18 + 20 * row}">{line}</text>')
    parts.append("</svg>")
    (ROOT / "docs" / "overview.svg").write_text("\n".join(parts))


if __name__ == "__main__":
    main()
