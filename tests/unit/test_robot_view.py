"""The Panda in the 3D scene (app.gui.robot_view): what is sent to the browser when the arm moves or rests."""

import numpy as np

from app.gui.robot_view import DRAWN_JOINT_STEP_RAD, RobotView
from app.robot import PANDA_HOME, PandaModel


class _Frame:
    """A scene frame that counts the poses it is sent."""

    def __init__(self):
        object.__setattr__(self, "sent", 0)

    def __setattr__(self, name, value):
        object.__setattr__(self, "sent", self.sent + 1)
        object.__setattr__(self, name, value)


def _view(model):
    view = RobotView(server=None, model=model)
    view.links = {link: _Frame() for link in model.link_poses(PANDA_HOME)}
    view.drawn_q = None
    return view


def test_a_resting_arm_sends_nothing_and_a_moving_one_its_pose():
    """Steps in the last bits (an arm at rest under the controller) send no pose; a visible step sends every
    link's pose, at the forward kinematics of the new configuration; slow drift is drawn once it adds up."""
    model = PandaModel()
    view = _view(model)
    view.update(PANDA_HOME)
    sent = {link: frame.sent for link, frame in view.links.items()}
    assert all(n == 2 for n in sent.values())  # position and orientation
    rng = np.random.default_rng(0)
    for _ in range(50):  # at rest: 1e-19 rad a tick was measured; here up to a tenth of the threshold
        view.update(PANDA_HOME + rng.uniform(-0.1, 0.1, 7) * DRAWN_JOINT_STEP_RAD)
    assert {link: frame.sent for link, frame in view.links.items()} == sent
    moved = PANDA_HOME + np.r_[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.05]
    view.update(moved)
    for link, (position, _) in model.link_poses(moved).items():
        np.testing.assert_allclose(view.links[link].position, position)
        assert view.links[link].sent == sent[link] + 2
    drift = moved.copy()
    for _ in range(3):  # each step under the threshold, together over it
        drift[0] += 0.4 * DRAWN_JOINT_STEP_RAD
        view.update(drift)
    assert view.links["panda_link1"].sent == sent["panda_link1"] + 4
