"""The 3D studio's loop without a browser: a real viser server, driven through its intents and a raw websocket.

The raw websocket client speaks viser's own protocol (msgpack, zstd-framed server messages), so
values arrive exactly as a browser tab would send them, including the ones no browser sends.
"""

from __future__ import annotations

import math
import shutil
import socket
import time
from pathlib import Path

import msgspec
import numpy as np
import pytest
import viser
import zstandard
from websockets.sync.client import connect

from app.gui import StudioGui
from app.gui import requests as ask
from app.gui.parameters import panel_values
from app.studio import Studio

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = "obstacle_course_synthetic"
FILES = (f"{SAMPLE}.csv", f"{SAMPLE}_semg.csv", "mvc_calibration_synthetic_semg.csv")


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def wait_for(condition, timeout: float = 30.0, what: str = "condition", detail=None) -> None:
    """Wait until condition() is true; fail the test (saying what, and detail() if given) if it never becomes true."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return
        time.sleep(0.02)
    pytest.fail(f"timed out after {timeout} s waiting for {what}" + (f": {detail()}" if detail else ""))


class RawClient:
    """A websocket client of the scene that speaks viser's wire protocol."""

    def __init__(self, port: int) -> None:
        self.ws = connect(
            f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"], max_size=None, close_timeout=1
        )
        self.messages: list[dict] = []
        self._zstd = zstandard.ZstdDecompressor()
        # viser counts a tab as connected once it reports its camera.
        self.send(
            {
                "type": "ViewerCameraMessage",
                "wxyz": (1.0, 0.0, 0.0, 0.0),
                "position": (1.0, -1.0, 1.0),
                "fov": 1.0,
                "near": 0.01,
                "far": 100.0,
                "image_height": 800,
                "image_width": 1000,
                "look_at": (0.4, 0.0, 0.2),
                "up_direction": (0.0, 0.0, 1.0),
            }
        )

    def receive(self, seconds: float) -> list[dict]:
        """Messages received within ``seconds`` (also appended to self.messages)."""
        out, deadline = [], time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            try:
                raw = self.ws.recv(timeout=left)
            except TimeoutError:
                break
            size, compressed = int.from_bytes(raw[:8], "little"), int.from_bytes(raw[8:16], "little")
            inner = msgspec.msgpack.decode(self._zstd.decompress(raw[16 : 16 + compressed], max_output_size=size))
            out += inner["messages"]
        self.messages += out
        return out

    def send(self, message: dict) -> None:
        self.ws.send(msgspec.msgpack.encode(message))

    def uuid_of(self, label: str, kind: str) -> str:
        for m in self.messages:
            if m["type"] == kind and m.get("props", {}).get("label") == label:
                return m["uuid"]
        raise AssertionError(f"no {kind} labelled {label!r} among {len(self.messages)} messages")

    def close(self) -> None:
        self.ws.close()


@pytest.fixture(scope="module")
def studio_gui(tmp_path_factory):
    folder = tmp_path_factory.mktemp("recordings")
    for name in FILES:
        shutil.copy(ROOT / "recordings" / name, folder / name)
    studio = Studio.open(folder)
    studio.set_calibration_from_semg((folder / "mvc_calibration_synthetic_semg.csv").read_text())
    port = _free_port()
    server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    gui = StudioGui(server, studio, initial=SAMPLE)
    wait_for(lambda: gui.version >= 1, what="the sample to be optimized")
    gui.first_snapshot = gui.snapshot()  # what the scene showed at start, whatever the tests do after
    yield gui, port
    gui.stop()
    server.stop()


@pytest.fixture
def gui(studio_gui):
    return studio_gui[0]


def test_sample_is_optimized_and_drawn_at_start(gui):
    """The sample is selected, optimized with the config's defaults and feasible."""
    snapshot = gui.first_snapshot
    assert snapshot["recording"] == SAMPLE
    assert snapshot["rho_min"] == pytest.approx(0.005) and snapshot["rho_max"] == pytest.approx(0.025)
    assert snapshot["max_violation_ratio"] <= 1 + 1e-6


def test_optimize_request_applies_the_typed_values(gui):
    """An Optimize request draws a new version computed with exactly those values."""
    before = gui.version
    values = panel_values() | {"rho_min": 2.0}
    gui.intents.request(ask.Optimize(values))
    wait_for(lambda: gui.version > before, what="a new spline version")
    assert gui.result.config.rho_min == pytest.approx(0.002)
    assert gui.snapshot()["rho_min"] == pytest.approx(0.002)
    assert gui.result.position.max_violation_ratio <= 1 + 1e-6


def test_semg_replay_works_with_the_file_shown_by_default(gui):
    """Choosing sEMG replay and Play, without touching the file menu, drives the gauge from the sEMG."""
    assert gui.stiffness.semg_file.value == SAMPLE
    gui.intents.set(source="sEMG replay", replay_playing=True)
    seen = set()

    def varied() -> bool:
        seen.add(round(float(gui.stiffness.gauge.value), 3))
        return len(seen) >= 5

    wait_for(varied, timeout=10, what="the gauge to follow the replayed sEMG")
    gui.intents.set(source="slider", replay_playing=False)


def test_take_is_sampled_at_100_hz_after_the_studio_ran_a_while(gui):
    """After seconds of uptime a take is stamped exactly 10 ms apart, as many samples as simulated time allows."""
    wait_for(lambda: gui.sim.time >= 3.0, what="3 s of simulated uptime")
    start, _ = gui.sim.tool_pose()
    gui.intents.set(recording=True, stiffness=0.7)
    wait_for(lambda: gui.recorder.active, what="the take to start")
    k = 0

    def dragged_a_second() -> bool:  # the hand moves on while the take fills (however slow the ticks)
        nonlocal k
        k = min(k + 1, 40)
        target = start + np.array([0.002 * k, 0.001 * k, 0.0])
        gui.intents.set(target_position=target, target_wxyz=np.array([0.0, 1.0, 0.0, 0.0]))
        return k == 40 and gui.recorder.count >= 100

    wait_for(dragged_a_second, timeout=60, what="a second of take")
    gui.intents.set(recording=False)
    wait_for(lambda: not gui.recorder.active, what="the take to stop")
    t = gui.recorder.t
    np.testing.assert_allclose(np.diff(t), 0.01, rtol=0, atol=1e-9)
    # One sample at each 10 ms of simulated time from the start to the stop, both included (the
    # simulated times the loop read when it started and stopped the take, however late it ran).
    rec = gui.recorder
    assert rec.sim_start >= 3.0 and len(t) == math.floor((rec.sim_stop - rec.sim_start) * 100 + 1e-6) + 1
    assert np.allclose(gui.recorder.stiffness, 0.7)
    moved = np.linalg.norm(gui.recorder.position[-1] - gui.recorder.position[0])
    assert moved > 0.02  # the robot followed the hand
    count = len(gui.studio.store.ids())
    gui.intents.request(ask.Save("dragged"))
    wait_for(lambda: len(gui.studio.store.ids()) == count + 1, what="the take to be saved")
    wait_for(lambda: (gui.snapshot()["recording"] or "").startswith("dragged"), what="the saved take to be selected")
    saved = gui.studio.store.demonstration(gui.snapshot()["recording"])
    assert saved.n_samples == len(t)
    np.testing.assert_allclose(np.diff(saved.t), 0.01, rtol=0, atol=1e-9)
    assert gui.recording.dropdown.value == "dragged"  # the menu shows the name the take was saved under
    assert gui.id_of(gui.recording.dropdown.value) == gui.snapshot()["recording"]
    assert "dragged" in gui.recording.dropdown.options
    wait_for(
        lambda: gui.result is not None and gui.result.demonstration.n_samples == len(t), what="the take's optimization"
    )


def test_execution_shows_both_runs_side_by_side(gui):
    """Run demonstration and Run optimized (of a short take): one table with both PAV columns for J1-J7."""
    from app.demonstration import Demonstration

    start, _ = gui.sim.tool_pose()
    t = np.arange(150) * 0.01  # 1.5 s from the arm's pose, 3 cm sideways
    path = start + np.outer(np.sin(np.pi * t / 3.0) ** 2, [0.0, 0.03, 0.0])
    take = gui.studio.save_demonstration(Demonstration(t, path, stiffness=np.full(150, 0.7)), "short take")
    try:
        wait_for(lambda: gui.snapshot()["recording"] == take.id and gui.snapshot()["result_id"], what="its result")
        _execute_both(gui)
    finally:
        gui.studio.delete_recording(take.id)
        gui.intents.request(ask.Select(SAMPLE))
        wait_for(lambda: gui.snapshot()["recording"] == SAMPLE and gui.snapshot()["result_id"], what="the sample")


# The status while a run plays is "<recording>: playing the <raw | optimized> execution" (app/gui/motion.py);
# a sEMG replay's "replaying the sEMG of ..." is not a run.


def _execute_both(gui) -> None:
    gui.intents.request(ask.Execute("raw"))
    wait_for(lambda: "J7" in gui.execute.figures.content, timeout=90, what="the raw execution's figures")
    wait_for(
        lambda: gui.snapshot()["mode"] == "teach" and ": playing the " not in gui.status,
        timeout=90,
        what="the playback to end",
    )
    gui.intents.request(ask.Execute("optimized"))
    wait_for(
        lambda: all(
            "-" not in line.split("|")[2:4]
            for line in gui.execute.figures.content.splitlines()
            if line.startswith("| J")
        ),
        timeout=90,
        what="both columns",
    )
    rows = [line for line in gui.execute.figures.content.splitlines() if line.startswith("| J")]
    assert [row.split("|")[1].strip() for row in rows] == [f"J{k}" for k in range(1, 8)]
    wait_for(  # the take is deleted after this: its playback ends first
        lambda: gui.snapshot()["mode"] == "teach" and ": playing the " not in gui.status,
        timeout=90,
        what="the second playback to end",
    )


def test_guidance_follows_switches_law_and_leaves_no_leftovers(studio_gui):
    """Guidance: the reference follows the hand, the law switches while guiding, leaving removes its markers."""
    gui, port = studio_gui
    wait_for(
        lambda: ": playing the " not in gui.status, timeout=120, what="the playback to end", detail=lambda: gui.status
    )
    client = RawClient(port)
    try:
        client.receive(1.0)
        gui.intents.set(mode="guide", guide_method="lqt")
        wait_for(lambda: gui.snapshot()["mode"] == "guide", what="guidance to start")
        target = gui.result.position.spline.evaluate(np.array([0.5]))[0]
        gui.intents.set(target_position=target)
        wait_for(lambda: "Phase s" in gui.guide.text.content, what="the phase to be shown")
        gui.intents.set(guide_method="gn")
        wait_for(lambda: gui.snapshot()["guide_law"] == "gn", what="the law to switch")
        wait_for(lambda: "**gn**" in gui.guide.text.content, what="the panel to name the active law")
        gui.intents.set(mode="teach")
        wait_for(lambda: gui.snapshot()["mode"] == "teach", what="guidance to end")
        removed = {m.get("name") for m in client.receive(1.0) if m["type"] == "RemoveSceneNodeMessage"}
        assert {"/guide/reference"} <= removed
        created = {m["name"] for m in client.messages if m["type"] == "PointCloudMessage" and m["name"] == "/guide/eds"}
        assert created <= removed  # EDS points, when the path has any near it, are gone too
    finally:
        client.close()


def test_websocket_values_are_validated_and_every_tab_keeps_working(studio_gui):
    """NaN positions, a zero quaternion and log10 lambda = 400 are refused; another tab still gets finite poses."""
    gui, port = studio_gui
    attacker, watcher = RawClient(port), RawClient(port)
    try:
        attacker.receive(1.5)
        watcher.receive(1.5)
        version = gui.version
        lam = gui.result.config.lam
        slider = attacker.uuid_of("log10 lambda", "GuiSliderMessage")
        attacker.send({"type": "GuiUpdateMessage", "uuid": slider, "updates": {"value": 400.0}})
        wait_for(
            lambda: "lambda must be between 0 and 1000" in gui.optimize.message.content, what="the refusal of lambda"
        )
        form = next(m["uuid"] for m in attacker.messages if m["type"] == "GuiFormMessage")
        attacker.send({"type": "GuiFormSubmitMessage", "uuid": form})
        attacker.send(
            {
                "type": "TransformControlsUpdateMessage",
                "name": "/hand",
                "wxyz": (1.0, 0.0, 0.0, 0.0),
                "position": (math.nan, 0.0, 0.3),
                "owner": "",
            }
        )
        wait_for(lambda: "hand position" in gui.status, what="the refusal of a NaN position")
        attacker.send(
            {
                "type": "TransformControlsUpdateMessage",
                "name": "/hand",
                "wxyz": (0.0, 0.0, 0.0, 0.0),
                "position": (0.4, 0.0, 0.3),
                "owner": "",
            }
        )
        wait_for(lambda: "hand orientation" in gui.status, what="the refusal of a zero quaternion")
        ticks = gui.updates  # an optimization asked by the messages above would have started by now
        wait_for(lambda: gui.updates >= ticks + 30 and not gui.snapshot()["optimizing"], what="30 more ticks")
        assert gui.version == version and gui.result.config.lam == lam  # nothing was optimized with lambda = 1e400
        assert np.all(np.isfinite(gui.sim.q))
        start, _ = gui.sim.tool_pose()
        gui.intents.set(target_position=start + np.array([0.0, 0.03, 0.0]))  # the arm moves: other tabs see it
        poses = [
            m for m in watcher.receive(1.0) if m["type"] == "SetPositionMessage" and m["name"].startswith("/robot/")
        ]
        assert len(poses) > 10 and all(np.all(np.isfinite(m["position"])) for m in poses)
        hand = [m for m in watcher.messages if m["type"] == "SetPositionMessage" and m["name"] == "/hand"]
        assert hand and np.all(np.isfinite(hand[-1]["position"]))  # the last pose other tabs got is the valid one
    finally:
        attacker.close()
        watcher.close()


class _FakeHandle:
    """A GUI control of the fake panel builder: a value and the click handlers registered on it."""

    def __init__(self, value=None) -> None:
        self.value, self.content, self.clicks = value, "", []

    def on_click(self, handler):
        self.clicks.append(handler)
        return handler


class _FakeGui:
    """Just enough of viser's GUI API for the export panel, without a server."""

    def __init__(self) -> None:
        self.handles: dict[str, _FakeHandle] = {}

    def add_folder(self, *args, **kwargs):
        import contextlib

        return contextlib.nullcontext()

    def _add(self, label, value=None, *args, **kwargs):
        self.handles[label] = _FakeHandle(value[0] if isinstance(value, list) else value)
        return self.handles[label]

    add_dropdown = add_number = add_button = add_markdown = add_text = add_html = _add


_OR_ZERO = " (or 0 for the demonstration's own times)"


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (math.nan, "**Refused:** rate must be a finite number in (0, 2000] Hz, got nan" + _OR_ZERO),
        (5000.0, "**Refused:** rate must be in (0, 2000] Hz, got 5000 Hz" + _OR_ZERO),
        (-1.0, "**Refused:** rate must be in (0, 2000] Hz, got -1 Hz" + _OR_ZERO),
    ],
)
def test_the_export_panel_refuses_a_bad_rate_with_the_valid_range(value, message):
    """A NaN, too high or negative rate: the loop says a finite number in (0, 2000] Hz (or 0) and prepares nothing;
    a valid rate, 0 and an empty field are prepared. The click itself only records the request."""
    from types import SimpleNamespace

    from app.gui.exporting import Exports
    from app.gui.state import Intents
    from app.gui.use_panels import export_panel

    gui, intents = _FakeGui(), Intents()
    panel = export_panel(gui, intents)
    click = gui.handles["Download"].clicks[0]
    submitted = []
    stored = SimpleNamespace(
        recording_id=SAMPLE, result_id="r1", export=SimpleNamespace(time_law=SimpleNamespace(value="scaled"), speed=0.1)
    )
    loop = SimpleNamespace(  # the part of the loop the download handler reads
        export=panel,
        jobs=SimpleNamespace(submit=lambda kind, job, tag: submitted.append((kind, tag))),
        results=SimpleNamespace(demo_id=SAMPLE, stored=stored),
        studio=None,
        set_status=print,
    )
    panel.rate.value = value
    click(SimpleNamespace(client="tab"))
    (request,) = intents.take()[1]
    assert request.fmt == "csv" and request.client == "tab" and (request.rate_hz == value or math.isnan(value))
    Exports(loop).download(request)
    assert panel.message.content == message and submitted == []
    for good in (250, 0, ""):
        panel.rate.value = good
        click(SimpleNamespace(client="tab"))
        (request,) = intents.take()[1]
        Exports(loop).download(request)
        assert submitted.pop() == ("download", "tab")


def test_dragging_the_rho_min_slider_re_optimizes_without_enter(studio_gui):
    """Slider moves sent as a browser sends them (no Enter, no form submit) redraw the spline with the newest value;
    the demonstration is not sent again, and a drag never runs more than one optimization per value."""
    gui, port = studio_gui
    wait_for(lambda: ": playing the " not in gui.status, timeout=120, what="a playback to end")
    client = RawClient(port)
    try:
        client.receive(1.5)
        slider = client.uuid_of("rho_min [mm]", "GuiSliderMessage")
        # Every field valid first (another test may have left a refused value in one).
        for label, value in (("log10 lambda", -5.0), ("rho_max [mm]", 25.0)):
            client.send(
                {
                    "type": "GuiUpdateMessage",
                    "uuid": client.uuid_of(label, "GuiSliderMessage"),
                    "updates": {"value": value},
                }
            )
        wait_for(
            lambda: "Refused" not in gui.optimize.message.content,
            what="the fields to be valid",
            detail=lambda: gui.optimize.message.content,
        )
        version, submitted, backlog = gui.version, gui.results.live.submitted, len(client.messages)
        start = gui.result
        client.send({"type": "GuiUpdateMessage", "uuid": slider, "updates": {"value": 3.5}})
        wait_for(
            lambda: gui.version > version and gui.snapshot()["rho_min"] == pytest.approx(0.0035),
            what="the spline of rho_min = 3.5 mm",
        )
        assert gui.result.position.max_violation_ratio <= 1 + 1e-6
        values = np.round(np.linspace(3.6, 5.5, 20), 2)
        for value in values:  # a drag: 20 values, 10 ms apart
            client.send({"type": "GuiUpdateMessage", "uuid": slider, "updates": {"value": float(value)}})
            client.receive(0.01)
        wait_for(lambda: gui.result.config.rho_min == pytest.approx(values[-1] * 1e-3), what="the last value's spline")
        assert gui.results.live.submitted - submitted <= 1 + len(values)  # never more than one per value
        client.receive(0.5)
        since = client.messages[backlog:]
        assert "/demo/points" not in {m.get("name") for m in since}  # a rho change never resends the demonstration
        assert any(m.get("name", "").startswith("/tube/") for m in since)  # the tube follows rho
        moved = not np.array_equal(start.position.spline.control_points, gui.result.position.spline.control_points)
        sent = any(m["type"] == "LineSegmentsMessage" and m["name"] == "/splines/constrained" for m in since)
        assert sent or not moved  # a spline that changed was sent
    finally:
        client.close()


def test_a_take_held_still_is_optimized_once_and_drawn_without_a_tube(studio_gui):
    """A saved take of a hand held still (its samples differ by rounding only) is optimized once, not again
    and again: cylinder constraints then hold for any axis, the spline is the point, no tube can be drawn."""
    from app.demonstration import Demonstration

    gui, _ = studio_gui
    rng = np.random.default_rng(7)
    t = np.arange(150) * 0.01
    still = np.tile([0.3069, -2.705e-16, 0.4869], (150, 1)) + 1e-20 * rng.normal(size=(150, 3))
    submitted = gui.results.live.submitted
    recording = gui.studio.save_demonstration(Demonstration(t, still, stiffness=np.zeros(150)), "held still")
    try:
        wait_for(lambda: gui.snapshot()["recording"] == recording.id, what="the saved take to be shown")
        wait_for(lambda: not gui.snapshot()["optimizing"] and gui.results.live.submitted > submitted, what="its end")
        ticks = gui.updates
        wait_for(lambda: gui.updates >= ticks + 30, what="30 more ticks of the loop")
        assert gui.results.live.submitted == submitted + 1  # one optimization, then none until a value changes
        assert gui.snapshot()["result_id"] is not None and gui.result.position.max_violation_ratio <= 1e-6
        assert "tube" not in gui.results.view.handles
    finally:
        gui.studio.delete_recording(recording.id)
        gui.intents.request(ask.Select(SAMPLE))
        wait_for(lambda: gui.snapshot()["recording"] == SAMPLE and gui.snapshot()["result_id"], what="the sample")


def test_reach_in_the_scene_is_the_iks_at_the_placement(studio_gui):
    """A take that leaves the reach: the scene counts (and draws in magenta) the samples from the first one
    the IK cannot reach at the recording's placement, as app.robot.reach names it."""
    from app.demonstration import Demonstration
    from app.robot import PandaModel
    from app.robot.reach import first_unreachable_sample

    gui, _ = studio_gui
    t = np.arange(300) * 0.01
    position = np.c_[np.linspace(0.45, 1.2, 300), np.zeros(300), np.full(300, 0.4)]
    expected = 300 - first_unreachable_sample(PandaModel(), position)
    recording = gui.studio.save_demonstration(Demonstration(t, position, stiffness=np.full(300, 0.5)), "leaves reach")
    try:
        wait_for(lambda: gui.snapshot()["recording"] == recording.id, what="the take to be shown")
        assert gui.snapshot()["out_of_reach"] == expected
        assert "out of reach" in gui.results.view.handles
        wait_for(lambda: gui.snapshot()["optimized_out_of_reach"] is not None, what="the optimized path's reach")
        assert 0 < gui.snapshot()["optimized_out_of_reach"] <= 300
    finally:
        gui.studio.delete_recording(recording.id)
        gui.intents.request(ask.Select(SAMPLE))
        wait_for(lambda: gui.snapshot()["recording"] == SAMPLE and gui.snapshot()["result_id"], what="the sample")


def test_the_placement_gizmo_moves_the_path_saves_it_and_decides_the_reach_again(studio_gui):
    """Dropping the gizmo 1 m farther out: the drawn path nodes take the placement's pose, the recording
    keeps it (as the API's placement), and the reach is decided again there (now out of reach)."""
    gui, _ = studio_gui
    rid = gui.snapshot()["recording"]
    before = gui.studio.placement(rid)
    centre = gui.placing.centre
    try:
        assert gui.snapshot()["out_of_reach"] == 0
        target = tuple(float(v) for v in centre + np.array([1.0, 0.0, 0.0]))
        half = np.deg2rad(30.0) / 2
        gui.intents.request(ask.Place(rid, target, (np.cos(half), 0.0, 0.0, np.sin(half)), True))
        wait_for(lambda: gui.studio.placement(rid) != before, what="the placement to be saved")
        placed = gui.studio.placement(rid)
        assert placed.yaw_deg == pytest.approx(30.0)
        np.testing.assert_allclose(placed.points(centre[None])[0], target, atol=1e-9)
        handle = gui.results.view.handles["constrained"]
        np.testing.assert_allclose(handle.position, placed.translation, atol=1e-9)
        np.testing.assert_allclose(handle.wxyz, (np.cos(half), 0.0, 0.0, np.sin(half)), atol=1e-9)
        wait_for(lambda: gui.snapshot()["out_of_reach"] > 0, what="the reach at the new placement")
    finally:
        gui.studio.set_placement(rid, before)
        wait_for(lambda: gui.snapshot()["out_of_reach"] == 0, what="the reach back at the old placement")


def test_run_on_robot_refuses_a_host_that_is_not_an_address(gui):
    """The Execute panel's host field: a value that is no host name or IP is refused in the status line."""
    gui.intents.request(ask.Execute("optimized", "not a host; rm"))
    wait_for(lambda: "robot host must be" in gui.snapshot()["status"], what="the refusal")
    assert "'not a host; rm'" in gui.snapshot()["status"]
