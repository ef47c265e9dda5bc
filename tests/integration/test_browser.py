"""The studio in a real browser: headless Chromium (Debian's) driven by Playwright against server.py.

One studio and one page for the module. Each broken behaviour of issue 16 has a test here (the
take's rate, the page's list after Teach > Save, a failed upload, a refused download, the Guide's
plot and markers), and the page and the 3D panel are shown to agree both ways. With
UPDATE_SCREENSHOT=1 it writes the README's screenshots: docs/studio.png, docs/studio-guide.png
(the first-run guide) and docs/studio-legend.png (the panel's legend).
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from playwright.sync_api import TimeoutError as PlaywrightTimeout
from playwright.sync_api import sync_playwright  # the test extra installs it; a missing browser suite must fail
from support import CHROMIUM, CHROMIUM_FLAGS, StudioProcess, multipart, serve_page, wait_for

from app.guide import GUIDE_STEPS
from app.parameters import specs
from app.robot import ExportConfig

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
SAMPLE = "obstacle_course_synthetic"
SCREENSHOTS = os.environ.get("UPDATE_SCREENSHOT") == "1"


def _get(url: str) -> dict | list:
    with urllib.request.urlopen(url, timeout=10) as response:
        return json.loads(response.read())


STUDIO: list = []  # the running studio, for failure messages


def _until(check, timeout: float, what: str) -> None:
    if wait_for(check, timeout=timeout, interval=0.2):
        return
    detail = ""
    if STUDIO:
        scene = _get(f"{STUDIO[0].base}/api/scene")
        detail = f"\nscene: {scene}\nserver output:\n{''.join(STUDIO[0].output[-40:])}"
    pytest.fail(f"timed out after {timeout} s waiting for {what}{detail}")


@pytest.fixture(scope="module")
def studio(tmp_path_factory):
    if not Path(CHROMIUM).exists():
        pytest.fail(f"Chromium not found at {CHROMIUM}: apt-get install -y chromium (.ci/run does this)")
    folder = tmp_path_factory.mktemp("recordings")
    process = StudioProcess(folder, gui=True)  # its output is drained and kept in process.output
    STUDIO[:] = [process]
    _until(lambda: (_get(f"{process.base}/api/scene").get("version") or 0) >= 1, 60, "the sample's first optimization")
    yield process, folder
    process.stop()


@pytest.fixture(scope="module")
def page(studio):
    process, _ = studio
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)
        page = browser.new_page(viewport={"width": 1280, "height": 800}, accept_downloads=True)
        page.goto(f"{process.base}/")
        page.wait_for_function("document.getElementById('status').textContent === 'ready'", timeout=30_000)
        frame = page.frame_locator("#viser")
        frame.locator("canvas").first.wait_for(timeout=60_000)
        page.guide_was_open = page.locator("#guide[open]").count() == 1
        page.wait_for_function("document.querySelector('#recordings li.selected')", timeout=30_000)
        page.first_selected = page.evaluate("document.querySelector('#recordings li.selected').dataset.id")
        page.first_scene = _get(f"{process.base}/api/scene")["recording"]
        if SCREENSHOTS and page.guide_was_open:
            _until_rendered(page)
            page.screenshot(path=str(DOCS / "studio-guide.png"))
        if page.guide_was_open:
            page.locator("#guide-close").dispatch_event("click")  # a DOM click: a busy renderer delays real ones
        toast = frame.locator(".mantine-Notification-closeButton")  # "software WebGL", expected here
        if toast.count():
            toast.first.dispatch_event("click")  # a DOM click: the busy software renderer may delay a real one
        _until_rendered(page)  # software WebGL: the scene and its meshes arrive and render
        yield page
        browser.close()


def _scene(studio) -> dict:
    return _get(f"{studio[0].base}/api/scene")


def _select_sample(page, studio) -> None:
    """Show the sample, whatever a test before left selected (a test must not rely on the one before)."""
    if _scene(studio)["recording"] != SAMPLE:
        page.locator("#recordings li", has_text=SAMPLE).first.dispatch_event("click")
    _until(lambda: _scene(studio)["recording"] == SAMPLE and _scene(studio)["result_id"], 60, "the sample's result")


def _frame(page):
    return page.frame_locator("#viser")


def _panel_input(page, label: str):
    """The number box of a viser slider or number field, found through its label."""
    target = _frame(page).locator("label", has_text=label).first.get_attribute("for")
    return _frame(page).locator(f"[id='{target}']").locator("xpath=..").locator("input:visible").first


def _press(page, name: str) -> None:
    """Click a panel button (a DOM click: the docked panel's scroll area may overlap it)."""
    _frame(page).get_by_role("button", name=name, exact=True).first.dispatch_event("click")


# Every element's box in the panel's frame: the same in two looks in a row once a folder's animation has ended.
_PANEL_GEOMETRY = (
    "(body) => JSON.stringify([...body.querySelectorAll('*')].map((e) => {"
    " const r = e.getBoundingClientRect(); return [r.x, r.y, r.width, r.height]; }))"
)


def _until_still(look, same, timeout: float, what: str) -> None:
    """Wait until ``look()`` gives an answer (not None) that ``same`` finds equal to the one before."""
    seen: list = []

    def settled() -> bool:
        seen.append(look())
        return len(seen) > 1 and seen[-1] is not None and seen[-2] is not None and same(seen[-2], seen[-1])

    _until(settled, timeout, what)


def _open_folder(page, name: str) -> None:
    """Open or close a panel folder and wait for its animation to end (the panel's geometry holds still)."""
    # A DOM click: a real one waits for the renderer, which software WebGL can keep busy for over 30 s
    _frame(page).get_by_text(name, exact=True).first.dispatch_event("click")
    body = _frame(page).locator("body")
    _until_still(lambda: body.evaluate(_PANEL_GEOMETRY), str.__eq__, 20, f"the {name} folder to open or close")


def _canvas_pixels(page) -> np.ndarray:
    from PIL import Image

    shot = _frame(page).locator("canvas").first.screenshot()
    return np.asarray(Image.open(io.BytesIO(shot)).convert("RGB"), dtype=float)


def _until_rendered(page, timeout: float = 120) -> None:
    """Wait until the canvas shows a picture (not blank) and holds still: two shots in a row differ in under
    0.5 % of their pixels (the meshes have arrived and rendered)."""

    def picture():
        try:
            pixels = _canvas_pixels(page)
        except PlaywrightTimeout:  # the canvas was still moving (the layout settles after the first frames)
            return None
        return pixels if pixels.std() > 5 else None

    def still(a, b) -> bool:
        return a.shape == b.shape and (np.abs(a - b).sum(axis=2) > 30).mean() < 0.005

    _until_still(picture, still, timeout, "the scene to render and hold still")


def test_first_run_guide_favicon_and_the_sample(page, studio):
    """A first visit opens the guide; the page has a favicon; the sample is listed and selected in both faces."""
    assert page.guide_was_open
    assert page.locator("link[rel=icon]").get_attribute("href") == "/static/favicon.svg"
    with urllib.request.urlopen(f"{studio[0].base}/static/favicon.svg", timeout=5) as response:
        assert response.status == 200 and b"<svg" in response.read()
    assert SAMPLE in page.locator("#recordings").inner_text()
    shown = " ".join(page.locator("#guide-steps").text_content().split())
    for title, text in GUIDE_STEPS:  # the one guide: the panel's Help shows the same text (app/guide.py)
        assert f"{title} {text}".replace("**", "").replace("*", "") in shown
    assert page.first_selected == SAMPLE and page.first_scene == SAMPLE  # at the first visit, whatever ran since


def test_canvas_renders_the_robot_beside_the_panel(page):
    """The canvas is not blank, hiding the robot changes it, and the docked panel leaves the scene visible."""
    with_robot = _canvas_pixels(page)
    assert with_robot.std() > 5, "the canvas is blank"
    _open_folder(page, "Show")
    target = _frame(page).locator("label", has_text="robot").first.get_attribute("for")
    box = _frame(page).locator(f"[id='{target}']")
    box.click()

    def robot_gone() -> bool:
        return (np.abs(with_robot - _canvas_pixels(page)).sum(axis=2) > 30).mean() > 0.002

    _until(robot_gone, 30, "hiding the robot to change the canvas (else the robot was not rendered)")
    box.click()
    _open_folder(page, "Show")
    canvas = _frame(page).locator("canvas").first.bounding_box()
    assert canvas["width"] >= 300  # at 1280 px the scene keeps a usable width next to both panels
    if SCREENSHOTS:
        _until_rendered(page)
        page.screenshot(path=str(DOCS / "studio.png"))


def _drag(page, slider, fraction: float, frame=None) -> None:
    """Drag a slider with the mouse (press, move in steps, release) to ``fraction`` of its track; no Enter."""
    slider.scroll_into_view_if_needed()
    box = slider.bounding_box()
    y = box["y"] + box["height"] / 2
    page.mouse.move(box["x"] + box["width"] * 0.5, y)
    page.mouse.down()
    page.mouse.move(box["x"] + box["width"] * fraction, y, steps=12)
    page.mouse.up()


def test_dragging_the_panel_slider_re_optimizes_and_the_page_follows(page, studio):
    """Dragging rho_min in the 3D panel (no Enter) re-optimizes while it moves; the page's form shows the value."""
    _select_sample(page, studio)
    before = _scene(studio)
    target = _frame(page).locator("label", has_text="rho_min [mm]").first.get_attribute("for")
    track = _frame(page).locator(f"[id='{target}']")  # the Mantine slider's root (its track)
    _drag(page, track, 0.12)  # to about 2.8 mm of the 0.5-20 mm range
    _until(lambda: _scene(studio)["rho_min"] != before["rho_min"], 60, "the scene to optimize with the dragged value")
    _until(lambda: _scene(studio)["version"] > before["version"], 60, "a new spline version")
    after = _scene(studio)
    assert after["max_violation_ratio"] <= 1 + 1e-6 and 0.0005 <= after["rho_min"] <= 0.006

    def page_shows_the_scene() -> bool:  # the scene's value now (a drag may still be delivering newer ones)
        shown = page.evaluate("Number(document.querySelector('[data-key=rho_min]').value)")
        return abs(shown - _scene(studio)["rho_min"] * 1e3) < 1e-6

    _until(page_shows_the_scene, 20, "the page's form to show the scene's rho_min")


def test_dragging_the_page_slider_moves_the_scene(page, studio):
    """The page's rho_max slider applies while it is dragged: the scene re-optimizes with the value it ends at."""
    _select_sample(page, studio)
    before = _scene(studio)
    slider = page.locator("[data-slider=rho_max]")
    _drag(page, slider, 0.6)
    field = page.locator("[data-key=rho_max]")
    _until(lambda: abs(float(field.input_value()) - before["rho_max"] * 1e3) > 1, 20, "the field to follow the slider")
    wanted = float(field.input_value()) * 1e-3
    _until(lambda: abs(_scene(studio)["rho_max"] - wanted) < 1e-9, 60, "the scene to optimize with the page's value")
    summary = page.locator("#optimize-summary")
    _until(lambda: _scene(studio)["result_id"] in summary.inner_text(), 30, "the page to show the scene's result")


def test_page_value_moves_the_scene(page, studio):
    """A value typed in the page (applied on Enter) reaches the scene, which re-optimizes with it, once."""
    _select_sample(page, studio)
    history = f"{studio[0].base}/api/recordings/{SAMPLE}/history"
    before = {row["result_id"] for row in _get(history)}
    field = page.locator("[data-key=rho_max]")
    field.fill("30")
    field.press("Enter")
    _until(lambda: abs(_scene(studio)["rho_max"] - 0.030) < 1e-9, 60, "the scene's rho_max of 30 mm")
    summary = page.locator("#optimize-summary")
    _until(lambda: _scene(studio)["result_id"] in summary.inner_text(), 30, "the page to show the scene's result")
    ticks = _scene(studio)["scene_updates"]  # a second optimization would have been asked by now: 30 ticks on
    _until(lambda: _scene(studio)["scene_updates"] >= ticks + 30 and not _scene(studio)["optimizing"], 30, "30 ticks")
    new = [row for row in _get(history) if row["result_id"] not in before]
    assert len(new) == 1 and new[0]["rho_max"] == pytest.approx(0.030)  # Enter applied the value: optimized once


def test_a_refused_value_reads_alike_on_both_faces_and_is_never_clamped(page, studio):
    """rho_min = 0 mm is refused in the same words by the page and the panel; the panel's box keeps the 0 when
    it loses focus (no clamp to the slider's end); 0.4 mm, below the slider's drawn range, is valid and applies."""
    _select_sample(page, studio)
    field = page.locator("[data-key=rho_min]")
    field.fill("0")
    field.press("Enter")
    words = "rho_min must be between 0.01 and 1000 mm, got 0 mm"
    assert page.locator("#error-rho_min").inner_text() == words
    before = _scene(studio)
    box = _panel_input(page, "rho_min [mm]")
    box.fill("0")
    message = _frame(page).locator("p", has_text="Refused:").first
    _until(lambda: message.count() and words in message.inner_text(), 20, "the panel's refusal")
    box.press("Tab")  # leaves the box: a slider's box clamps into its drawn range here, unless it was widened
    ticks = _scene(studio)["scene_updates"]
    _until(lambda: _scene(studio)["scene_updates"] >= ticks + 20, 20, "20 more ticks")
    assert box.input_value() == "0" and _scene(studio)["rho_min"] == before["rho_min"]
    box.fill("0.4")
    box.press("Tab")
    _until(lambda: abs(_scene(studio)["rho_min"] - 0.0004) < 1e-12, 120, "the scene to optimize with 0.4 mm")
    assert box.input_value() == "0.4"
    page.wait_for_function("document.getElementById('error-rho_min').textContent === ''", timeout=20_000)
    box.fill("5")
    box.press("Tab")
    _until(lambda: abs(_scene(studio)["rho_min"] - 0.005) < 1e-12 and _scene(studio)["result_id"], 120, "5 mm again")


def test_failed_upload_does_not_act_on_the_previous_recording(page, studio, tmp_path):
    """After a refused upload, Optimize and Download are disabled until a recording is chosen again."""
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y\n0,1,2\n")
    page.set_input_files("#upload-form input[name=file]", str(bad))
    page.click("#upload-form button[type=submit]")
    page.wait_for_function("document.getElementById('status').textContent.startsWith('upload failed')", timeout=20_000)
    assert page.locator("#optimize-button").is_disabled()
    assert page.locator("#download-button").is_disabled()
    assert "upload failed" in page.locator("#optimize-summary").inner_text()
    page.locator("#recordings li", has_text=SAMPLE).first.click()
    page.wait_for_function("!document.getElementById('optimize-button').disabled", timeout=20_000)


def _far_csv() -> str:
    """A recording beyond the Panda's reach; 3000 s long: at 2000 Hz its export would be 6 million rows."""
    t = np.linspace(0, 3000, 7)
    rows = ["t,x,y,z,stiffness"] + [f"{v:.1f},{1.4 + 0.00005 * v:.4f},{0.05 * np.sin(v):.4f},0.3,0.5" for v in t]
    return "\n".join(rows) + "\n"


def _far_away(page, studio) -> dict:
    """The far-away recording, uploaded through the API if no test has uploaded it yet; listed on the page."""
    listed = [e for e in _get(f"{studio[0].base}/api/recordings") if e["id"].startswith("far-away")]
    if not listed:
        body, content_type = multipart({"file": ("far.csv", _far_csv().encode()), "name": ("", b"far away")})
        request = urllib.request.Request(f"{studio[0].base}/api/recordings", body, {"Content-Type": content_type})
        with urllib.request.urlopen(request, timeout=30) as response:
            listed = [json.loads(response.read())]
    page.locator("#recordings li", has_text=listed[0]["name"]).first.wait_for(timeout=30_000)
    return listed[0]


def test_out_of_reach_path_is_named_and_a_refused_download_is_shown(page, studio, tmp_path):
    """A path beyond the Panda's reach is named in the scene's status; a download the server refuses is shown."""
    _select_sample(page, studio)
    far = tmp_path / "far.csv"
    far.write_text(_far_csv())
    page.set_input_files("#upload-form input[name=file]", str(far))
    page.fill("#upload-form input[name=name]", "far away")
    page.click("#upload-form button[type=submit]")
    _until(lambda: (_scene(studio)["recording"] or "").startswith("far-away"), 30, "the upload to be shown")
    _until(lambda: "out of reach" in _scene(studio)["status"], 60, "the scene to name the out-of-reach samples")
    page.wait_for_function(  # and the page, in its status line (reach on both faces)
        "document.getElementById('status').textContent.includes(\"out of the Panda's reach\")", timeout=60_000
    )
    page.wait_for_function("!document.getElementById('download-button').disabled", timeout=90_000)
    page.fill("#export-rate", "2000")
    # The scene may still be re-optimizing the new recording (the button is off until its result is shown).
    page.wait_for_function("!document.getElementById('download-button').disabled", timeout=90_000)
    page.click("#download-button", timeout=90_000)
    page.wait_for_function(
        "document.getElementById('download-message').textContent.startsWith('not downloaded')", timeout=60_000
    )
    assert "rows" in page.locator("#download-message").inner_text()
    assert "download refused" in page.locator("#status").inner_text()
    page.fill("#export-rate", "")
    page.locator("#recordings li", has_text=SAMPLE).first.click()
    _until(lambda: _scene(studio)["recording"] == SAMPLE, 30, "the sample again")


def test_downloaded_csv_parses_and_stays_inside_the_tolerances(page, studio):
    """The page's CSV download is the shown optimization: named by its settings, inside its tolerances."""
    _select_sample(page, studio)
    page.select_option("#export-law", "demonstration")  # at the demonstration's own timing, whatever ran before
    page.wait_for_function("!document.getElementById('download-button').disabled", timeout=90_000)
    scene = _scene(studio)
    with page.expect_download(timeout=120_000) as download_info:
        page.click("#download-button")
    download = download_info.value
    assert scene["recording"] in download.suggested_filename
    rows = list(csv.reader(io.StringIO(Path(download.path()).read_text())))
    header, body = rows[0], np.array(rows[1:], dtype=float)
    assert header[:10] == ["t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az"]
    assert header[-7:] == [f"q{k}" for k in range(1, 8)]
    demo = np.loadtxt(ROOT / "recordings" / f"{SAMPLE}.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(body[:, 0], demo[:, 0])
    deviation = np.linalg.norm(body[:, 1:4] - demo[:, 1:4], axis=1)
    # The cylinder bounds the deviation across the path by rho and along it by cylinder_along (1) x rho:
    # its Euclidean length by sqrt(2) rho; the ball and the box (per axis: sqrt(3)) as their shapes say.
    factor = {"cylinder": np.sqrt(2.0), "ball": 1.0, "box": np.sqrt(3.0)}[scene["constraint"]]
    assert np.all(deviation <= factor * scene["rho_max"] * (1 + 1e-6))


def test_a_late_answer_never_undoes_the_newer_selection(page, studio):
    """The answer to the page's PUT /api/selection may arrive after the event of the scene's newer result.

    The page chooses the far-away recording; its answer (that recording, no result yet) is held back
    until the scene has optimized it and the page has heard so; then the late answer arrives. The page
    keeps the newest selection: Download stays on, for the result the scene shows.
    """
    far = _far_away(page, studio)  # uploaded by the test above, or here when it has not run (any order)
    _select_sample(page, studio)  # so that choosing the far-away recording changes the selection
    page.wait_for_function(f"document.querySelector('#recordings li.selected')?.dataset.id === '{SAMPLE}'")
    held = []

    def hold(route):  # runs inside the Playwright calls below
        if route.request.method == "PUT":
            held.append((route, route.fetch()))  # the studio has changed the selection; its answer waits
        else:
            route.continue_()

    page.route("**/api/selection", hold)
    shows_far = (  # the scene's result for the far-away recording has reached the page
        f"document.querySelector('#recordings li.selected')?.dataset.id === '{far['id']}'"
        " && !document.getElementById('download-button').disabled"
    )
    try:
        page.locator("#recordings li", has_text=far["name"]).first.click()
        # page.evaluate, not a sleep, between the polls: Playwright runs the route handler only inside its calls
        _until(lambda: page.evaluate(shows_far), 60, "the page to show the far-away recording's result")
        scene = _scene(studio)
        assert len(held) == 1 and scene["recording"] == far["id"] and scene["result_id"]
        route, answer = held[0]
        page.evaluate(  # every status the page shows from now on (another may follow the late answer's at once)
            "window.statuses = []; new MutationObserver(() => window.statuses.push("
            "document.getElementById('status').textContent)).observe(document.getElementById('status'),"
            " {childList: true, characterData: true, subtree: true})"
        )
        route.fulfill(response=answer)
        answered = f"window.statuses.includes('selected {far['name']}')"
        _until(lambda: page.evaluate(answered), 20, "the late answer to reach the page")
        assert page.evaluate(shows_far), "the late answer undid the newer selection"
        summary = page.locator("#optimize-summary")
        _until(lambda: scene["result_id"] in summary.inner_text(), 20, "the page to name the scene's result")
    finally:
        page.unroute("**/api/selection")
    page.locator("#recordings li", has_text=SAMPLE).first.click()
    _until(lambda: _scene(studio)["recording"] == SAMPLE and _scene(studio)["result_id"], 60, "the sample's result")


def test_teach_take_is_100_hz_and_the_page_list_refreshes(page, studio):
    """Record and Save in the panel after minutes of uptime: 10 ms steps, and the page lists it at once."""
    process, folder = studio
    _open_folder(page, "Teach")
    _press(page, "Record")
    _until(lambda: _scene(studio)["recording_take"]["active"], 20, "the take to start")
    _until(lambda: _scene(studio)["recording_take"]["samples"] >= 120, 60, "1.2 s of take")  # however slow the ticks
    _press(page, "Stop")
    _until(lambda: not _scene(studio)["recording_take"]["active"], 20, "the take to stop")
    _press(page, "Save")  # the name field is empty (a hint, not a value): saved as "demonstration"
    page.wait_for_function(
        "[...document.querySelectorAll('#recordings li')].some((li) => li.dataset.id.startsWith('demonstration-'))",
        timeout=30_000,
    )
    saved = next(folder.glob("demonstration-*.csv"))
    t = np.loadtxt(saved, delimiter=",", skiprows=1, usecols=0)
    assert len(t) >= 100
    np.testing.assert_allclose(np.diff(t), 0.01, rtol=0, atol=1e-6)
    _open_folder(page, "Teach")


def test_guide_plot_has_its_height_and_its_markers_go(page, studio):
    """The Guide's phase plot is drawn at full height; Back to teaching leaves guidance."""
    page.locator("#recordings li", has_text=SAMPLE).first.click()  # the take above holds still: guide the sample
    _until(lambda: _scene(studio)["recording"] == SAMPLE and _scene(studio)["result_id"], 60, "the sample's result")
    _open_folder(page, "Guide")
    frame = _frame(page)
    _press(page, "Start guidance")
    _until(lambda: _scene(studio)["mode"] == "guide", 30, "guidance to start")
    plot = frame.locator(".uplot", has_text="Phase along the path").first
    plot.wait_for(timeout=30_000)
    assert plot.bounding_box()["height"] > 120
    _press(page, "Back to teaching")
    _until(lambda: _scene(studio)["mode"] == "teach", 30, "guidance to end")
    _open_folder(page, "Guide")


def test_legend_is_in_the_panel(page):
    """The panel's legend names the colour scale and the three splines."""
    legend = _frame(page).locator("table", has_text="approximating (lambda = 0)").first
    legend.wait_for(timeout=10_000)
    text = legend.inner_text()
    assert "smoothing (unconstrained)" in text and "out of the Panda's reach" in text
    if SCREENSHOTS:
        legend.scroll_into_view_if_needed()
        _until_rendered(page)
        page.screenshot(path=str(DOCS / "studio-legend.png"))


def test_another_site_can_neither_read_an_export_nor_frame_the_studio(page, studio):
    """A page on another port of this machine (another site to the studio) shows an <img> of a costly export
    and frames the studio: Chromium sends the GET without an Origin and it is answered 403 before any work,
    and the frame stays empty (frame-ancestors 'self'), so no click on a decoy can reach the studio's buttons."""
    base = studio[0].base
    export = f"{base}/api/recordings/{SAMPLE}/trajectory.csv?result={_scene(studio)['result_id']}&rate=1000"
    hostile = f'<html><body><img id="img" src="{export}"><iframe id="frame" src="{base}/"></iframe></body></html>'

    server, url = serve_page(hostile)
    context = page.context.browser.new_context()
    other = context.new_page()
    answers: dict[str, int] = {}
    other.on("response", lambda response: answers.__setitem__(response.url, response.status))
    try:
        # The <img>'s answer is hidden from the page (Chromium's opaque response blocking): the DevTools
        # protocol reports the status the network stack received.
        cdp = context.new_cdp_session(other)
        cdp.send("Network.enable")
        statuses: dict[str, int] = {}
        cdp.on("Network.responseReceivedExtraInfo", lambda e: statuses.__setitem__(e["requestId"], e["statusCode"]))
        urls: dict[str, str] = {}
        cdp.on("Network.requestWillBeSent", lambda e: urls.__setitem__(e["requestId"], e["request"]["url"]))
        other.goto(url, wait_until="load")
        img = [rid for rid, url in urls.items() if url == export]
        other.wait_for_function("document.getElementById('img').complete", timeout=30_000)
        assert img and statuses.get(img[0]) == 403
        assert other.evaluate("document.getElementById('img').naturalWidth") == 0
        framed = [f for f in other.frames if f is not other.main_frame]
        assert framed, "the iframe was not created"
        for frame in framed:  # Chromium refused to render the studio in it: none of the studio's page is there
            assert frame.evaluate("document.getElementById('recordings') === null")
        assert not any(url.endswith("/api/config") for url in answers)  # the studio's script never ran there
    finally:
        context.close()
        server.shutdown()
        server.server_close()


def _checkbox(page, label: str):
    """A panel checkbox by its exact label."""
    exact = re.compile(f"^{re.escape(label)}$")
    target = _frame(page).locator("label").filter(has_text=exact).first.get_attribute("for")
    return _frame(page).locator(f"[id='{target}']")


def test_the_face_walkthrough_every_control_does_what_it_says(page, studio):
    """The studio's face, point by point: each drawn layer's Show toggle hides and shows it; an Optimize with the
    shown values runs nothing; lambda reads as a number on both faces; the time law and the limit ratios are on
    the page, and a download over a limit asks first; the panel's Download is one click; name fields hold
    placeholders, not values."""
    _select_sample(page, studio)
    # 2. Every Show toggle of a layer drawn on the sample hides it and shows it again.
    _open_folder(page, "Show")
    for label in ("demonstration", "tube", "approximating (lambda = 0)", "smoothing (unconstrained)",
                  "constrained (optimized)"):  # fmt: skip
        before = _canvas_pixels(page)
        box = _checkbox(page, label)
        box.click()

        def changed(before=before) -> bool:
            return int((np.abs(before - _canvas_pixels(page)).sum(axis=2) > 30).sum()) >= 40

        _until(changed, 30, f"hiding the {label} to change the canvas")
        box.click()
        _until(lambda changed=changed: not changed(), 30, f"showing the {label} again")  # the picture as before
    _open_folder(page, "Show")
    # 3. The shown values again: nothing runs, no History row.
    history = f"{studio[0].base}/api/recordings/{SAMPLE}/history"
    rows = len(_get(history))
    page.click("#optimize-button")
    page.wait_for_function("document.getElementById('status').textContent.includes('already optimized')")
    assert len(_get(history)) == rows
    # 6. lambda as a number on both faces.
    assert page.locator("[data-key=lambda]").input_value() == "1e-5"
    assert _frame(page).get_by_text("lambda = 1e-5", exact=False).count() >= 1
    # 1. The time law on the page, its limit ratios, and a question before a download over a limit.
    law_shown = "document.querySelector('#limits p')?.textContent.startsWith('{}')"
    page.select_option("#export-law", "demonstration")
    page.wait_for_function(law_shown.format("demonstration"), timeout=60_000)
    over = page.locator("#limits td.over").count() > 0
    if over:  # the demonstration's own timing exceeds a limit: asked first, then the scaled law in one click
        page.click("#download-button")
        page.locator("#over-limits").wait_for(timeout=60_000)
        with page.expect_download(timeout=120_000) as download:
            page.click("#download-scaled")
        assert "scaled" in download.value.suggested_filename
    else:
        with page.expect_download(timeout=120_000) as download:
            page.click("#download-button")
        assert "demonstration" in download.value.suggested_filename
    page.select_option("#export-law", "scaled")
    page.wait_for_function(law_shown.format("scaled"), timeout=60_000)
    assert page.locator("#limits td.over").count() == 0  # the scaled law keeps every limit
    page.select_option("#export-law", next(s for s in specs(ExportConfig) if s.name == "time_law").default)
    # 4. One click, one download from the panel, named by the panel's time law (the declared default).
    _open_folder(page, "Export")
    with page.expect_download(timeout=120_000) as download:
        _press(page, "Download")
    law = next(s for s in specs(ExportConfig) if s.name == "time_law").default
    assert download.value.suggested_filename.startswith(SAMPLE) and f"_{law}_" in download.value.suggested_filename
    _open_folder(page, "Export")
    # 7. Placeholders, not values.
    assert page.locator("#upload-form input[name=name]").input_value() == ""
    assert page.locator("#upload-form input[name=name]").get_attribute("placeholder")
