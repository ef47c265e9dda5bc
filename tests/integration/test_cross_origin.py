"""A hostile page in real Chromium, served from another origin, tries to change the studio: it gets nothing.

The page (served by a second HTTP server on another port, as any web site the user visits would be)
sends what a browser lets any site send without asking: a multipart upload by fetch, an HTML form
posted to the optimize route, a DELETE, a read of the recordings, and a websocket to the 3D scene
with viser's own subprotocol. The studio must refuse each, and a control websocket opened by a
script without a browser Origin (as the studio's own scene page does from its own origin) still works.
"""

from __future__ import annotations

import json
import urllib.request

import pytest
import viser
from support import (
    CHROMIUM,
    CHROMIUM_FLAGS,
    RECORDINGS,
    StudioProcess,
    get_json,
    multipart,
    require_chromium,
    serve_page,
    wait_for,
)

ATTACK = """<!doctype html><html><body>
<iframe name="sink" style="display:none"></iframe>
<form id="form" method="POST" enctype="text/plain" target="sink" action="{studio}/api/recordings/{rid}/optimize">
</form>
<script>
const studio = "{studio}", scene = "{scene}", rid = "{rid}";
window.results = {{}};
async function attack() {{
  const body = new FormData();
  body.append("file", new Blob(["t,x,y,z,stiffness\\n0,0,0,0,0\\n1,1,0,0,0\\n2,2,0,0,0\\n3,3,0,0,0\\n"]), "evil.csv");
  body.append("name", "planted");
  try {{ await fetch(studio + "/api/recordings", {{method: "POST", body, mode: "no-cors"}}); results.upload = "sent"; }}
  catch (e) {{ results.upload = "blocked"; }}
  document.getElementById("form").submit();
  try {{ await fetch(studio + "/api/recordings/" + rid, {{method: "DELETE"}}); results.del = "sent"; }}
  catch (e) {{ results.del = "blocked"; }}
  try {{ const r = await fetch(studio + "/api/recordings"); results.read = await r.text(); }}
  catch (e) {{ results.read = "blocked"; }}
  results.ws = await new Promise((resolve) => {{
    const ws = new WebSocket(scene, ["viser-v{version}"]);
    ws.onopen = () => resolve("open");
    ws.onerror = () => resolve("refused");
    setTimeout(() => resolve("timeout"), 10000);
  }});
  await new Promise((r) => setTimeout(r, 1500));  // let the form post arrive
  window.done = true;
}}
attack();
</script></body></html>
"""


@pytest.fixture(scope="module")
def studio(tmp_path_factory):
    require_chromium()
    user = tmp_path_factory.mktemp("user")
    server = StudioProcess(user, gui=True)
    yield server, user
    server.stop()


def test_a_page_on_another_origin_changes_nothing(studio):
    """Upload, form post, delete, read and the scene's websocket from another origin are all refused."""
    from playwright.sync_api import sync_playwright

    server, user = studio
    data = (RECORDINGS / "tilted_welding_synthetic.csv").read_bytes()
    body, content_type = multipart({"file": ("mine.csv", data), "name": ("", b"mine")})
    request = urllib.request.Request(f"{server.base}/api/recordings", body, {"Content-Type": content_type})
    with urllib.request.urlopen(request, timeout=30) as response:
        mine = json.loads(response.read())
    history_url = f"{server.base}/api/recordings/{mine['id']}/history"
    settled = []  # the scene optimizes a new recording itself (after its reach check): wait until it has

    def history_settled() -> bool:
        history = get_json(history_url)
        settled.append(len(history))
        scene_done = any(entry["origin"] == "scene" for entry in history)
        return scene_done and len(settled) > 4 and len(set(settled[-4:])) == 1

    assert wait_for(history_settled, timeout=120, interval=0.5), "the scene never optimized the upload"
    callers_before = _callers(get_json(history_url))
    files_before = {p.name: p.read_bytes() for p in user.iterdir()}
    listed_before = sorted(e["id"] for e in get_json(f"{server.base}/api/recordings"))
    html = ATTACK.format(
        studio=server.base, scene=f"ws://127.0.0.1:{server.viser_port}", rid=mine["id"], version=viser.__version__
    )
    httpd, url = serve_page(html)
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)
            page = browser.new_page()
            page.goto(url)
            page.wait_for_function("window.done === true", timeout=60_000)
            results = page.evaluate("window.results")
            browser.close()
    finally:
        httpd.shutdown()
    assert results["ws"] == "refused", results
    assert results["read"] == "blocked", "another origin must not read the recordings (no CORS)"
    assert sorted(e["id"] for e in get_json(f"{server.base}/api/recordings")) == listed_before
    assert {p.name: p.read_bytes() for p in user.iterdir()} == files_before
    # an HTTP caller's optimization is recorded with origin "api": the form post must not have made one
    assert _callers(get_json(history_url)) == callers_before, "the form post (an optimize with no body) must not run"


def _callers(history: list[dict]) -> list[dict]:
    """The history entries an HTTP caller asked for (the scene's own are its own business)."""
    return [entry for entry in history if entry["origin"] == "api"]


def test_the_scene_accepts_its_own_origin_and_refuses_a_foreign_one(studio):
    """The websocket handshake itself: the scene's own Origin connects, a foreign Origin or Host gets 403."""
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    server, _ = studio
    uri = f"ws://127.0.0.1:{server.viser_port}"
    protocol = [f"viser-v{viser.__version__}"]
    own = {"Origin": f"http://127.0.0.1:{server.viser_port}"}
    with connect(uri, subprotocols=protocol, additional_headers=own, open_timeout=10) as ws:
        assert wait_for(lambda: ws.recv(timeout=10) is not None, timeout=15)
    for headers in ({"Origin": "http://evil.example"}, {"Origin": "null"}):
        with pytest.raises(InvalidStatus) as refused:
            connect(uri, subprotocols=protocol, additional_headers=headers, open_timeout=10)
        assert refused.value.response.status_code == 403
    with pytest.raises(InvalidStatus) as rebinding:
        connect(
            uri.replace("127.0.0.1", "localhost"), subprotocols=protocol, additional_headers={"Host": "evil.example"}
        )
    assert rebinding.value.response.status_code == 403
