"""Stiffness > Live in a real browser: headless Chromium connects a real LSL stream and sees the gauge move."""

from __future__ import annotations

import threading
import time
import types
import uuid

import numpy as np
import pytest

from app.lsl import set_scope

set_scope("machine")  # before any LSL use in this process: nothing leaves the machine

from support import CHROMIUM, CHROMIUM_FLAGS, RECORDINGS, free_port, wait_for  # noqa: E402

from app.gui.live_panel import build_live_panel  # noqa: E402
from app.io import read_semg  # noqa: E402
from app.lsl import LiveLink, stream_file  # noqa: E402
from app.semg import calibrate  # noqa: E402

playwright_api = pytest.importorskip("playwright.sync_api", reason="install the test extra: pip install -e '.[test]'")


@pytest.fixture
def scene():
    """A viser server with only the Live panel, refreshed by a loop as the studio's GUI loop would."""
    import viser

    mvc = read_semg(RECORDINGS / "mvc_calibration_synthetic_semg.csv")
    calibration = calibrate(mvc.signal, mvc.rate_hz).calibration
    studio = types.SimpleNamespace(live=LiveLink(publish=False, current_calibration=lambda: calibration))
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    with server.gui.add_folder("Live"):
        panel = build_live_panel(server.gui, studio)
    stop = threading.Event()

    def loop() -> None:
        while not stop.wait(0.01):
            panel.refresh()

    threading.Thread(target=loop, daemon=True).start()
    yield server, panel
    stop.set()
    studio.live.close()
    server.stop()


def test_chromium_connects_a_stream_and_the_gauge_moves(scene):
    """Refresh, pick the stream, Connect: the progress bar follows the live stiffness."""
    server, panel = scene
    name = f"BrowserEMG-{uuid.uuid4().hex[:10]}"
    course = read_semg(RECORDINGS / "obstacle_course_synthetic_semg.csv")
    stop = threading.Event()
    player = threading.Thread(
        target=stream_file, args=(course.t, course.signal), kwargs={"loop": True, "name": name, "stop": stop}
    )
    player.start()
    try:
        with playwright_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)
            page = browser.new_page(viewport={"width": 1280, "height": 860})
            page.goto(f"http://127.0.0.1:{server.get_port()}/")
            refresh = page.get_by_role("button", name="Refresh", exact=True)
            refresh.wait_for(timeout=60_000)
            for _ in range(10):  # a loaded machine may answer discovery late
                refresh.click()
                if wait_for(lambda: any(o.startswith(name) for o in panel.stream_dropdown.options), 3):
                    break
            label = next(o for o in panel.stream_dropdown.options if o.startswith(name))
            target = page.locator("label", has_text="Stream").first.get_attribute("for")
            page.locator(f"[id='{target}']").click()
            page.get_by_role("option", name=label).click()
            assert wait_for(lambda: panel.stream_dropdown.value == label, 10)
            page.get_by_role("button", name="Connect", exact=True).click()
            assert wait_for(lambda: panel.studio.live.live is not None, 20)
            bar = page.get_by_role("progressbar").first
            seen = set()
            deadline = time.monotonic() + 30
            while len(seen) < 3 and time.monotonic() < deadline:
                value = bar.get_attribute("aria-valuenow")
                if value is not None and float(value) > 0:
                    seen.add(round(float(value), 1))
                time.sleep(0.2)
            assert len(seen) >= 3, seen  # the gauge moves with the muscles
            # The state line says live, not stale (the player may be starved a moment on a loaded machine).
            assert wait_for(lambda: "live" in page.get_by_text(name).first.inner_text(), 15)
            browser.close()
    finally:
        stop.set()
        player.join(10)
    assert np.isfinite(panel.studio.live.status()["sigma"])
