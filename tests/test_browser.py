"""The studio in a real browser: headless Chromium (Debian's) driven by Playwright against server.py.

Shows that the page loads, that the 3D canvas really renders the robot, that a GUI control changes
rho and the spline updates, and that the CSV downloaded through the page parses and stays inside
the tolerances. With UPDATE_SCREENSHOT=1 it writes the README's screenshot, docs/studio.png.
"""

from __future__ import annotations

import csv
import io
import json
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
]

playwright_api = pytest.importorskip("playwright.sync_api", reason="install the test extra: pip install -e '.[test]'")


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _get(url: str) -> dict:
    with urllib.request.urlopen(url, timeout=5) as response:
        return json.loads(response.read())


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    if not Path(CHROMIUM).exists():
        pytest.fail(f"Chromium not found at {CHROMIUM}: apt-get install -y chromium (.ci/run does this)")
    recordings = tmp_path_factory.mktemp("recordings")
    for path in (ROOT / "recordings").glob("*.csv"):
        shutil.copy(path, recordings)
    port, viser_port = _free_port(), _free_port()
    process = subprocess.Popen(
        [
            sys.executable,
            str(ROOT / "server.py"),
            "--port",
            str(port),
            "--viser-port",
            str(viser_port),
            "--recordings",
            str(recordings),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    base = f"http://127.0.0.1:{port}"
    deadline = time.time() + 60
    while time.time() < deadline:
        try:
            if (_get(f"{base}/api/scene").get("version") or 0) >= 1:
                break
        except OSError:
            time.sleep(0.3)
    else:
        process.kill()
        pytest.fail(f"server.py did not serve the sample within 60 s: {process.stdout.read()[-2000:]}")
    yield base, recordings
    process.terminate()
    process.wait(timeout=10)


@pytest.fixture(scope="module")
def page(server):
    base, _ = server
    with playwright_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        page = browser.new_page(viewport={"width": 1400, "height": 860}, accept_downloads=True)
        page.goto(f"{base}/")
        page.wait_for_function("document.getElementById('status').textContent === 'ready'", timeout=30_000)
        frame = page.frame_locator("#viser")
        frame.locator("canvas").first.wait_for(timeout=60_000)
        time.sleep(8)  # software WebGL: let the scene and its meshes arrive and render
        yield page
        browser.close()


def _canvas_pixels(page) -> np.ndarray:
    from PIL import Image

    shot = page.frame_locator("#viser").locator("canvas").first.screenshot()
    return np.asarray(Image.open(io.BytesIO(shot)).convert("RGB"), dtype=float)


def _gui_input(page, label: str):
    """The number box of a viser slider, found through its label."""
    frame = page.frame_locator("#viser")
    target = frame.locator("label", has_text=label).first.get_attribute("for")
    return frame.locator(f"[id='{target}']").locator("xpath=..").locator("input:visible").first


def _checkbox(page, label: str):
    frame = page.frame_locator("#viser")
    target = frame.locator("label", has_text=label).first.get_attribute("for")
    return frame.locator(f"[id='{target}']")


def test_page_loads_and_lists_the_sample(page):
    """The page is served, its status is ready, and the sample demonstration is listed."""
    assert "Teaching studio" in page.title()
    assert page.locator("#recordings li").count() >= 1
    assert "obstacle_course_synthetic" in page.locator("#recordings").inner_text()


def test_canvas_renders_the_robot(page):
    """The 3D canvas is not blank, and hiding the robot changes it where the robot was."""
    with_robot = _canvas_pixels(page)
    assert with_robot.std() > 5, "the canvas is blank"
    frame = page.frame_locator("#viser")
    frame.get_by_text("Show", exact=True).first.click()  # open the folder
    _checkbox(page, "robot").click()
    time.sleep(4)
    without_robot = _canvas_pixels(page)
    changed = np.abs(with_robot - without_robot).sum(axis=2) > 30
    assert changed.mean() > 0.002, "hiding the robot changed nothing: the robot was not rendered"
    _checkbox(page, "robot").click()
    time.sleep(2)


def test_gui_control_changes_rho_and_the_spline_updates(page, server):
    """Typing a new rho_min in the 3D studio's panel re-optimizes: a new spline version is drawn."""
    base, _ = server
    before = _get(f"{base}/api/scene")
    pixels_before = _canvas_pixels(page)
    box = _gui_input(page, "min [mm]")
    box.fill("1.5")
    box.press("Enter")
    deadline = time.time() + 30
    after = before
    while time.time() < deadline:
        after = _get(f"{base}/api/scene")
        if after["version"] > before["version"] and abs(after["rho_min"] - 0.0015) < 1e-9:
            break
        time.sleep(0.2)
    assert after["version"] > before["version"] and after["rho_min"] == pytest.approx(0.0015)
    assert after["n_control_points"] > before["n_control_points"]  # a tighter tube needs a finer spline
    assert after["max_violation_ratio"] <= 1 + 1e-6
    time.sleep(3)
    assert np.abs(_canvas_pixels(page) - pixels_before).sum(axis=2).max() > 30  # the scene redrew


def test_downloaded_csv_parses_and_stays_inside_the_tolerances(page, server):
    """Optimize through the page's form, download the trajectory CSV through its link, check it."""
    base, recordings = server
    page.locator("#recordings li", has_text="obstacle_course_synthetic").first.click()
    page.fill("input[name=rho_min]", "4")
    page.fill("input[name=rho_max]", "20")
    page.select_option("select[name=constraint]", "ball")
    page.click("#optimize-button")
    page.wait_for_function("document.getElementById('status').textContent !== 'optimizing...'", timeout=60_000)
    assert page.locator("#status").inner_text() == "optimized", page.locator("#status").inner_text()
    with page.expect_download(timeout=60_000) as download_info:
        page.click("#download-csv")
    text = Path(download_info.value.path()).read_text()
    rows = list(csv.reader(io.StringIO(text)))
    header, body = rows[0], np.array(rows[1:], dtype=float)
    assert header[:10] == ["t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az"]
    assert header[-7:] == [f"q{k}" for k in range(1, 8)]
    demo = np.loadtxt(recordings / "obstacle_course_synthetic.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(body[:, 0], demo[:, 0])
    rho = 0.020 - (0.020 - 0.004) * demo[:, 4]
    deviation = np.linalg.norm(body[:, 1:4] - demo[:, 1:4], axis=1)
    assert np.all(deviation <= rho * (1 + 1e-6))
    if os.environ.get("UPDATE_SCREENSHOT") == "1":
        toast = page.frame_locator("#viser").locator(".mantine-Notification-closeButton")
        if toast.count():
            toast.first.click()
        time.sleep(4)
        page.screenshot(path=str(ROOT / "docs" / "studio.png"))
