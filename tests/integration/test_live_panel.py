"""Stiffness > Live without a browser: a real viser server and a real LSL outlet at machine scope."""

from __future__ import annotations

import socket
import types
import uuid
from pathlib import Path

import numpy as np
import pytest
from support import ShiftedClock

from app.lsl import set_scope

set_scope("machine")  # before any LSL use in this process: nothing leaves the machine

from app.gui.live_panel import build_live_panel  # noqa: E402
from app.io import read_semg  # noqa: E402
from app.lsl import LiveConfig, LiveLink, lsl  # noqa: E402
from app.semg import calibrate  # noqa: E402

RECORDINGS = Path(__file__).resolve().parents[2] / "recordings"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def panel():
    import viser

    mvc = read_semg(RECORDINGS / "mvc_calibration_synthetic_semg.csv")
    calibration = calibrate(mvc.signal, mvc.rate_hz).calibration
    # stale_s leaves the test a second to look at the live gauge, even on a loaded machine.
    config = LiveConfig(resolve_wait_s=0.2, stale_s=1.0)
    live = LiveLink(publish=False, config=config, current_calibration=lambda: calibration)
    studio = types.SimpleNamespace(live=live)
    server = viser.ViserServer(host="127.0.0.1", port=_free_port(), verbose=False)
    with server.gui.add_folder("Live"):
        built = build_live_panel(server.gui, studio, refresh_hz=1e6)
    yield built
    studio.live.close()
    server.stop()


def test_panel_lists_connects_and_the_gauge_follows_the_stiffness(panel):
    """Refresh lists the stream, Connect connects it, and the gauge shows 100 sigma while data flows."""
    name = f"PanelEMG-{uuid.uuid4().hex[:10]}"
    pylsl = lsl()
    out = pylsl.StreamOutlet(pylsl.StreamInfo(name, "EMG", 8, 1000.0, pylsl.cf_double64, name))
    for _ in range(10):  # discovery listens 0.5 s; a loaded machine may answer late
        panel.list_streams()
        panel.refresh()
        if any(o.startswith(name) for o in panel.stream_dropdown.options):
            break
    label = next(o for o in panel.stream_dropdown.options if o.startswith(name))
    panel.stream_dropdown.value = label
    panel.connect()
    live = panel.studio.live.live
    assert live is not None and live.stream.name == name
    course = read_semg(RECORDINGS / "obstacle_course_synthetic_semg.csv").signal[:3000]
    t = pylsl.local_clock() + np.arange(len(course)) / 1000.0
    out.push_chunk(course, list(t))
    assert live.wait_for(t[-1] - 5e-4, 10)
    panel.refresh()
    sigma = live.status().sigma
    assert 0 < sigma and panel.gauge.value == pytest.approx(100.0 * sigma)
    assert "live" in panel.state_text.content and name in panel.state_text.content
    live._pylsl = clock_of_live = ShiftedClock(live._pylsl)  # an injected clock: 1.3 s without data, no sleep
    clock_of_live.ahead = 1.3  # longer than the 1 s stale limit
    panel.refresh()
    assert "stale" in panel.state_text.content and panel.gauge.value == 0.0
    panel.disconnect()
    panel.refresh()
    assert "Not connected" in panel.state_text.content
    del out


def test_panel_says_what_is_wrong_with_a_bad_choice(panel):
    """Connecting with unreadable channels shows the message instead of failing."""
    panel.connect()
    panel.refresh()
    assert "choose a stream first" in panel.state_text.content
