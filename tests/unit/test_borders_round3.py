"""The studio's borders, third round: no request can make it allocate without bound, reads that cost
are the studio's own, and neither server can be framed by another site."""

from __future__ import annotations

import contextlib
import resource

import numpy as np
import pytest
from fastapi.testclient import TestClient
from support import own_client

import app.robot.placed_path as placed_path_module
from app.api import create_app
from app.cli import main
from app.errors import InvalidParameterError
from app.io import parse_calibration_json
from app.robot import PANDA_LIMITS
from app.robot.timing import MAX_TABLE_ROWS, MAX_TIMED_SECONDS, time_optimal_law
from app.security import OriginPolicy
from app.semg import EmgChainConfig
from app.studio import Studio

PORT, SCENE_PORT = 8000, 8080
OWN = f"http://127.0.0.1:{PORT}"
SCENE = f"http://127.0.0.1:{SCENE_PORT}"
BUDGET = 2 * 2**30  # address space a refused request may add to the test process (the killer asked 22.5 GiB)


def _plain_demo(n: int = 200, span_s: float = 20.0) -> str:
    t = np.linspace(0, span_s, n)
    rows = "".join(f"{a:.6f},{0.4 + 0.1 * np.sin(a / 3):.6f},{0.05 * np.cos(a / 4):.6f},0.3,0.5\n" for a in t)
    return "t,x,y,z,stiffness\n" + rows


def _address_space() -> int:
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    raise RuntimeError("no VmSize in /proc/self/status")


@contextlib.contextmanager
def _memory_budget(extra: int = BUDGET):
    """Cap this process's address space at its current size + extra: an unbounded allocation fails
    with MemoryError instead of taking the machine down (what the unfixed studio did)."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    resource.setrlimit(resource.RLIMIT_AS, (_address_space() + extra, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


@pytest.fixture
def studio(tmp_path):
    return Studio.open(tmp_path / "user")


@pytest.fixture
def client(studio):
    return own_client(studio)


@pytest.fixture
def optimized(client) -> tuple[str, str]:
    """(recording id, result id) of a small optimized demonstration."""
    entry = client.post("/api/recordings", files={"file": ("demo.csv", _plain_demo(), "text/csv")}).json()
    report = client.post(f"/api/recordings/{entry['id']}/optimize", json={"constraint": "ball"}).json()
    return entry["id"], report["result_id"]


@pytest.fixture
def no_ik(monkeypatch):
    """Call it to fail the test if an export then reaches the inverse kinematics (a refusal comes before)."""

    def refuse(*args, **kwargs):
        raise AssertionError("the export ran the inverse kinematics before refusing its size")

    return lambda: monkeypatch.setattr(placed_path_module, "follow_path", refuse)


def _refused_422(response, *needles: str) -> str:
    assert response.status_code == 422, response.text[:300]
    detail = response.json()["detail"]
    for needle in needles:
        assert needle in detail, detail
    assert "--" not in detail, f"an HTTP message names a command-line flag: {detail}"
    return detail


# 1. Every size is checked from the parameters before anything is allocated ------------------------


@pytest.mark.parametrize("suffix", ["csv", "mcap"])
@pytest.mark.parametrize("speed", ["1e-6", "1e-300", "5e-324"])
def test_a_crawling_constant_speed_export_is_refused_before_any_work(client, optimized, no_ik, suffix, speed):
    """GET trajectory.csv/.mcap?time_law=constant-speed&speed=1e-6 (the 22.5 GiB request), 1e-300 or the
    smallest float: 422 naming the duration bound and a speed that fits, within 2 GiB, before the IK."""
    rid, result = optimized
    query = {"result": result, "time_law": "constant-speed", "speed": speed}
    no_ik()
    with _memory_budget():
        response = client.get(f"/api/recordings/{rid}/trajectory.{suffix}", params=query)
    detail = _refused_422(response, "constant-speed", f"{MAX_TIMED_SECONDS:g} s", "choose a speed >=")
    assert "Maximum allowed size" not in detail


def test_the_speed_the_refusal_names_is_exported(client, optimized):
    """Above the speed the message names, the same export is made (the bound is the only obstacle)."""
    rid, result = optimized
    query = {"result": result, "time_law": "constant-speed", "speed": 1e-6}
    with _memory_budget():
        detail = client.get(f"/api/recordings/{rid}/trajectory.csv", params=query).json()["detail"]
    fitting = float(detail.rsplit(">= ", 1)[1].split()[0])
    ok = client.get(f"/api/recordings/{rid}/trajectory.csv", params=query | {"speed": 4 * fitting})
    assert ok.status_code == 200 and ok.headers["X-Time-Law"] == "constant-speed"
    assert float(ok.text.rsplit("\n", 2)[-2].split(",")[0]) <= MAX_TIMED_SECONDS


def test_optimize_and_report_with_a_crawling_speed_are_422(client, optimized, no_ik):
    """optimize {"time_law": "constant-speed", "speed": 1e-6} and that result's report.json: 422, same message."""
    rid, _ = optimized
    body = {"constraint": "ball", "time_law": "constant-speed", "speed": 1e-6}
    no_ik()
    with _memory_budget():
        response = client.post(f"/api/recordings/{rid}/optimize", json=body)
    _refused_422(response, "constant-speed", "choose a speed >=")
    newest = client.get(f"/api/recordings/{rid}/history").json()[-1]["result_id"]
    with _memory_budget():
        report = client.get(f"/api/recordings/{rid}/report.json", params={"result": newest})
    _refused_422(report, "constant-speed", "choose a speed >=")


def test_the_cli_export_with_a_crawling_speed_is_one_line_and_writes_nothing(tmp_path, capsys):
    """python -m app optimize --time-law constant-speed --speed 1e-6 --out: non-zero, one line, no file."""
    demo = tmp_path / "demo.csv"
    demo.write_text(_plain_demo())
    out = tmp_path / "traj.csv"
    argv = ["optimize", str(demo), "--constraint", "ball", "--out", str(out)]
    with _memory_budget():
        status = main([*argv, "--time-law", "constant-speed", "--speed", "1e-6"])
    error = capsys.readouterr().err.strip().splitlines()
    assert status != 0 and not out.exists()
    assert len(error) == 1 and "choose a speed >=" in error[0], error


@pytest.mark.parametrize(("time_law", "rate"), [("demonstration", 2000), ("scaled", 10)])
def test_too_many_rows_are_refused_before_the_ik(client, no_ik, time_law, rate):
    """Five samples over 10^6 s at 2000 Hz (or scaled, at 10 Hz): 422 naming a rate that fits, without IK."""
    text = "t,x,y,z,stiffness\n" + "".join(f"{k * 250000.0},{0.4 + 0.01 * k},0,0.3,0.5\n" for k in range(5))
    rid = client.post("/api/recordings", files={"file": ("long.csv", text, "text/csv")}).json()["id"]
    result = client.post(f"/api/recordings/{rid}/optimize", json={"constraint": "ball"})
    assert result.status_code == 200, result.text  # the demonstration's own samples: 5 rows
    query = {"rate": rate, "time_law": time_law}
    no_ik()
    with _memory_budget():
        response = client.get(f"/api/recordings/{rid}/trajectory.csv", params=query)
    _refused_422(response, "rows", "5000000", "choose a rate <=")


def test_a_time_optimal_law_over_the_duration_bound_is_refused_before_its_table():
    """A 3 km straight path (about 3,300 s at the Panda's speed): refused on TOPP-RA's profile."""
    u = np.linspace(0.0, 1.0, 2001)
    line = np.c_[3000.0 * u, np.zeros_like(u), np.zeros_like(u)]
    with _memory_budget(), pytest.raises(InvalidParameterError, match="more than the 2500 s"):
        time_optimal_law(u, np.zeros((len(u), 0)), line, PANDA_LIMITS)


def test_a_long_time_optimal_law_has_a_bounded_table():
    """A 2 km path (about 2,200 s, within the bound): its table holds at most MAX_TABLE_ROWS samples."""
    u = np.linspace(0.0, 1.0, 2001)
    line = np.c_[2000.0 * u, np.zeros_like(u), np.zeros_like(u)]
    law = time_optimal_law(u, np.zeros((len(u), 0)), line, PANDA_LIMITS)
    assert 2000.0 < law.duration <= MAX_TIMED_SECONDS
    assert len(law.table.x) <= MAX_TABLE_ROWS + 100
    ends = law.evaluate(np.array([0.0, law.duration]))[0]
    np.testing.assert_allclose(ends, [0.0, 1.0], atol=1e-9)


def test_an_upload_with_astronomical_times_is_refused_at_upload(client, studio):
    """t up to 2e302 s (the optimize would overflow duration^3): 422 at upload naming t and its range."""
    text = "t,x,y,z,stiffness\n" + "".join(f"{k * 0.5e302:.17g},{0.4 + 0.01 * k},0,0.3,0.5\n" for k in range(5))
    response = client.post("/api/recordings", files={"file": ("far.csv", text, "text/csv")})
    _refused_422(response, "t = 5e+301 s", "1e+10 s")
    assert studio.store.list() == []


def _noise(n: int = 3000, channels: int = 2) -> np.ndarray:
    return np.random.default_rng(0).normal(size=(n, channels))


def test_a_calibration_with_an_absurd_rate_is_refused_before_allocating(client):
    """rate=1e308 for a file without t (its RMS window would be 2e307 samples): 422 naming the valid range."""
    text = "ch1,ch2\n" + "".join(f"{a:.4f},{b:.4f}\n" for a, b in _noise())
    with _memory_budget():
        response = client.post("/api/calibration", files={"file": ("mvc.csv", text)}, data={"rate": "1e308"})
    _refused_422(response, "rate", "(0, 100000] Hz", "1e+308")


def test_a_calibration_with_picosecond_steps_is_refused_before_allocating(client):
    """t steps of 1e-12 s (a 1e12 Hz rate: an RMS window of 11.6 TiB over 8 channels): 422 naming the steps."""
    text = "t,ch1,ch2\n" + "".join(f"{k * 1e-12:.6g},{a:.4f},{b:.4f}\n" for k, (a, b) in enumerate(_noise()))
    with _memory_budget():
        response = client.post("/api/calibration", files={"file": ("mvc.csv", text)})
    _refused_422(response, "1e-12 s apart", "100000 Hz", "is the t column in seconds")


def test_the_semg_chain_and_a_calibration_file_refuse_rates_above_the_bound():
    """EmgChainConfig(rate_hz=1e12) and a calibration JSON with rate_hz 1e308: refused with the valid range."""
    with _memory_budget(), pytest.raises(InvalidParameterError, match=r"\(0, 100000\] Hz"):
        EmgChainConfig(rate_hz=1e12)
    body = '{"e_max": 1.0, "channels": 8, "rate_hz": 1e308, "windows": []}'
    with pytest.raises(InvalidParameterError, match="at most 100000 Hz"):
        parse_calibration_json(body)


# 2. Reads that cost are the studio's own (Fetch Metadata) ------------------------------------------

REFUSED = [
    {"Sec-Fetch-Site": "cross-site"},  # an <img> or <script> on any site: no Origin
    {"Sec-Fetch-Site": "cross-site", "Origin": "http://evil.example"},
    {"Sec-Fetch-Site": "same-site"},  # any other server on 127.0.0.1 is the same site
    {"Sec-Fetch-Site": "same-site", "Origin": "http://127.0.0.1:9999"},
    {"Sec-Fetch-Site": "same-origin", "Origin": "null"},
    {"Sec-Fetch-Site": "something-new"},
]
ACCEPTED = [
    {},  # curl, scripts
    {"Sec-Fetch-Site": "same-origin", "Sec-Fetch-Mode": "cors", "Sec-Fetch-Dest": "empty"},  # the page's fetch
    {"Sec-Fetch-Site": "same-origin", "Sec-Fetch-Mode": "navigate", "Sec-Fetch-Dest": "document"},  # a link
    {"Sec-Fetch-Site": "none", "Sec-Fetch-Mode": "navigate"},  # typed in the address bar
    {"Sec-Fetch-Site": "same-site", "Origin": SCENE},  # the scene's page, on the studio's other port
    {"Sec-Fetch-Site": "cross-site", "Origin": f"http://localhost:{PORT}"},  # the page under its other name
]
EXPORTS = ["trajectory.csv?rate=50", "trajectory.mcap?rate=50", "report.json"]


@pytest.mark.parametrize("headers", REFUSED)
@pytest.mark.parametrize("export", EXPORTS)
def test_a_costly_read_from_another_site_is_403_before_any_work(
    client, studio, optimized, monkeypatch, export, headers
):
    """An export or report asked by another site (or another server on this host): 403, nothing computed."""
    rid, result = optimized
    asked = []
    monkeypatch.setattr(studio, "result", lambda *a, **k: asked.append(a) or pytest.fail("work was done"))
    separator = "&" if "?" in export else "?"
    response = client.get(f"/api/recordings/{rid}/{export}{separator}result={result}", headers=headers)
    assert response.status_code == 403, (export, headers, response.text[:200])
    detail = response.json()["detail"]
    assert "curl" in detail and "--" not in detail
    assert asked == []


@pytest.mark.parametrize("headers", ACCEPTED)
@pytest.mark.parametrize("export", EXPORTS)
def test_the_studios_own_reads_and_scripts_still_get_the_exports(client, optimized, export, headers):
    """The page's same-origin fetches and links, the address bar, curl, and the scene's page: 200."""
    rid, result = optimized
    separator = "&" if "?" in export else "?"
    response = client.get(f"/api/recordings/{rid}/{export}{separator}result={result}", headers=headers)
    assert response.status_code == 200, (export, headers, response.text[:200])


@pytest.mark.parametrize("path", ["/api/recordings", "/api/config", "/api/selection", "/api/calibration"])
def test_every_api_read_from_another_site_is_403(client, path):
    """No page of another site has any use for the API (it could not read it): every /api/ GET is refused."""
    assert client.get(path, headers={"Sec-Fetch-Site": "cross-site"}).status_code == 403


def test_a_link_from_another_site_still_opens_the_page(client):
    """The page and its files are not the API: a cross-site navigation to / (a link in a wiki) opens it."""
    navigate = {"Sec-Fetch-Site": "cross-site", "Sec-Fetch-Mode": "navigate", "Sec-Fetch-Dest": "document"}
    assert client.get("/", headers=navigate).status_code == 200
    assert client.get("/static/studio.js", headers={"Sec-Fetch-Site": "same-origin"}).status_code == 200


def test_state_changes_use_the_same_policy(client):
    """One policy for writes and reads: a POST from another server on this host is refused, with or
    without an Origin; the studio's page and curl may upload."""
    files = {"file": ("demo.csv", _plain_demo(), "text/csv")}
    for headers in ({"Sec-Fetch-Site": "same-site"}, {"Origin": "http://127.0.0.1:9999"}):
        assert client.post("/api/recordings", files=files, headers=headers).status_code == 403
    for headers in ({}, {"Sec-Fetch-Site": "same-origin", "Origin": OWN}):
        assert client.post("/api/recordings", files=files, headers=headers).status_code == 200


def test_policy_request_allowed_and_page_origins():
    """The predicate itself, and the page origins the scene lets frame it (every name, not its own port)."""
    policy = OriginPolicy.for_server("127.0.0.1", (PORT, SCENE_PORT))
    for headers in REFUSED:
        assert not policy.request_allowed(headers.get("Sec-Fetch-Site"), headers.get("Origin")), headers
    for headers in ACCEPTED:
        assert policy.request_allowed(headers.get("Sec-Fetch-Site"), headers.get("Origin")), headers
    assert policy.page_origins(exclude_port=SCENE_PORT) == [f"http://127.0.0.1:{PORT}", f"http://localhost:{PORT}"]


# 3. Neither server can be framed by another site ----------------------------------------------------


def test_every_api_answer_forbids_framing_by_other_sites(client, studio):
    """The page, the API, a 404, a 421, a 403 and a 422: frame-ancestors 'self' and X-Frame-Options."""
    answers = [
        client.get("/"),
        client.get("/api/health"),
        client.get("/api/recordings/nope"),
        client.get("/api/health", headers={"Host": "evil.example"}),
        client.get("/api/recordings", headers={"Sec-Fetch-Site": "cross-site"}),
        client.get("/api/recordings/x/trajectory.csv", params={"rate": "nan"}),
        TestClient(create_app(studio)).get("/"),  # an app without a policy too
    ]
    assert [a.status_code for a in answers] == [200, 200, 404, 421, 403, 422, 200]
    for answer in answers:
        assert answer.headers["Content-Security-Policy"] == "frame-ancestors 'self'"
        assert answer.headers["X-Frame-Options"] == "SAMEORIGIN"


def test_the_page_still_embeds_the_scene_it_names():
    """The scene's frame-ancestors names the origin the page is served from (the page's own port)."""
    from app.viser_guard import frame_ancestors

    policy = OriginPolicy.for_server("127.0.0.1", (PORT, SCENE_PORT))
    sources = frame_ancestors(policy, SCENE_PORT).split()
    assert sources[0] == "frame-ancestors" and OWN in sources and SCENE not in sources
