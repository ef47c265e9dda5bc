"""The 3D studio (viser): panels, views of the robot and the results, guidance, the loop."""

from app.gui.scene_server import open_scene_server
from app.gui.studio_gui import StudioGui

__all__ = ["StudioGui", "open_scene_server"]
