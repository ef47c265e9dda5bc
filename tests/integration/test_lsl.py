"""Live sEMG over LSL with real outlets on this machine (no mocks of pylsl), always at machine scope."""

from __future__ import annotations

import math
import os
import threading
import uuid
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from app.lsl import set_scope

SCOPE_FILE = set_scope("machine")  # before any LSL use in this process: nothing leaves the machine

from support import ShiftedClock, push_once_started, until_found  # noqa: E402

from app.errors import InvalidParameterError, SignalError  # noqa: E402
from app.io import read_semg  # noqa: E402
from app.lsl import (  # noqa: E402
    CaptureProtocol,
    LiveConfig,
    LiveSemg,
    MvcCapture,
    StiffnessOutlet,
    StreamFormatError,
    StreamNotFoundError,
    StreamScopeError,
    StreamSelector,
    discover,
    lsl,
    stream_file,
    take_semg,
)
from app.semg import calibrate, stiffness_at, stiffness_from_semg  # noqa: E402

RECORDINGS = Path(__file__).resolve().parents[2] / "recordings"
# Quick discovery, same behaviour; never stale while a test looks (a loaded machine may run it late).
FAST = LiveConfig(resolve_wait_s=0.2, reconnect_every_s=0.1, stale_s=30.0)


@pytest.fixture(scope="module")
def whole_course():
    """The shipped obstacle-course sEMG, 60 s of 8 channels at 1 kHz."""
    return read_semg(RECORDINGS / "obstacle_course_synthetic_semg.csv").signal


@pytest.fixture(scope="module")
def course(whole_course):
    """Its first 20 s."""
    return whole_course[:20_000]


@pytest.fixture(scope="module")
def mvc():
    return read_semg(RECORDINGS / "mvc_calibration_synthetic_semg.csv")


@pytest.fixture(scope="module")
def calibration(mvc):
    return calibrate(mvc.signal, mvc.rate_hz).calibration


@pytest.fixture
def opened():
    """Close whatever a test connected, even when it fails."""
    things: list = []
    yield things
    for thing in things:
        if isinstance(thing, LiveSemg):
            thing.close()
    things.clear()


def unique(prefix: str = "TestEMG") -> str:
    """Stream names no other test (or helper on this machine) uses."""
    return f"{prefix}-{uuid.uuid4().hex[:10]}"


def outlet(name, channels=8, rate=1000.0, fmt="double64", type_="EMG", source_id=None):
    pylsl = lsl()
    formats = {"double64": pylsl.cf_double64, "float32": pylsl.cf_float32, "int16": pylsl.cf_int16}
    formats["string"] = pylsl.cf_string
    info = pylsl.StreamInfo(name, type_, channels, rate, formats[fmt], source_id or name)
    return pylsl.StreamOutlet(info)


def push(out, signal, t, chunk=100):
    """Push samples with explicit timestamps: faster than real time, timing still known exactly."""
    for k in range(0, len(signal), chunk):
        out.push_chunk(np.ascontiguousarray(signal[k : k + chunk]), list(t[k : k + chunk]))


def connect(name, calibration=None, config=FAST, opened=None, **selector):
    live = LiveSemg(StreamSelector(name=name, **selector), calibration, config)
    if opened is not None:
        opened.append(live)
    return live


def collect(live):
    """Record every chunk the live stream processes: t, sigma, envelope sum."""
    chunks: list = []
    live.add_listener(lambda t, sigma, env: chunks.append((t.copy(), None if sigma is None else sigma.copy())))
    return chunks


def drain(live, t_end, timeout=10.0):
    """Wait for the sample pushed at t_end (its timestamp moves by the clock correction, << 1 ms here)."""
    assert live.wait_for(t_end - 5e-4, timeout), str(live.status().to_dict())


# --------------------------------------------------------------------------------- scope, selector
def test_scope_is_machine_and_named_by_lslapicfg():
    """Tests run with a configuration that keeps discovery on this machine and IPv6 off."""
    text = Path(os.environ["LSLAPICFG"]).read_text()
    assert Path(os.environ["LSLAPICFG"]) == SCOPE_FILE
    assert "ResolveScope = machine" in text and "IPv6 = disable" in text


def test_scope_cannot_change_once_fixed_and_unknown_scopes_are_refused():
    """A second, different scope in one process is refused with a message naming the valid ones."""
    with pytest.raises(StreamScopeError, match="already running with scope 'machine'"):
        set_scope("site")
    assert set_scope("machine") == SCOPE_FILE


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("type=EMG", StreamSelector(type="EMG")),
        ("name=Myo, type=EMG", StreamSelector(type="EMG", name="Myo")),
        ("source_id=trigno-1", StreamSelector(source_id="trigno-1")),
    ],
)
def test_selector_parses(text, expected):
    """Selectors read back what they say."""
    assert StreamSelector.parse(text) == expected


@pytest.mark.parametrize("text", ["EMG", "kind=EMG", "name=", "type=EMG,type=EEG", ""])
def test_bad_selectors_say_what_is_valid(text):
    """A selector that cannot be read names the valid forms."""
    with pytest.raises(InvalidParameterError, match="type=|twice"):
        StreamSelector.parse(text)


# ------------------------------------------------------------------------------------ discovery
def test_discovery_describes_streams(opened):
    """A stream on this machine is listed with its channel count, rate, source id and format."""
    name = unique()
    out = outlet(name, channels=5, rate=2000.0, fmt="float32", source_id="src-" + name)
    found = until_found(lambda: discover(StreamSelector(name=name), wait_s=1.0))
    assert [(d.channels, d.rate_hz, d.source_id, d.channel_format, d.type) for d in found] == [
        (5, 2000.0, "src-" + name, "float32", "EMG")
    ]
    del out


# ------------------------------------------------------------------------- live == offline (eq. 1)
def test_live_stiffness_equals_offline_stiffness_of_the_same_file(whole_course, calibration, opened):
    """Streamed in chunks, the stiffness of every sample equals the file's offline stiffness to 1e-9."""
    course = whole_course
    name = unique()
    out = outlet(name)
    live = connect(name, calibration, opened=opened)
    chunks = collect(live)
    t = lsl().local_clock() + np.arange(len(course)) / 1000.0
    push(out, course, t, chunk=37)  # chunks that do not divide the RMS window
    drain(live, t[-1])
    t_live = np.concatenate([c[0] for c in chunks])
    sigma_live = np.concatenate([c[1] for c in chunks])
    offline = stiffness_from_semg(course, 1000.0, calibration, "causal")
    assert len(t_live) == len(course)
    np.testing.assert_allclose(sigma_live, offline, rtol=0, atol=1e-9)
    # the timestamps are the pushed ones, moved by liblsl's clock correction only
    correction = live.status().time_correction_s
    np.testing.assert_allclose(t_live, t + correction, rtol=0, atol=1e-3)
    seg = live.segment(-math.inf, math.inf)
    np.testing.assert_array_equal(seg.signal, course)  # the raw ring holds exactly what was sent
    assert live.current()[1] == pytest.approx(offline[-1], abs=1e-9)
    del out


def test_picked_int16_channels_equal_offline_of_those_columns(calibration, opened):
    """Integer samples and channel picking: the picked columns give their offline stiffness."""
    rng = np.random.default_rng(4)
    raw = np.round(rng.normal(0, 300, size=(5000, 12)) * np.linspace(0.2, 1.5, 5000)[:, None]).astype(np.int16)
    picks = (2, 3, 5, 7, 8, 9, 11, 12)
    name = unique()
    out = outlet(name, channels=12, fmt="int16")
    live = connect(name, calibration, config=LiveConfig(channels=picks, resolve_wait_s=0.2), opened=opened)
    chunks = collect(live)
    t = lsl().local_clock() + np.arange(len(raw)) / 1000.0
    push(out, raw, t)
    drain(live, t[-1])
    sigma = np.concatenate([c[1] for c in chunks])
    offline = stiffness_from_semg(raw[:, [p - 1 for p in picks]].astype(float), 1000.0, calibration, "causal")
    np.testing.assert_allclose(sigma, offline, rtol=0, atol=1e-9)
    assert live.channels == picks
    del out


def test_irregular_rate_stream_uses_the_rate_of_its_timestamps(course, calibration, opened):
    """An irregular-rate stream at 2 kHz by its timestamps is processed as a 2 kHz recording."""
    name = unique()
    out = outlet(name, rate=lsl().IRREGULAR_RATE)
    live = connect(name, calibration, opened=opened)
    chunks = collect(live)
    signal = course[:6000]
    t = lsl().local_clock() + np.arange(len(signal)) / 2000.0
    push(out, signal, t)
    drain(live, t[-1])
    sigma = np.concatenate([c[1] for c in chunks])
    assert live.rate_hz == pytest.approx(2000.0, rel=1e-6)
    offline = stiffness_from_semg(signal, live.rate_hz, calibration, "causal")
    np.testing.assert_allclose(sigma, offline, rtol=0, atol=1e-9)
    del out


# ------------------------------------------------------------------------------ gaps, stale, lost
def test_gaps_are_recorded_as_gaps_without_invented_samples(course, opened):
    """Samples that never came are a jump in t: nothing is filled in, the gap is listed."""
    name = unique()
    out = outlet(name)
    live = connect(name, opened=opened)
    t = lsl().local_clock() + np.arange(3000) / 1000.0
    kept = np.r_[0:1000, 1250:3000]  # 250 samples never sent
    push(out, course[kept], t[kept])
    drain(live, t[-1])
    seg = live.segment(-math.inf, math.inf)
    assert len(seg.t) == len(kept)
    np.testing.assert_array_equal(seg.signal, course[kept])
    (gap,) = live.gaps()
    assert gap.missing == 250
    assert gap.t_before == pytest.approx(seg.t[999]) and gap.t_after == pytest.approx(seg.t[1000])
    assert live.status().gaps == 1
    del out


def test_stream_goes_stale_without_data_and_fresh_with_it(course, opened):
    """After stale_s without data the state is stale; new data makes it connected again."""
    name = unique()
    out = outlet(name)
    # stale_s leaves the test a second to look at the fresh state, even on a loaded machine.
    live = connect(name, config=LiveConfig(stale_s=1.0, resolve_wait_s=0.2), opened=opened)
    clock = lsl().local_clock
    t = clock() + np.arange(100) / 1000.0
    push(out, course[:100], t)
    drain(live, t[-1])
    live._pylsl = clock_of_live = ShiftedClock(live._pylsl)  # injected: 1.3 s pass at once, no sleep
    clock_of_live.ahead = 1.3
    status = live.status()
    assert status.state == "stale" and status.stale and "no data" in status.message
    t2 = max(clock(), t[-1]) + np.arange(1, 101) / 1000.0  # stamps on the stream's own clock
    push(out, course[100:200], t2)
    drain(live, t2[-1])
    assert live.status().state == "connected"
    del out


def test_drop_out_then_reconnect_continues_with_a_gap(course, calibration, opened):
    """The outlet vanishes (lost, with a message), comes back, and streaming resumes after a gap."""
    name = unique()
    out = outlet(name)
    live = connect(name, calibration, opened=opened)
    clock = lsl().local_clock
    t = clock() + np.arange(1000) / 1000.0
    push(out, course[:1000], t)
    drain(live, t[-1])
    del out  # the device's app quits
    for _ in range(100):
        if live.status().state == "lost":
            break
        threading.Event().wait(0.05)
    status = live.status()
    assert status.state == "lost" and "vanished" in status.message
    out = outlet(name)  # and starts again
    for _ in range(200):
        if live.status().reconnects == 1:
            break
        threading.Event().wait(0.05)
    assert live.status().reconnects == 1
    t2 = max(clock(), t[-1] + 0.5) + np.arange(1000) / 1000.0
    push(out, course[1000:2000], t2)
    drain(live, t2[-1])
    seg = live.segment(-math.inf, math.inf)
    np.testing.assert_array_equal(seg.signal, course[:2000])
    assert [g.t_before for g in live.gaps()] == [pytest.approx(seg.t[999])]
    assert live.status().state == "connected"
    del out


# --------------------------------------------------------------------------------- bad streams
def test_wrong_type_is_refused(opened):
    """A stream chosen by name whose type is not EMG is refused, and the message says how to insist."""
    name = unique("Markers")
    out = outlet(name, channels=8, type_="EEG")
    with pytest.raises(StreamFormatError, match=r"wrong type 'EEG'.*type=EEG,name="):
        connect(name, opened=opened)
    live = connect(name, opened=opened, type="EEG")  # chosen on purpose: accepted
    assert live.stream.type == "EEG"
    del out


def test_text_streams_are_refused(opened):
    """A string-format stream carries no sEMG samples."""
    name = unique()
    out = outlet(name, channels=1, rate=lsl().IRREGULAR_RATE, fmt="string")
    with pytest.raises(StreamFormatError, match="string samples, not numbers"):
        connect(name, opened=opened)
    del out


def test_too_few_channels_for_the_calibration(calibration, opened):
    """A 4-channel stream cannot serve an 8-channel calibration; picking beyond the count is refused."""
    name = unique()
    out = outlet(name, channels=4)
    with pytest.raises(StreamFormatError, match="too few channels: 4, where the calibration needs 8"):
        connect(name, calibration, opened=opened)
    with pytest.raises(StreamFormatError, match=r"too few channels for channel\(s\) \[6\].*1\.\.4"):
        connect(name, config=LiveConfig(channels=(1, 6), resolve_wait_s=0.2), opened=opened)
    del out


def test_rate_below_500_hz_is_refused(opened):
    """A 250 Hz stream is below what the chain needs, and the message says so."""
    name = unique()
    out = outlet(name, rate=250.0)
    with pytest.raises(StreamFormatError, match="250 Hz, below the 500 Hz"):
        connect(name, opened=opened)
    del out


def test_missing_stream_lists_what_was_seen(opened):
    """Nothing matches: the error says so and how to start a stream."""
    with pytest.raises(StreamNotFoundError, match="no LSL stream matches name=.*semg-stream"):
        connect(unique("Nobody"), opened=opened)


def test_non_finite_samples_are_dropped_with_a_message_and_a_gap(course, calibration, opened):
    """NaN samples never reach the chain: they are dropped, said, and leave a gap."""
    name = unique()
    out = outlet(name)
    live = connect(name, calibration, opened=opened)
    signal = course[:2000].copy()
    signal[700:710, 3] = np.nan
    t = lsl().local_clock() + np.arange(len(signal)) / 1000.0
    push(out, signal, t)
    drain(live, t[-1])
    status = live.status()
    assert status.dropped == 10 and "non-finite" in status.message and "channel 4" in status.message
    assert [g.missing for g in live.gaps()] == [10]
    seg = live.segment(-math.inf, math.inf)
    assert np.isfinite(seg.signal).all() and len(seg.t) == 1990
    del out


# ------------------------------------------------------------------------------ capture (eq. 2)
def test_guided_capture_gives_the_offline_calibration_of_the_same_samples(mvc, opened):
    """The capture's calibration equals calibrate() on the samples it captured, prompts in order."""
    name = unique()
    out = outlet(name)
    live = connect(name, opened=opened)
    protocol = CaptureProtocol(lead_in_s=1.5, contract_s=2.0, relax_s=3.5)  # 18 s < the 19.8 s recording
    prompts = []
    capture = MvcCapture(live, protocol, on_prompt=prompts.append)
    result = {}
    runner = threading.Thread(target=lambda: result.update(value=capture.run()))
    runner.start()
    t = lsl().local_clock() + np.arange(len(mvc.signal)) / 1000.0
    push_once_started(out, mvc.signal, t, lambda: capture.prompt is not None)
    runner.join(timeout=20)
    calibration = result["value"].calibration
    index = np.round((capture.segment.t - live.status().time_correction_s - t[0]) * 1000.0).astype(int)
    offline = calibrate(mvc.signal[index[0] : index[-1] + 1], 1000.0).calibration
    assert np.array_equal(index, np.arange(index[0], index[-1] + 1))
    assert calibration == offline
    assert len(calibration.windows) == 3
    phases = [p.phase for p in prompts]
    assert phases[0] == "rest" and phases[-1] == "done"
    assert sum(1 for a, b in zip(phases[:-1], phases[1:], strict=True) if (a, b) == ("rest", "contract")) == 3
    countdown = [p.seconds_left for p in prompts if p.phase == "contract" and p.contraction == 1]
    assert countdown == [2, 1]
    del out


# ----------------------------------------------------------------------------- recording a take
def test_saved_take_replays_offline_as_seen_live(course, calibration, opened):
    """The take's saved sEMG (with its pre-roll) gives offline the stiffness seen live, to 1e-9."""
    name = unique()
    out = outlet(name)
    live = connect(name, calibration, opened=opened)
    t = lsl().local_clock() + np.arange(len(course)) / 1000.0
    push(out, course, t)
    drain(live, t[-1])
    t_demo = t[12_000] + 0.01 * np.arange(500) + 0.0042  # the recorder's 100 Hz stamps, between sEMG samples
    seg = take_semg(live, t_demo[0], t_demo[-1])
    rate = 1.0 / np.median(np.diff(seg.t))
    replay = stiffness_at(seg.t, stiffness_from_semg(seg.signal, rate, calibration, "causal"), t_demo)
    np.testing.assert_allclose(replay, live.stiffness_at(t_demo), rtol=0, atol=1e-9)
    assert seg.t[0] <= t_demo[0] - 5.0 + 1e-3 and seg.t[-1] >= t_demo[-1]
    del out


# ------------------------------------------------------------------------------------- outlets
def test_stiffness_outlet_publishes_a_100_hz_sample_and_hold_of_sigma(course, calibration, opened):
    """The Stiffness stream carries sigma at the last sEMG sample at or before each 10 ms tick."""
    name = unique()
    out = outlet(name)
    live = connect(name, calibration, opened=opened)
    chunks = collect(live)
    publisher = StiffnessOutlet(name=unique("Stiffness"), source_id=unique("stiffness"))
    live.add_listener(publisher)
    (found,) = until_found(lambda: discover(StreamSelector(type="Stiffness", name=publisher.name), wait_s=1.0))
    assert (found.channels, found.rate_hz) == (1, 100.0)
    pylsl = lsl()
    info = pylsl.resolve_bypred(f"name='{publisher.name}'", 1, 10.0)[0]  # returns as soon as it answers
    receiver = pylsl.StreamInlet(info)
    receiver.open_stream(10.0)
    t = pylsl.local_clock() + np.arange(3000) / 1000.0 + 0.00037
    push(out, course[:3000], t)
    drain(live, t[-1])
    t_live = np.concatenate([c[0] for c in chunks])
    sigma = np.concatenate([c[1] for c in chunks])
    ticks = math.floor(t_live[-1] / 0.01 + 1e-9) - math.ceil(t_live[0] / 0.01 - 1e-9) + 1
    values, stamps = [], []
    deadline = pylsl.local_clock() + 10.0  # delivery runs on liblsl's threads, after the push
    while len(stamps) < ticks and pylsl.local_clock() < deadline:
        v, s = receiver.pull_chunk(timeout=0.1, max_samples=1000, as_numpy=True)
        values.extend(v[:, 0]), stamps.extend(s)
    v, s = receiver.pull_chunk(timeout=0.2, max_samples=1000, as_numpy=True)  # and nothing more comes
    values.extend(v[:, 0]), stamps.extend(s)
    stamps = np.asarray(stamps)
    expected = sigma[np.searchsorted(t_live, stamps + 1e-9, side="right") - 1]
    assert len(stamps) == ticks  # every 10 ms tick of the LSL clock inside the 3 s of sEMG
    np.testing.assert_allclose(np.diff(stamps), 0.01, atol=1e-9)
    np.testing.assert_allclose(values, expected, rtol=0, atol=1e-12)
    live.remove_listener(publisher)
    del out


def test_stream_file_loops_the_recording_unchanged_at_its_rate(course, opened):
    """A looped file arrives sample for sample, wrapping at its end, stamped at its rate."""
    name = unique("File")
    signal = course[:300]
    stop, started, done = threading.Event(), threading.Event(), {}

    def play():
        done["n"] = stream_file(
            np.arange(300) / 1000.0, signal, loop=True, name=name, stop=stop, on_started=lambda t0: started.set()
        )

    player = threading.Thread(target=play)
    player.start()
    try:
        started.wait(5)
        live = connect(name, opened=opened)
        first = live.status().samples
        while live.status().samples < first + 450:  # past at least one wrap of the 300-sample file
            threading.Event().wait(0.05)
    finally:
        stop.set()
        player.join(10)
    seg = live.segment(-math.inf, math.inf)
    k0 = int(np.flatnonzero((signal == seg.signal[0]).all(axis=1))[0])  # where the inlet came in
    np.testing.assert_array_equal(seg.signal, signal[(k0 + np.arange(len(seg.t))) % 300])
    np.testing.assert_allclose(np.diff(seg.t), 1e-3, atol=1e-9)
    assert live.stream.rate_hz == 1000.0 and done["n"] >= k0 + len(seg.t)
    with pytest.raises(SignalError, match="shape"):
        stream_file(np.zeros(1), np.zeros((1, 8)))


# ------------------------------------------------------------------------------ the studio's link
def test_link_owns_one_connection_and_calibrates_from_the_stream(mvc, course, opened):
    """Connect, calibrate by guided capture, see the stiffness, disconnect: one owner throughout."""
    from app.lsl import LiveLink

    results = []
    link = LiveLink(on_calibration=results.append, publish=False, config=FAST)
    name = unique()
    out = outlet(name)
    assert link.status() == {"connected": False} and link.stiffness() is None
    status = link.connect(StreamSelector(name=name), channels=[1, 2, 3, 4, 5, 6, 7, 8])
    assert status["connected"] and status["channels"] == [1, 2, 3, 4, 5, 6, 7, 8] and not status["calibrated"]
    opened.append(link.live)
    link.start_capture(CaptureProtocol(lead_in_s=1.5, contract_s=2.0, relax_s=3.5))
    with pytest.raises(InvalidParameterError, match="already running"):
        link.start_capture()
    t = lsl().local_clock() + np.arange(len(mvc.signal)) / 1000.0
    push_once_started(out, mvc.signal, t, lambda: "prompt" in link.capture_status())
    for _ in range(200):
        if link.capture_status()["state"] != "running":
            break
        threading.Event().wait(0.05)
    capture = link.capture_status()
    assert capture["state"] == "done" and capture["prompt"]["phase"] == "done", capture
    assert results and results[0].calibration.to_dict() == capture["calibration"]
    t2 = t[-1] + np.arange(1, 2001) / 1000.0
    push(out, course[:2000], t2)
    drain(link.live, t2[-1])
    assert link.status()["calibrated"]
    expected = stiffness_from_semg(np.vstack([mvc.signal, course[:2000]]), 1000.0, results[0].calibration, "causal")[
        -1
    ]  # the chain ran over the whole stream
    assert link.stiffness() == pytest.approx(expected, abs=1e-9)
    assert link.disconnect() and not link.disconnect()
    assert link.status() == {"connected": False}
    del out


# ------------------------------------------------------------------- a take recorded in the studio
def test_take_recorded_while_streaming_reproduces_offline(course, mvc, tmp_path):
    """A take saved with its raw sEMG (a gap inside) keeps every double64 sample bit for bit and replays with
    the stiffness seen live."""
    from app.io import parse_semg_csv, semg_csv
    from app.semg import semg_stiffness_for_demonstration
    from app.splines import Demonstration
    from app.studio import Studio

    studio = Studio.open(tmp_path / "recordings")
    studio.set_calibration_from_semg(semg_csv(mvc.t, mvc.signal))
    name = unique()
    out = outlet(name)
    try:
        studio.live.connect(StreamSelector(name=name))
        live = studio.live.live
        t = studio.live.clock() + np.arange(len(course)) / 1000.0
        kept = np.r_[0:11_000, 11_300 : len(course)]  # 0.3 s that never arrive, inside the take
        push(out, course[kept], t[kept])
        drain(live, t[-1])
        t_demo = t[9_000] + 0.01 * np.arange(600)  # the recorder's stamps: t_start + k * 0.01 s
        position = np.c_[np.cos(t_demo), np.sin(t_demo), 0.1 * (t_demo - t_demo[0])] * 0.3
        seen_live = live.stiffness_at(t_demo)
        correction = live.status().time_correction_s
        entry = studio.save_live_take(Demonstration(t_demo, position, stiffness=seen_live), "live take")
    finally:
        studio.live.close()
        del out
    saved_semg = parse_semg_csv(studio.store.semg_text(entry.id))
    stored = studio.store.demonstration(entry.id)
    replayed = studio.demonstration(entry.id, "causal")  # what an optimization with causal alignment uses
    # = optimize --semg --semg-alignment causal
    offline = semg_stiffness_for_demonstration(stored, saved_semg, studio.calibration, "causal")
    np.testing.assert_allclose(stored.stiffness, offline.stiffness, rtol=0, atol=1e-12)
    np.testing.assert_allclose(replayed.stiffness, offline.stiffness, rtol=0, atol=1e-12)
    # The saved file's rate is estimated from its stamps (1000.000003 Hz measured: LSL stamps hours after boot
    # carry ~1e-11 s of rounding each); the filters designed at that rate differ from the stream's 1 kHz ones,
    # by 1.9e-9 in the take's first 1.3 s. At the stream's nominal rate the replay is the live stiffness.
    at_1khz = replace(saved_semg, rate_hz=1000.0)
    nominal = semg_stiffness_for_demonstration(stored, at_1khz, studio.calibration, "causal")
    np.testing.assert_allclose(nominal.stiffness, seen_live, rtol=0, atol=1e-12)
    assert saved_semg.rate_hz == pytest.approx(1000.0, rel=1e-8)
    np.testing.assert_allclose(offline.stiffness, seen_live, rtol=0, atol=1e-8)
    t_local = t[kept] + correction  # the pushed stamps as the inlet sees them
    np.testing.assert_allclose(stored.t, t_demo - t_demo[0], atol=1e-9)
    # the gap is in the saved sEMG as a jump in t, with no sample invented
    steps = np.diff(saved_semg.t)
    assert np.count_nonzero(steps > 1.5e-3) == 1 and steps.max() == pytest.approx(0.301, abs=1e-6)
    inside = (t_local >= t_demo[0] - 5.0) & (t_local <= t_demo[-1] + 1.5e-3)
    assert len(saved_semg.t) == np.count_nonzero(inside)
    assert np.array_equal(saved_semg.signal, course[kept][inside])  # nothing the stream carried is rounded
    assert saved_semg.t[0] == pytest.approx(-5.0, abs=2e-3)


def test_a_take_late_in_a_long_session_replays_like_live(whole_course, calibration):
    """Ten minutes into a stream, a take's 5 s pre-roll replay still equals the live chain to 1e-9."""
    from app.semg import EmgChain, EmgChainConfig
    from app.semg.calibration import stiffness

    session = np.vstack([whole_course] * 10)  # 10 min of 8 channels at 1 kHz
    chain = EmgChain(EmgChainConfig(), 8)
    live = np.concatenate(
        [stiffness(chain.process(session[k : k + 37]), calibration.e_max) for k in range(0, len(session), 37)]
    )
    for take in (50_000, 300_000, 590_000):
        replay = stiffness(EmgChain(EmgChainConfig(), 8).process(session[take - 5000 : take + 8000]), calibration.e_max)
        np.testing.assert_allclose(replay[5000:], live[take : take + 8000], rtol=0, atol=1e-9)


def test_an_absurd_channel_range_is_refused_at_once():
    """1-100000000 is a typing mistake: refused with the valid range, without building the list."""
    from app.lsl.config import parse_channels

    with pytest.raises(InvalidParameterError, match=r"within 1\.\.1024: channel numbers >= 1"):
        parse_channels("1-100000000")
    assert parse_channels("1-4,7") == (1, 2, 3, 4, 7)
