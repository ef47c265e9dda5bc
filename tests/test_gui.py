"""The 3D studio's loop without a browser: a real viser server, intents set as the callbacks would."""

import shutil
import socket
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _wait(condition, timeout=30.0):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if condition():
            return True
        time.sleep(0.05)
    return False


@pytest.fixture(scope="module")
def gui(tmp_path_factory):
    import viser

    from app.gui import StudioGui
    from app.studio import Studio

    folder = tmp_path_factory.mktemp("recordings")
    shutil.copy(ROOT / "recordings" / "obstacle_course_synthetic.csv", folder)
    studio = Studio.open(folder)
    server = viser.ViserServer(host="127.0.0.1", port=_free_port(), verbose=False)
    gui = StudioGui(server, studio, initial="obstacle_course_synthetic")
    assert _wait(lambda: gui.version >= 1), gui.status
    yield gui
    gui.stop()
    server.stop()


def test_sample_is_optimized_and_drawn_at_start(gui):
    """The first tick selects the sample, optimizes it and draws a feasible spline."""
    snapshot = gui.snapshot()
    assert snapshot["recording"] == "obstacle_course_synthetic"
    assert snapshot["max_violation_ratio"] <= 1 + 1e-6


def test_moving_a_slider_reoptimizes_after_the_debounce(gui):
    """A new rho_min draws a new spline version with that rho_min, while the loop keeps ticking."""
    before = gui.version
    gui.rho_min.value = 2.0
    gui._request_optimization()
    assert _wait(lambda: gui.version > before and gui.result.config.rho_min == pytest.approx(0.002))
    assert gui.result.position.max_violation_ratio <= 1 + 1e-6


def test_dragging_records_and_saves_a_demonstration(gui):
    """Record while the hand moves, stop, save: the new recording is stored and shown."""
    start, _ = gui.sim.tool_pose()
    with gui.intents.lock:
        gui.intents.recording = True
        gui.intents.stiffness = 0.7
    for k in range(20):
        with gui.intents.lock:
            gui.intents.target_position = start + np.array([0.004 * k, 0.002 * k, 0.0])
            gui.intents.target_wxyz = np.array([0.0, 1.0, 0.0, 0.0])
        time.sleep(0.05)
    with gui.intents.lock:
        gui.intents.recording = False
    assert _wait(lambda: len(gui.recorder.t) >= 20)
    moved = np.linalg.norm(np.array(gui.recorder.position[-1]) - np.array(gui.recorder.position[0]))
    assert moved > 0.02  # the robot followed the hand
    assert np.allclose(gui.recorder.stiffness, 0.7)
    count = len(gui.studio.store.ids())
    with gui.intents.lock:
        gui.intents.save_request = "dragged"
    assert _wait(lambda: len(gui.studio.store.ids()) == count + 1)
    assert _wait(lambda: gui.demo_id is not None and gui.demo_id.startswith("dragged"))


def test_execution_reports_table_one_figures(gui):
    """Run optimized: the panel shows peak tracking errors and torques."""
    with gui.intents.lock:
        gui.intents.execute_request = "optimized"
    assert _wait(lambda: "PAV error" in gui.execute_text.content, timeout=60)


def test_guidance_moves_the_reference_along_the_path(gui):
    """In guidance mode the reference point lies on the optimized path and follows the hand."""
    _wait(lambda: gui._execution is None, timeout=120)
    with gui.intents.lock:
        gui.intents.mode = "guide"
    assert _wait(lambda: gui._guide is not None)
    path = gui._guide["path"]
    target = path.position(0.5 * path.length)
    with gui.intents.lock:
        gui.intents.target_position = target
    assert _wait(lambda: np.linalg.norm(np.asarray(gui._reference.position) - target) < 0.02, timeout=30)
    with gui.intents.lock:
        gui.intents.mode = "teach"
