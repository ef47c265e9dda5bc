"""The placement gizmo: drag and turn the shown path where the robot should work it (translation and yaw).

The gizmo sits at the path's centre, placed. Dragging it moves every drawn path node with it (the
nodes' own pose: nothing is redrawn); when the drag ends, the placement p -> R_z(yaw) p + t is saved
with the recording (Studio.set_placement, as ``PUT /api/recordings/{id}/placement`` does) and the
reach is decided again at the new place. A placement saved from the page or the API moves the gizmo
and the path the same way. Only the yaw of the gizmo's rotation is kept: a placement turns about z.
"""

from __future__ import annotations

import numpy as np

from app.errors import TeachingError
from app.gui import requests as ask
from app.gui.worker import Outcome
from app.robot import shared_model
from app.robot.placement import Placement
from app.robot.reach import first_unreachable_sample, samples_out_of_reach

__all__ = ["Placing", "demo_reach", "yaw_of"]

GIZMO = "/placement"


def yaw_of(wxyz) -> float:
    """The rotation about z of a quaternion (w, x, y, z), in degrees within (-180, 180] (tilt dropped)."""
    w, x, y, z = (float(v) for v in wxyz)
    return float(np.degrees(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))))


def demo_reach(demo, placement: Placement) -> int | None:
    """The first sample of a demonstration the Panda cannot reach at a placement (a worker's job)."""
    return first_unreachable_sample(shared_model(), demo.position, demo.quaternion, placement)


def _optimized_reach(result, placement: Placement) -> int:
    """How many of the optimized samples lie from the first one out of reach on (a worker's job)."""
    columns = result.sample()
    positions = np.c_[columns["x"], columns["y"], columns["z"]]
    quaternions = np.c_[columns["qw"], columns["qx"], columns["qy"], columns["qz"]] if "qw" in columns else None
    return samples_out_of_reach(shared_model(), positions, quaternions, placement)


class Placing:
    """The gizmo of the shown recording. Owned by the GUI loop; its callbacks only record requests."""

    def __init__(self, gui) -> None:
        self.gui = gui
        self.handle = None
        self.recording_id: str | None = None
        self.centre = np.zeros(3)
        self._waiting = None  # the newest drawn result whose reach waits for the one in flight

    def show(self, recording_id: str, positions: np.ndarray) -> None:
        """Put the gizmo on a newly shown recording, at its saved placement."""
        self.recording_id = recording_id
        self.centre = 0.5 * (np.min(positions, axis=0) + np.max(positions, axis=0))
        placement = self.gui.studio.placement(recording_id)
        if self.handle is None:
            self.handle = self.gui.server.scene.add_transform_controls(
                GIZMO, scale=0.15, disable_sliders=True, depth_test=False
            )

            def moved(handle, done: bool) -> None:  # viser's thread: record only
                if self.recording_id is not None:
                    pose = (tuple(handle.position), tuple(handle.wxyz))
                    self.gui.intents.request(ask.Place(self.recording_id, *pose, done))

            self.handle.on_update(lambda event: moved(event.target, event.phase == "end"))
        self._show(placement)

    def _show(self, placement: Placement) -> None:
        self.gui.results.view.place(placement)
        half = 0.5 * np.deg2rad(placement.yaw_deg)
        self.handle.position = tuple(placement.points(self.centre[None])[0])
        self.handle.wxyz = (float(np.cos(half)), 0.0, 0.0, float(np.sin(half)))

    def placement_of(self, position, wxyz) -> Placement:
        """The placement that takes the path's centre to the gizmo's position, turned by its yaw."""
        yaw = yaw_of(wxyz)
        turned = Placement((0.0, 0.0, 0.0), yaw).points(self.centre[None])[0]
        return Placement(tuple(float(v) for v in np.asarray(position, dtype=float) - turned), yaw)

    def place(self, request: ask.Place) -> None:
        """The gizmo moved: the path follows; a finished drag is saved and the reach decided again."""
        if request.recording_id != self.recording_id:
            return
        try:
            placement = self.placement_of(request.position, request.wxyz)
        except TeachingError as error:  # beyond the placement's bounds
            self.gui.set_status(f"{self.recording_id}: not placed: {error}")
            self._show(self.gui.studio.placement(self.recording_id))
            return
        self.gui.results.view.place(placement)
        if request.done:
            self.gui.studio.set_placement(self.recording_id, placement)  # its event updates the reach

    def changed(self, recording_id: str) -> None:
        """A placement was saved (here, the page or the API): the gizmo, the path and the reach follow."""
        if recording_id != self.recording_id or self.handle is None:
            return
        self._show(self.gui.studio.placement(recording_id))
        self.reach_again()

    # ------------------------------------------------------------ reach at the placement

    def check_optimized(self, stored, version: int) -> None:
        """Decide, in a worker, how much of a drawn optimization is out of reach at the placement (one at a
        time: while a slider is dragged, only the newest drawn result waits for the one in flight)."""
        if self.gui.loader.busy("reach"):
            self._waiting = (stored, version)
            return
        placement = self.gui.studio.placement(stored.recording_id)
        self.gui.loader.submit("reach", lambda: _optimized_reach(stored.result, placement), tag=(stored, version))

    def reach_found(self, outcome: Outcome) -> None:
        results = self.gui.results
        waiting, self._waiting = self._waiting, None
        if waiting is not None and waiting[0] is results.stored:
            self.check_optimized(*waiting)
        stored, version = outcome.tag
        if stored is not results.stored or outcome.error is not None:
            return  # another result is shown now
        far = int(outcome.value)
        results.far = (results.far[0], far)
        if far:
            self.gui.set_status(
                f"{results.demo_id}: optimized (version {version}); {far} optimized samples out of reach"
            )

    def reach_again(self) -> None:
        """The placement changed: the demonstration's reach and the shown optimization's, again."""
        results = self.gui.results
        if results.demo is None:
            return
        demo, placement = results.demo, self.gui.studio.placement(self.recording_id)
        self.gui.loader.submit("demo reach", lambda: demo_reach(demo, placement), tag=(demo, self.recording_id))
        if results.stored is not None:
            self.check_optimized(results.stored, results.version)

    def demo_reach_found(self, outcome: Outcome) -> None:
        results = self.gui.results
        demo, recording_id = outcome.tag
        if demo is not results.demo or outcome.error is not None:
            return
        far = results.view.draw_demonstration(demo, outcome.value)
        results.far = (far, results.far[1])
        if far:
            first = outcome.value
            self.gui.set_status(
                f"{recording_id}: out of the Panda's reach from sample {first} (t = {demo.t[first]:.2f} s)"
            )
        else:
            self.gui.set_status(f"{recording_id}: placed; every sample within the Panda's reach")
