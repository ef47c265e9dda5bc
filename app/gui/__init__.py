"""The 3D studio (viser)."""

from app.gui.studio_gui import StudioGui

__all__ = ["StudioGui"]
