"""The first-run guide: one text for both faces (the page's dialog and the 3D panel's Help).

Written once here: the panel shows it as Markdown, the page gets it from ``GET /api/config``
(``guide``) and renders the same ``**bold**`` and ``*italic*`` marks.
"""

from __future__ import annotations

__all__ = ["GUIDE_CLOSING", "GUIDE_STEPS", "GUIDE_TITLE", "guide", "guide_markdown"]

GUIDE_TITLE = "First steps"

GUIDE_STEPS = (
    (
        "Teach.",
        "In the 3D panel open *Teach*, press **Record** and drag the hand (the arrows at the tool) along your "
        "path. Your stiffness says how precise each part must be: the *Stiffness* slider stands in for an "
        "armband (or replay a recorded sEMG file, or stream a live one). **Stop**, name the take, **Save**. "
        "Or upload a demonstration CSV on the page.",
    ),
    (
        "Say how precise.",
        "**rho_min** is the tolerance where you were stiffest, **rho_max** where you were relaxed. The tube "
        "in the scene shows the tolerance along the path; the panel's *Legend* names every colour.",
    ),
    (
        "Optimize.",
        "Drag a slider and the spline follows while you drag. A typed value applies as you type in the "
        "panel, and on **Enter** or when you leave the field on the page (or click **Optimize**). The green "
        "spline is the smoothest path with the fewest control points that stays inside the tube. *History* "
        "restores or overlays earlier optimizations.",
    ),
    (
        "Use and export.",
        "*Execute* runs the path on the simulated Panda; *Export* in the panel and **Download** on the page "
        "choose the format, the rate and the time law, show the ratio to every Panda limit, and ask before a "
        "file that exceeds one. The file name carries the settings.",
    ),
)

GUIDE_CLOSING = (
    "The page and the 3D panel show the same recording and the same values: change either. Reopen this "
    "guide with **Help** (at the top of the page, and of the panel)."
)


def guide() -> dict:
    """The guide as ``GET /api/config`` serves it: ``title``, ``steps`` ([title, text] pairs), ``closing``."""
    return {"title": GUIDE_TITLE, "steps": [list(step) for step in GUIDE_STEPS], "closing": GUIDE_CLOSING}


def guide_markdown() -> str:
    """The guide as the panel shows it (Markdown)."""
    steps = "\n\n".join(f"**{k}. {title}** {text}" for k, (title, text) in enumerate(GUIDE_STEPS, 1))
    return f"{steps}\n\n{GUIDE_CLOSING}\n"
