"""The 3D studio (viser): panels, views of the robot and the results, guidance, the loop."""

from app.gui.studio_gui import StudioGui

__all__ = ["StudioGui"]
