"""The report's figures with matplotlib (Agg backend): the registry and the shared drawing helpers.

Each figure function takes the runs' arrays and the measured numbers and returns its PNG bytes and
its caption (what is plotted, with the settings), so the caption is written next to the data.
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import FuncFormatter, NullFormatter  # noqa: E402

__all__ = ["COLORS", "LABELS", "legend_below", "legend_outside", "png", "readable", "render_figures"]

COLORS = {"gn": "tab:red", "lqt": "tab:blue", "vm": "tab:green", "gc": "tab:purple"}
LABELS = {"gn": "GN", "lqt": "LQT", "vm": "VM", "gc": "GC"}


def png(fig) -> bytes:
    """The figure as PNG bytes (and closed)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=80, bbox_inches="tight")
    plt.close(fig)
    return buffer.getvalue()


def _short(value: float, _position=None) -> str:
    return f"{value:.3g}"


def readable(*axes) -> None:
    """Ticks as short numbers (3 significant digits), no labels on log minor ticks."""
    for ax in axes:
        for axis, scale in ((ax.xaxis, ax.get_xscale()), (ax.yaxis, ax.get_yscale())):
            if scale in ("log", "symlog"):
                axis.set_major_formatter(FuncFormatter(_short))
                axis.set_minor_formatter(NullFormatter())
            elif scale == "linear" and hasattr(axis.get_major_formatter(), "set_useOffset"):
                axis.get_major_formatter().set_useOffset(False)


def legend_outside(ax, **kwargs) -> None:
    """The legend to the right of the axes, off the data."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=8, **kwargs)


def legend_below(ax, ncol: int = 3, **kwargs) -> None:
    """The legend under the axes (below the x label), off the data and off the neighbouring panels."""
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.22), borderaxespad=0.0, fontsize=8, ncol=ncol, **kwargs)


def render_figures(series: dict, measured: dict) -> list[dict]:
    """Every figure as {"id", "title", "caption", "png"} (PNG bytes)."""
    from app.reproduce.figures_000 import FIGURES_000
    from app.reproduce.figures_001 import FIGURES_001

    out = []
    for fid, title, draw in FIGURES_000 + FIGURES_001:
        data, caption = draw(series, measured)
        out.append({"id": fid, "title": title, "caption": caption, "png": data})
    return out
