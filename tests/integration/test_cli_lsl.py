"""The live command line: semg-stream, stiffness --stream and calibrate --stream, with real LSL outlets."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import uuid

import numpy as np
import pytest

from app.lsl import set_scope

set_scope("machine")  # before any LSL use in this process: nothing leaves the machine

from support import RECORDINGS, ROOT, push_once_started, wait_for  # noqa: E402

from app.cli import main  # noqa: E402
from app.io import read_semg, semg_csv  # noqa: E402
from app.lsl import LiveConfig, LiveSemg, StreamSelector, discover, lsl  # noqa: E402
from app.semg import calibrate, stiffness_from_semg  # noqa: E402


def _outlet(name, channels=8):
    pylsl = lsl()
    return pylsl.StreamOutlet(pylsl.StreamInfo(name, "EMG", channels, 1000.0, pylsl.cf_double64, name))


def _in_thread(argv):
    done = {}
    thread = threading.Thread(target=lambda: done.update(code=main(argv)))
    thread.start()
    return thread, done


def test_semg_stream_serves_the_file_at_the_asked_rate(tmp_path):
    """semg-stream --loop --rate 2000 is an EMG outlet at 2 kHz with the file's rows in order; Ctrl-C ends it."""
    course = read_semg(RECORDINGS / "obstacle_course_synthetic_semg.csv")
    path = tmp_path / "short_semg.csv"
    path.write_text(semg_csv(course.t[:1500], course.signal[:1500]))
    rows = read_semg(path).signal  # the file as written (6 significant digits)
    name = f"CliEMG-{uuid.uuid4().hex[:10]}"
    command = ["semg-stream", str(path), "--name", name, "--rate", "2000", "--loop"]
    player = subprocess.Popen(
        [sys.executable, "-m", "app", *command], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        assert wait_for(lambda: discover(StreamSelector(name=name), wait_s=0.3), timeout=30)  # the player is up
        live = LiveSemg(StreamSelector(type="EMG", name=name), config=LiveConfig(resolve_wait_s=0.5))
        assert live.stream.rate_hz == 2000.0 and live.stream.channels == 8
        assert wait_for(lambda: live.status().samples >= 2000, timeout=30)  # past a wrap of the 1,500 rows
        seg = live.segment(-np.inf, np.inf)
        live.close()
        player.send_signal(signal.SIGINT)
        assert player.wait(30) == 0
    finally:
        player.kill()
    k0 = int(np.flatnonzero((rows == seg.signal[0]).all(axis=1))[0])  # where the inlet joined
    np.testing.assert_array_equal(seg.signal, rows[(k0 + np.arange(len(seg.t))) % len(rows)])
    np.testing.assert_allclose(np.diff(seg.t), 1 / 2000.0, atol=1e-9)
    assert "streaming" in player.stdout.read()


def test_stiffness_stream_writes_the_live_stiffness_on_the_lsl_clock(tmp_path):
    """stiffness --stream --duration 2 writes t (LSL clock), sigma equal to the offline stiffness."""
    mvc = read_semg(RECORDINGS / "mvc_calibration_synthetic_semg.csv")
    calibration = calibrate(mvc.signal, mvc.rate_hz).calibration
    cal_path = tmp_path / "cal.json"
    cal_path.write_text(json.dumps(calibration.to_dict()))
    name = f"CliEMG-{uuid.uuid4().hex[:10]}"
    out = _outlet(name)
    thread, done = _in_thread(
        [
            "stiffness",
            "--stream",
            f"name={name}",
            "--calibration",
            str(cal_path),
            "--duration",
            "2",
            "--out",
            str(tmp_path / "stiff.csv"),
        ]
    )
    assert out.wait_for_consumers(10)
    raw = read_semg(RECORDINGS / "obstacle_course_synthetic_semg.csv").signal[:3000]
    t = lsl().local_clock() + np.arange(len(raw)) / 1000.0
    for k in range(0, len(raw), 100):
        out.push_chunk(raw[k : k + 100], list(t[k : k + 100]))
    thread.join(30)
    assert done["code"] == 0
    table = np.loadtxt(tmp_path / "stiff.csv", delimiter=",", skiprows=1)
    n = len(table)
    assert 2000 <= n <= 2001  # 2 s of stream time at 1 kHz, both ends
    np.testing.assert_allclose(table[:, 1], stiffness_from_semg(raw, 1000.0, calibration, "causal")[:n], atol=1e-9)
    np.testing.assert_allclose(table[:, 0], t[:n], atol=1e-3)  # the LSL clock (plus the clock correction)
    del out


def test_calibrate_stream_guides_and_writes_the_calibration_of_the_captured_samples(tmp_path, capsys):
    """calibrate --stream prompts three contractions and writes calibrate() of the samples it captured."""
    mvc = read_semg(RECORDINGS / "mvc_calibration_synthetic_semg.csv")
    pushed = np.vstack([mvc.signal, mvc.signal])  # the default protocol lasts 25 s
    name = f"CliEMG-{uuid.uuid4().hex[:10]}"
    out = _outlet(name)
    thread, done = _in_thread(["calibrate", "--stream", f"name={name}", "--out", str(tmp_path / "cal.json")])
    assert out.wait_for_consumers(10)
    t = lsl().local_clock() + np.arange(len(pushed)) / 1000.0
    printed: list[str] = []

    def prompted() -> bool:
        printed.append(capsys.readouterr().err)
        return "Relax" in "".join(printed)

    push_once_started(out, pushed, t, prompted)
    thread.join(60)
    assert done["code"] == 0
    written = json.loads((tmp_path / "cal.json").read_text())
    candidates = [calibrate(pushed[:n], 1000.0).calibration.to_dict() for n in (25_001, 25_000)]
    assert written in candidates
    err = "".join(printed) + capsys.readouterr().err
    assert "Stiffen your hand as hard as you can (3 of 3)" in err and "Contraction 1 of 3 in 3" in err
    del out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["stiffness", "--stream", "type=EMG", "--calibration", "CAL", "--out", "x.csv"], "needs --duration"),
        (["calibrate", "FILE", "--stream", "type=EMG", "--out", "x.json"], "not both or neither"),
        (["calibrate", "--out", "x.json"], "not both or neither"),
        (["semg-stream", "FILE", "--lsl-scope", "nowhere"], "neither a scope name"),
        (["calibrate", "--stream", "kind=EMG", "--out", "x.json"], "type=EMG, name=NAME or source_id=ID"),
    ],
)
def test_live_options_fail_with_one_line(tmp_path, capsys, args, message):
    """Wrong live options exit 2 with a one-line message saying what would work."""
    mvc = RECORDINGS / "mvc_calibration_synthetic_semg.csv"
    cal = tmp_path / "cal.json"
    cal.write_text(json.dumps(calibrate(read_semg(mvc).signal, 1000.0).calibration.to_dict()))
    args = [str(mvc) if a == "FILE" else str(cal) if a == "CAL" else a for a in args]
    code = main(args)
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.count("\n") == 1, err
