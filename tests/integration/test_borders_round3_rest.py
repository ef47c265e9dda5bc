"""The studio's borders, third round, the rest of issue 25: sizes everywhere, an optimization that answers
before the robot's part, results that stay for their callers, bounded loops, no leaks, right messages."""

from __future__ import annotations

import contextlib
import dataclasses
import os
import signal
import threading
import types

import numpy as np
import pytest
from fastapi.testclient import TestClient
from support import RECORDINGS, StudioProcess, multipart, own_client, plain_demo, wait_for

import app.robot.placed_path as placed_path_module
import app.robot.timed_path as timed_module
import app.studio.admission as admission_module
import app.studio.exports as exports_module
import app.studio.parser as parser_module
from app.api import create_app
from app.cli import main
from app.errors import BusyError, InvalidParameterError
from app.io import parse_demonstration_csv
from app.lsl import LiveConfig, StreamSelector
from app.results import HISTORY_LENGTH, ResultStore, result_bytes
from app.splines import OptimizationConfig
from app.studio import Studio
from tests.unit.test_borders_round3 import _memory_budget

PORT, SCENE_PORT = 8000, 8080
OWN = f"http://127.0.0.1:{PORT}"


@pytest.fixture
def studio(tmp_path):
    return Studio.open(tmp_path / "user")


@pytest.fixture
def client(studio):
    return own_client(studio)


@pytest.fixture
def recording(client) -> str:
    return client.post("/api/recordings", files={"file": ("demo.csv", plain_demo(), "text/csv")}).json()["id"]


@pytest.fixture
def ik_calls(monkeypatch):
    """How often the inverse kinematics ran (every export's costly part)."""
    calls = []
    real = placed_path_module.follow_path

    def counted(*args, **kwargs):
        calls.append(len(args[1]))
        return real(*args, **kwargs)

    monkeypatch.setattr(placed_path_module, "follow_path", counted)
    return calls


def _short(response, *needles: str) -> str:
    """A 422 with a short message that names what is wrong, and no command-line flag."""
    assert response.status_code == 422, response.text[:300]
    assert len(response.content) < 1000, len(response.content)
    detail = response.json()["detail"]
    for needle in needles:
        assert needle in detail, detail
    assert "--" not in detail, f"an HTTP message names a command-line flag: {detail}"
    return detail


# 1. Sizes: the follow-ups ---------------------------------------------------------------------------


def test_an_execution_longer_than_the_row_bound_is_refused_before_allocating():
    """Four samples over 3e6 s (3e9 physics steps of 1 ms: 160 GB of references): refused at once, by count."""
    from app.robot import execute_joint_trajectory

    model = types.SimpleNamespace(timestep=0.001)  # nothing but the step is read before the refusal
    t = np.array([0.0, 1e6, 2e6, 3e6])
    with _memory_budget(), pytest.raises(InvalidParameterError, match="physics steps"):
        execute_joint_trajectory(model, t, np.zeros((4, 7)))


def test_an_irregular_stream_faster_than_an_semg_rate_is_refused_with_a_warning():
    """Timestamps 1 us apart (1 MHz) on an irregular stream: its samples are not used and the status says
    why, instead of an exception in the reader thread."""
    from app.lsl.inlet import LiveSemg
    from app.lsl.screening import RateEstimate

    live = LiveSemg.__new__(LiveSemg)  # the rate check alone, without a stream
    live.config = LiveConfig(rate_estimate_s=1e-4)
    live.stream = types.SimpleNamespace(name="fast")
    live._pylsl = types.SimpleNamespace(local_clock=lambda: 1.0)
    live._lock = threading.Lock()
    live._rate = None
    live._rate_estimate = RateEstimate("fast", live.config.rate_estimate_s, live.config.min_rate_hz)
    t = np.arange(500) * 1e-6
    x, kept = live._measure_rate(np.zeros((500, 2)), t)
    assert len(kept) == 0 and live._rate is None
    assert "above the 100000 Hz" in live._warning and "not used" in live._warning


def test_the_semg_rate_option_shows_and_checks_its_range(capsys):
    """--help names --semg-rate's range; 1e9 Hz is refused with it."""
    with pytest.raises(SystemExit):
        main(["optimize", "--help"])
    shown = " ".join(capsys.readouterr().out.split())
    assert "--semg-rate HZ rate of an sEMG file without a t column [Hz] (in (0, 100000] Hz)" in shown
    with pytest.raises(SystemExit):
        main(["optimize", "demo.csv", "--semg-rate", "1e9"])
    assert "(0, 100000] Hz" in capsys.readouterr().err


def test_a_large_csv_export_is_written_a_block_at_a_time(client, studio, recording, monkeypatch):
    """An export larger than what is kept whole goes out in blocks of rows: no sampling of more rows at once,
    and the file equals the one written whole; at most LARGE_EXPORTS of them are written at once."""
    monkeypatch.setattr(exports_module, "EXPORT_KEPT_BYTES", 10_000)
    monkeypatch.setattr(timed_module, "BLOCK_ROWS", 500)
    sizes = []
    real = timed_module.sample_path
    monkeypatch.setattr(timed_module, "CHECK_BLOCK", 497)  # the limit check's blocks: 497 + the 3 of a jerk
    monkeypatch.setattr(timed_module, "sample_path", lambda path, law, t: sizes.append(len(t)) or real(path, law, t))
    result = client.post(f"/api/recordings/{recording}/optimize", json={"constraint": "ball"}).json()["result_id"]
    response = client.get(f"/api/recordings/{recording}/trajectory.csv", params={"result": result, "rate": 250})
    assert response.status_code == 200 and response.headers["X-Result-Id"] == result
    rows = response.text.count("\n") - 1
    assert rows == 20 * 250 + 1 and max(sizes) <= 500, (rows, max(sizes))
    whole = studio.timed(
        studio.result(recording, result), studio._export_config(studio.result(recording, result), None)
    )
    from app.io import trajectory_csv

    assert response.text == trajectory_csv(whole.trajectory(250.0).columns)
    taken = [studio.exports.large._places.acquire(blocking=False) for _ in range(admission_module.LARGE_EXPORTS)]
    try:  # as many large exports as may be written at once are being written: the next one waits its turn
        busy = client.get(f"/api/recordings/{recording}/trajectory.csv", params={"result": result, "rate": 200})
        assert all(taken) and busy.status_code == 503 and "Retry-After" in busy.headers
    finally:
        for _ in taken:
            studio.exports.large._places.release()


def test_the_limit_check_is_computed_a_block_at_a_time_with_the_same_ratios(studio, recording, monkeypatch):
    """The 1 kHz check of a long law held 2,000,000 samples of every quantity at once (0.7 GB): by blocks of
    97 samples it gives exactly the ratios of one block, and never holds more samples."""
    stored = studio.optimize(recording, OptimizationConfig(constraint="ball"))
    timed = studio.timed(stored, studio._export_config(stored, None))
    whole = timed_module._check(timed.path, timed.law, 1000.0)
    sizes = []
    real = timed_module.sampled_ratios
    monkeypatch.setattr(timed_module, "sampled_ratios", lambda t, *a: sizes.append(len(t)) or real(t, *a))
    monkeypatch.setattr(timed_module, "CHECK_BLOCK", 97)
    blocks = timed_module._check(timed.path, timed.law, 1000.0)
    assert blocks.values == whole.values and np.array_equal(blocks.per_joint, whole.per_joint)
    assert max(sizes) == 100 and sum(sizes) > 20_000


@pytest.mark.parametrize("rows", [0, 1, 2, 3, 4, 7, 10])
def test_the_mcap_messages_are_mcap_ros2s_own_bytes(rows):
    """The numpy CDR encoder (a few hundred bytes a row, at the speed of a copy; mcap-ros2-support's took
    0.6 ms and 3 KB a row) writes exactly what mcap-ros2-support's encoder writes, with and without
    velocities and accelerations."""
    from mcap_ros2._dynamic import serialize_dynamic

    from app.io import mcap

    rng = np.random.default_rng(rows)
    name = "trajectory_msgs/msg/JointTrajectory"
    joints = serialize_dynamic(name, mcap.JOINT_TRAJECTORY_SCHEMA)[name]
    paths = serialize_dynamic("nav_msgs/msg/Path", mcap.PATH_SCHEMA)["nav_msgs/msg/Path"]
    t, q, dq, ddq = np.sort(rng.uniform(0, 100, rows)), *(rng.normal(size=(rows, 7)) for _ in range(3))
    header = {"stamp": mcap._stamp(0.0), "frame_id": mcap.BASE_FRAME}
    for v, a in ((dq, ddq), (None, None), (dq, None)):
        points = [
            {
                "positions": q[i].tolist(),
                "velocities": [] if v is None else v[i].tolist(),
                "accelerations": [] if a is None else a[i].tolist(),
                "effort": [],
                "time_from_start": mcap._stamp(t[i]),
            }
            for i in range(rows)
        ]
        expected = joints({"header": header, "joint_names": list(mcap.JOINT_NAMES), "points": points})
        assert mcap.joint_trajectory_cdr(t, q, v, a) == bytes(expected)
    position, quaternion = rng.normal(size=(rows, 3)), rng.normal(size=(rows, 4))
    poses = [
        {
            "header": {"stamp": mcap._stamp(t[i]), "frame_id": mcap.BASE_FRAME},
            "pose": {
                "position": dict(zip("xyz", position[i].tolist(), strict=True)),
                "orientation": dict(zip("xyzw", quaternion[i].tolist(), strict=True)),
            },
        }
        for i in range(rows)
    ]
    assert mcap.path_cdr(t, position, quaternion) == bytes(paths({"header": header, "poses": poses}))


def test_every_export_cache_is_bounded_in_bytes(studio, monkeypatch):
    """CSV files at many rates: what is kept stays within the byte bound, the oldest go first."""
    monkeypatch.setattr(studio.exports.files, "max_bytes", 600_000)
    entry = studio.add_recording(plain_demo())
    stored = studio.optimize(entry.id, OptimizationConfig(constraint="ball"))
    sizes = [len(studio.export(entry.id, stored.result_id, "csv", rate).content()) for rate in range(20, 140, 10)]
    assert sum(sizes) > 2 * 600_000 and studio.exports.files.size_bytes <= 600_000
    assert studio.exports.timed_paths.size_bytes < 1_000_000 and studio.exports.paths.size_bytes < 2_000_000


# 3. An optimization answers as soon as the spline is solved -------------------------------------------


def test_optimize_answers_before_any_inverse_kinematics(client, recording, ik_calls):
    """The answer comes back with its result_id without the robot's part; the export computes it once."""
    response = client.post(f"/api/recordings/{recording}/optimize", json={"constraint": "ball"})
    assert response.status_code == 200 and ik_calls == []
    body = response.json()
    assert body["result_id"] == response.headers["X-Result-Id"] and body["export"]["time_law"] == "demonstration"
    assert "limit_ratios" not in body
    report = client.get(f"/api/recordings/{recording}/report.json", params={"result": body["result_id"]}).json()
    assert set(report["limit_ratios"]) and len(ik_calls) == 1


def test_the_robot_part_is_computed_once_per_result_whatever_the_rate(client, recording, ik_calls, monkeypatch):
    """CSV at three rates, MCAP, the report, and a second time law: one IK; one time law table per law."""
    laws = []
    real = timed_module._time_law
    monkeypatch.setattr(timed_module, "_time_law", lambda *a: laws.append(a[1].time_law) or real(*a))
    result = client.post(f"/api/recordings/{recording}/optimize", json={"constraint": "ball"}).json()["result_id"]
    for rate in (20, 50, 200):
        csv = client.get(f"/api/recordings/{recording}/trajectory.csv", params={"result": result, "rate": rate})
        assert csv.status_code == 200 and csv.text.count("\n") == 20 * rate + 2
    assert client.get(f"/api/recordings/{recording}/trajectory.mcap", params={"result": result}).status_code == 200
    assert client.get(f"/api/recordings/{recording}/report.json", params={"result": result}).status_code == 200
    timed = {"result": result, "time_law": "time-optimal"}
    for rate in (20, 100):
        response = client.get(f"/api/recordings/{recording}/trajectory.csv", params=timed | {"rate": rate})
        assert response.status_code == 200 and response.headers["X-Time-Law"] == "time-optimal"
    assert len(ik_calls) == 1 and [law.value for law in laws] == ["demonstration", "time-optimal"]


def test_an_export_waits_in_the_optimizations_admission(client, studio, recording):
    """With every slot and every waiting place taken, an export that must compute its robot part is 503 with
    Retry-After at once; one already computed is still answered."""
    result = client.post(f"/api/recordings/{recording}/optimize", json={"constraint": "ball"}).json()["result_id"]
    done = client.get(f"/api/recordings/{recording}/trajectory.csv", params={"result": result})
    assert done.status_code == 200
    taken = 0
    while studio.admission._admitted.acquire(blocking=False):
        taken += 1
    try:
        busy = client.get(
            f"/api/recordings/{recording}/trajectory.csv", params={"result": result, "time_law": "scaled"}
        )
        assert busy.status_code == 503 and int(busy.headers["Retry-After"]) >= 1
        again = client.get(f"/api/recordings/{recording}/trajectory.csv", params={"result": result, "rate": 20})
        assert again.status_code == 200
    finally:
        for _ in range(taken):
            studio.admission._admitted.release()


# 4. A result lives as long as someone may ask for it ---------------------------------------------------


def test_a_callers_result_outlives_many_newer_results(client, studio, recording, monkeypatch):
    """The first result of a caller stays downloadable after 30 newer caller results and 40 of the scene."""
    first = studio.optimize(recording, OptimizationConfig(constraint="ball"))
    monkeypatch.setattr(studio.optimizer, "optimize", lambda demo, config: first.result)
    for _ in range(30):
        studio.optimize(recording, OptimizationConfig(constraint="ball"))
    for _ in range(40):
        studio.optimize(recording, OptimizationConfig(constraint="ball"), origin="scene")
    response = client.get(f"/api/recordings/{recording}/report.json", params={"result": first.result_id})
    assert response.status_code == 200, response.text
    assert len(studio.history(recording)) == HISTORY_LENGTH
    assert [row["origin"] for row in client.get(f"/api/recordings/{recording}/history").json()] == ["scene"] * 20


def test_result_store_keeps_callers_10_minutes_and_bounds_bytes():
    """A fake clock: callers' results beyond the history go after 10 minutes, not before; the scene's never
    push a caller's out; the byte bound drops the oldest first; a deleted recording's go at once."""
    now = [0.0]
    store = ResultStore(keep_s=600.0, max_bytes=10**9, clock=lambda: now[0])
    made = [_stored("r", f"a{k}") for k in range(25)]
    for stored in made:
        store.add(stored, "api")
        now[0] += 1.0
    for k in range(50):
        store.add(_stored("r", f"s{k}"), "scene")
    assert all(store.get("r", s.result_id) is s for s in made)  # 75 s old: all kept
    now[0] += 600.0
    store.add(_stored("r", "late"), "api")
    assert store.get("r", "a0") is None and store.get("other", "late") is None and store.get("r", "late")
    size = result_bytes(_stored("x", "size"))
    assert size > 80_000
    small = ResultStore(max_bytes=3 * size)
    for k in range(6):
        small.add(_stored("x", f"b{k}"), "api")
    assert small.get("x", "b0") is None and small.get("x", "b5") is not None
    assert small.size_bytes["api"] <= 3 * size
    small.drop("x")
    assert small.get("x", "b5") is None and small.latest("x") is None


@dataclasses.dataclass(frozen=True)
class _Spline:
    values: np.ndarray


def _stored(recording: str, result_id: str):
    result = types.SimpleNamespace(position=_Spline(np.zeros(10_000)), orientation=None)
    return types.SimpleNamespace(recording_id=recording, result_id=result_id, result=result)


def test_a_download_looks_its_result_up_once(client, studio, recording, monkeypatch):
    """One request, one lookup (it was three: a result could vanish between them after seconds of work)."""
    result = client.post(f"/api/recordings/{recording}/optimize", json={"constraint": "ball"}).json()["result_id"]
    lookups = []
    real = studio._results.get
    monkeypatch.setattr(studio._results, "get", lambda *a: lookups.append(a) or real(*a))
    for path in ("trajectory.csv", "trajectory.mcap", "report.json"):
        lookups.clear()
        assert client.get(f"/api/recordings/{recording}/{path}", params={"result": result}).status_code == 200
        assert len(lookups) == 1, (path, lookups)


# 5. Off the loop, bounded -------------------------------------------------------------------------------


@pytest.mark.parametrize("channels", [",".join(["1-1"] * 20_000), [1] * 20_000, ",".join(["1-1024"] * 2000)])
def test_a_huge_channel_list_is_refused_by_count_with_a_short_message(client, channels):
    """20,000 ranges (the 14 s request), a list of 20,000 numbers, 2,000 ranges of 1-1024 (14 KB: the 10 MB
    answer): 422 at once, a short message that does not echo the list."""
    response = client.post("/api/stream", json={"selector": "type=EMG", "channels": channels})
    detail = _short(response)
    assert "1-1,1-1" not in detail and "1, 1, 1" not in detail and "1-1024,1-1024" not in detail


@pytest.mark.parametrize(
    ("channels", "needle"),
    [
        ("eight", "cannot read the channels"),
        (["eight"], "entry 'eight'"),
        (2.5, "a list of channel numbers"),
        ("1_0", "cannot read"),
    ],
)
def test_channels_that_are_not_numbers_get_the_studios_own_message(client, channels, needle):
    """ "eight", ["eight"], 2.5 and "1_0" (int() reads it as 10): the message says what channels are."""
    _short(client.post("/api/stream", json={"selector": "type=EMG", "channels": channels}), needle)


def test_discoveries_at_once_are_limited(studio, monkeypatch):
    """While MAX_DISCOVERIES listen, one more is refused at once (503 over HTTP), and served afterwards."""
    from app.lsl import link as link_module

    release, started = threading.Event(), threading.Semaphore(0)

    def listening(selector, wait_s):
        started.release()
        release.wait(30)
        return []

    monkeypatch.setattr(link_module, "discover", listening)
    threads = [
        threading.Thread(target=studio.live.streams, args=(None, 5.0)) for _ in range(link_module.MAX_DISCOVERIES)
    ]
    for thread in threads:
        thread.start()
    for _ in threads:
        assert started.acquire(timeout=30)
    try:
        with pytest.raises(BusyError, match="discoveries are already listening"):
            studio.live.streams(None, 1.0)
        response = TestClient(create_app(studio)).get("/api/streams", params={"wait_s": 1})
        assert response.status_code == 503 and "Retry-After" in response.headers
    finally:
        release.set()
        for thread in threads:
            thread.join(30)
    assert studio.live.streams(None, 1.0) == []


def test_a_calibration_file_is_parsed_like_an_upload(studio, monkeypatch):
    """The calibration's parse goes through the same path as uploads (a child process for a large file)."""
    parsed = []
    real = parser_module.parse_in_child
    monkeypatch.setattr(
        parser_module, "parse_in_child", lambda parse, text: parsed.append(len(text)) or real(parse, text)
    )
    text = (RECORDINGS / "mvc_calibration_synthetic_semg.csv").read_text()
    studio.set_calibration_from_semg(text, persist=False)
    assert parsed == [len(text)]


# 6. No leaks ----------------------------------------------------------------------------------------------


def _children(pid: int) -> list[int]:
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            with contextlib.suppress(OSError):
                with open(f"/proc/{entry}/stat") as handle:
                    fields = handle.read().rsplit(")", 1)[1].split()
                if int(fields[1]) == pid:
                    out.append(int(entry))
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as handle:
            return handle.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_no_child_outlives_the_studio(tmp_path, sig):
    """A studio parses a 6 MB upload in its child; killed (SIGKILL, or SIGTERM), it leaves no process behind:
    neither the parser's child nor multiprocessing's resource tracker."""
    studio = StudioProcess(tmp_path / "user", args=("--no-samples",))
    try:
        rows = "".join(f"{k * 1e-3:.3f},0.4,0.0,0.3,0.5\n" for k in range(250_000))  # 6 MB: parsed in a child
        body, content_type = multipart({"file": ("big.csv", ("t,x,y,z,stiffness\n" + rows).encode())})
        import urllib.request

        request = urllib.request.Request(f"{studio.base}/api/recordings", body, {"Content-Type": content_type})
        with urllib.request.urlopen(request, timeout=120) as answer:
            assert answer.status == 200
        children = _children(studio.process.pid)
        assert len(children) >= 1, "the upload was not parsed in a child process"
        os.kill(studio.process.pid, sig)
        studio.process.wait(30)
        left = [child for child in children if not wait_for(lambda child=child: not _alive(child), timeout=30)]
        assert left == [], f"processes left by the studio: {left}"
    finally:
        studio.stop()
        for child in _children(studio.process.pid) + locals().get("children", []):
            with contextlib.suppress(OSError):
                os.kill(child, signal.SIGKILL)


def _socket_names(fds) -> list:
    import socket

    out = []
    for fd in fds:
        with contextlib.suppress(OSError):
            if os.readlink(f"/proc/self/fd/{fd}").startswith("socket:"):
                sock = socket.socket(fileno=int(fd))
                try:
                    if sock.family in (socket.AF_INET, socket.AF_INET6):
                        out.append(sock.getsockname()[0])
                finally:
                    sock.detach()
    return out


def test_lsl_outlets_listen_on_loopback_only_under_the_machine_scope():
    """Every socket of a new Stiffness outlet (data TCP, time and discovery UDP) is bound to 127.0.0.1."""
    from app.lsl import set_scope
    from app.lsl.outlet import StiffnessOutlet

    set_scope("machine")
    before = set(os.listdir("/proc/self/fd"))
    outlet = StiffnessOutlet(name="LoopbackCheck", source_id="loopback-check")
    try:
        addresses = _socket_names(set(os.listdir("/proc/self/fd")) - before)
        assert len(addresses) >= 2 and set(addresses) == {"127.0.0.1"}, addresses
    finally:
        outlet.close()


def test_failed_connects_leave_no_outlet_and_one_outlet_at_most(monkeypatch):
    """Three connects to a stream that is not there, their errors kept (as a log keeps them): every Stiffness
    outlet made for them is withdrawn at once; a link never holds more than one."""
    from app.lsl import LiveLink, StreamNotFoundError
    from app.lsl import link as link_module
    from app.lsl.outlet import StiffnessOutlet

    made = []

    class Counted(StiffnessOutlet):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            made.append(self)

    monkeypatch.setattr(link_module, "StiffnessOutlet", Counted)
    link = LiveLink(config=LiveConfig(connect_wait_s=0.2))
    errors = []
    for _ in range(3):
        with contextlib.suppress(StreamNotFoundError):
            try:
                link.connect(StreamSelector(name="no-such-stream-25"))
            except StreamNotFoundError as error:
                errors.append(error)  # the traceback holds connect's frame, and its outlet
                raise
    assert len(errors) == 3 and len(made) == 3
    assert all(outlet.closed for outlet in made) and link._outlet is None
    from app.lsl.outlet import semg_outlet

    emg = semg_outlet("Outlets25", 2, 1000.0)
    link.config = LiveConfig(connect_wait_s=10.0)  # connecting returns as soon as the stream answers
    try:
        for _ in range(2):  # a connection, then its replacement: one outlet
            link.connect(StreamSelector(name="Outlets25"))
        assert len(made) == 4 and not made[-1].closed and link._outlet is made[-1]
    finally:
        link.close()
        del emg
    assert made[-1].closed


# 7. Every message right ------------------------------------------------------------------------------------


@pytest.mark.parametrize(("header", "twice"), [("t,x,y,z,x", "'x' twice"), ("t,t,x,y,z", "'t' twice")])
def test_a_header_naming_a_column_twice_is_refused(client, header, twice):
    text = header + "\n" + "".join(f"{k},{k * 0.01},0.1,0.2,0.3\n" for k in range(10))
    _short(client.post("/api/recordings", files={"file": ("demo.csv", text)}), twice)


def test_numbers_with_underscores_or_other_digits_are_refused(client, capsys):
    """'1_0' (float() and numpy read 10) and Arabic-Indic digits: refused in a file, a query, a placement, a flag."""
    text = "t,x,y,z\n0,0.4,0,0.3\n1,1_0,0,0.3\n2,0.4,0,0.3\n"
    _short(client.post("/api/recordings", files={"file": ("demo.csv", text)}), "row 3, column 'x'", "'1_0'")
    other = "t,x,y,z\n0,0.4,0,0.3\n1,٠.٤,0,0.3\n2,0.4,0,0.3\n"
    _short(client.post("/api/recordings", files={"file": ("demo.csv", other)}), "not a number")
    _short(client.get("/api/recordings/x/trajectory.csv", params={"rate": "1_0"}), "rate must be a number")
    _short(client.put("/api/recordings/x/placement", json={"place": "1_0,0,0"}), "X,Y,Z")
    with pytest.raises(SystemExit):
        main(["optimize", "demo.csv", "--rate", "1_0"])
    assert "rate must be a number" in capsys.readouterr().err


def test_a_yaw_of_1e308_degrees_is_refused(client, recording):
    _short(client.put(f"/api/recordings/{recording}/placement", json={"place": [0, 0, 0, 1e308]}), "[-360, 360]")


@pytest.mark.parametrize(
    ("path", "kwargs", "needle"),
    [
        ("/api/streams", {"params": {"wait_s": "nan"}}, "wait_s must be a finite number"),
        ("/api/stream/calibration", {"json": {"lead_in_s": "nan"}}, "lead_in_s must be a finite number"),
        (
            "/api/stream/calibration",
            {"content": '{"contract_s": 1e400}', "headers": {"Content-Type": "application/json"}},
            "contract_s must be a finite number",
        ),
    ],
)
def test_nan_is_refused_as_not_a_number_not_as_out_of_range(client, path, kwargs, needle):
    """NaN wait_s said "<= 5" and NaN lead_in_s "<= 60": they say a finite number is needed."""
    method = client.get if path == "/api/streams" else client.post
    _short(method(path, **kwargs), needle)


def _noise(seconds: float, rate: float = 1000.0) -> str:
    n = int(seconds * rate)
    x = np.random.default_rng(0).normal(size=(n, 2))
    return "t,ch1,ch2\n" + "".join(f"{k / rate:.4f},{a:.4f},{b:.4f}\n" for k, (a, b) in enumerate(x))


def test_calibration_messages(client):
    """A 2-row sEMG said "saturated"; a rate of NaN for a timed file was accepted with a note; a file without
    t asked for a command-line flag over HTTP."""
    two = "t,ch1\n0,0.1\n0.001,0.2\n"
    _short(client.post("/api/calibration", files={"file": ("mvc.csv", two)}), "2 samples", "at least 2 s")
    _short(
        client.post("/api/calibration", files={"file": ("mvc.csv", _noise(3))}, data={"rate": "nan"}), "finite number"
    )
    untimed = "ch1,ch2\n" + "".join(f"{a:.3f},{-a:.3f}\n" for a in np.sin(np.arange(3000)))
    _short(client.post("/api/calibration", files={"file": ("mvc.csv", untimed)}), "no t column", "rate field")
    _short(client.post("/api/calibration", files={"file": ("mvc.csv", _noise(3))}, data={"mains": "55"}), "50 | 60")


def test_semg_stream_refuses_a_slow_file_and_an_absurd_rate(tmp_path, capsys):
    """semg-stream of a 100 Hz file, or at --rate 1e9: one line saying what is valid, nothing streamed."""
    slow = tmp_path / "slow.csv"
    slow.write_text("t,ch1\n" + "".join(f"{k / 100:.2f},{np.sin(k):.3f}\n" for k in range(300)))
    assert main(["semg-stream", str(slow)]) != 0
    assert "below the 500 Hz" in capsys.readouterr().err
    fast = tmp_path / "fast.csv"
    fast.write_text(_noise(1))
    with pytest.raises(SystemExit):
        main(["semg-stream", str(fast), "--rate", "1e9"])
    assert "[500, 20000] Hz" in capsys.readouterr().err


def test_server_options_without_effect_say_so(capsys):
    """--viser-port with --no-gui, --samples with --no-samples: a warning each, not silence."""
    from app.cli.serve import _warn_unused, parse_args

    argv = ["--no-gui", "--viser-port", "9000", "--no-samples", "--samples", "/tmp"]
    _warn_unused(argv, parse_args(argv))
    err = capsys.readouterr().err
    assert "--viser-port 9000 has no effect" in err and "--samples /tmp has no effect" in err


def test_a_rounding_residue_never_shows_a_negative_roughness(studio, recording, monkeypatch):
    """J2 is an integral of a square: -2e-15 (a rounding residue) is reported as 0, in the report and the history."""
    real = studio.optimizer.optimize

    def negative(demo, config):
        result = real(demo, config)
        return dataclasses.replace(result, position=dataclasses.replace(result.position, J2=-2e-15))

    monkeypatch.setattr(studio.optimizer, "optimize", negative)
    stored = studio.optimize(recording, OptimizationConfig(constraint="ball"))
    assert stored.report()["J2"] == 0.0 and stored.summary()["J2"] == 0.0


class _Killed(BaseException):
    """A kill: nothing after it runs (no except OSError, no cleanup)."""


@pytest.mark.parametrize("writes", [0, 1, 2, 3])
def test_a_kill_during_a_save_leaves_no_recording_or_its_name(tmp_path, monkeypatch, writes):
    """Killed after 0, 1, 2 or 3 of the save's file writes (sEMG, metadata, demonstration): the folder, opened
    again, lists either nothing or the recording with the name the user gave."""
    import app.recordings as recordings_module
    from app.recordings import RecordingStore

    real = recordings_module.atomic_write_text
    done = []

    def write(*args, **kwargs):
        if len(done) == writes:
            raise _Killed
        done.append(args[0])
        return real(*args, **kwargs)

    monkeypatch.setattr(recordings_module, "atomic_write_text", write)
    store = RecordingStore(tmp_path)
    semg = _noise(1)
    with contextlib.suppress(_Killed):
        store.add(plain_demo(), "my welding take", semg, parse_demonstration_csv(plain_demo()))
    monkeypatch.setattr(recordings_module, "atomic_write_text", real)
    listed = RecordingStore(tmp_path).list()
    assert listed == [] or [entry.name for entry in listed] == ["my welding take"], listed
    assert (listed != []) == (writes == 3)


def test_an_interrupted_save_leaves_nothing_once_the_folder_is_opened_again(tmp_path):
    """The metadata and sEMG of a save killed before its demonstration are removed at the next start."""
    from app.recordings import RecordingStore

    for name in ("lost-abc123.meta.json", "lost-abc123_semg.csv"):
        path = tmp_path / name
        path.write_text("{}")
        os.utime(path, (0, 0))
    (tmp_path / "kept-abc123.csv").write_text(plain_demo())
    (tmp_path / "kept-abc123.meta.json").write_text('{"name": "kept"}')
    RecordingStore(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept-abc123.csv", "kept-abc123.meta.json"]
