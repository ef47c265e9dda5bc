"""The studio's borders: other pages, bad files and bursts of requests change, lose or stall nothing."""

from __future__ import annotations

import errno
import logging
import stat
import threading

import numpy as np
import pytest
from fastapi.testclient import TestClient
from support import RECORDINGS, plain_demo

import app.recordings as recordings_module
from app.api import create_app
from app.errors import BusyError
from app.recordings import NotFoundError
from app.security import OriginPolicy
from app.splines import OptimizationConfig
from app.studio import CALIBRATION_FILE, Studio

SAMPLE = RECORDINGS / "obstacle_course_synthetic.csv"
CALIBRATION = RECORDINGS / "mvc_calibration_synthetic_semg.csv"
PORT = 8000
OWN = f"http://127.0.0.1:{PORT}"


@pytest.fixture
def folders(tmp_path):
    samples = tmp_path / "samples"
    samples.mkdir()
    for name in ("obstacle_course_synthetic.csv", "obstacle_course_synthetic_semg.csv"):
        (samples / name).write_bytes((RECORDINGS / name).read_bytes())
    return tmp_path / "user", samples


@pytest.fixture
def studio(folders):
    return Studio.open(*folders)


@pytest.fixture
def client(studio):
    policy = OriginPolicy.for_server("127.0.0.1", (PORT, 8080))
    return TestClient(create_app(studio, policy=policy), base_url=OWN)


def _upload(client, text: str | None = None, **headers):
    files = {"file": ("demo.csv", text or plain_demo(), "text/csv")}
    return client.post("/api/recordings", files=files, headers=headers)


def _hold_optimizations(studio: Studio, monkeypatch) -> tuple[threading.Event, threading.Event]:
    """Make the studio's optimizations wait: (started, release) events."""
    started, release = threading.Event(), threading.Event()
    optimize = studio.optimizer.optimize

    def held(*args, **kwargs):
        started.set()
        assert release.wait(30), "the test never released the optimization"
        return optimize(*args, **kwargs)

    monkeypatch.setattr(studio.optimizer, "optimize", held)
    return started, release


# 1. Other web pages get nothing ------------------------------------------------------------------


@pytest.mark.parametrize("host", ["evil.example", "evil.example:8000", "127.0.0.1:9999", "127.0.0.1.evil.example"])
def test_a_foreign_host_is_refused_for_reads_and_writes(client, host):
    """DNS rebinding: any Host that is not the studio's own address gets 421, reads included."""
    for method, path in (("get", "/api/recordings"), ("get", "/"), ("delete", "/api/recordings/x")):
        response = getattr(client, method)(path, headers={"Host": host})
        assert response.status_code == 421, (method, path, host)
    assert _upload(client, Host=host).status_code == 421


@pytest.mark.parametrize("host", ["127.0.0.1:8000", "localhost:8000", "[::1]:8000", "localhost"])
def test_the_studios_own_names_are_served(client, host):
    """127.0.0.1, localhost and [::1] on the studio's port are its own address."""
    assert client.get("/api/health", headers={"Host": host}).status_code == 200


@pytest.mark.parametrize("origin", ["http://evil.example", "http://127.0.0.1:9999", "null", "http://localhost"])
def test_state_changes_from_a_foreign_origin_are_403(client, studio, origin):
    """Simple requests a form could send (multipart upload, calibration, optimize without a body, delete): 403."""
    entry = _upload(client).json()
    before = sorted(p.name for p in studio.store.root.iterdir())
    headers = {"Origin": origin}
    assert _upload(client, **headers).status_code == 403
    calibration = {"file": ("cal.csv", CALIBRATION.read_bytes(), "text/csv")}
    assert client.post("/api/calibration", files=calibration, headers=headers).status_code == 403
    assert client.post(f"/api/recordings/{entry['id']}/optimize", headers=headers).status_code == 403
    assert client.delete(f"/api/recordings/{entry['id']}", headers=headers).status_code == 403
    assert sorted(p.name for p in studio.store.root.iterdir()) == before
    assert studio.history(entry["id"]) == []


def test_the_studios_own_pages_may_change_state(client):
    """The page's own origin, and clients that send no Origin (curl, scripts), are accepted."""
    assert _upload(client, Origin=OWN).status_code == 200
    assert _upload(client, Origin="http://localhost:8080").status_code == 200  # the scene's own page
    assert _upload(client).status_code == 200


def test_policy_parses_hosts_and_origins_strictly():
    """Look-alike names, other ports, paths and schemes are not the studio."""
    policy = OriginPolicy.for_server("127.0.0.1", (8000,))
    assert policy.host_allowed("127.0.0.1:8000") and policy.host_allowed("LOCALHOST:8000")
    assert not policy.host_allowed("127.0.0.1:80") and not policy.host_allowed("") and not policy.host_allowed(None)
    assert not policy.host_allowed("localhost.evil:8000") and not policy.host_allowed("127.0.0.1:8000x")
    assert policy.origin_allowed(None) and policy.origin_allowed("http://127.0.0.1:8000")
    assert not policy.origin_allowed("http://127.0.0.1:8000/path") and not policy.origin_allowed("ws://x:8000")
    named = OriginPolicy.for_server("studio.lab", (8000,))
    assert named.host_allowed("studio.lab:8000") and named.origin_allowed("http://studio.lab:8000")


# 2. Only recordings can be deleted ---------------------------------------------------------------


def test_only_listed_recordings_can_be_deleted_and_exactly_their_files(client, studio):
    """Auxiliary files are not ids, samples are read-only, a delete removes the three files of one recording."""
    samples = studio.store.samples
    sample_files = {p.name: p.read_bytes() for p in samples.iterdir()}
    assert client.delete("/api/recordings/obstacle_course_synthetic_semg").status_code == 404
    response = client.delete("/api/recordings/obstacle_course_synthetic")
    assert response.status_code == 403 and "sample" in response.json()["detail"]
    assert {p.name: p.read_bytes() for p in samples.iterdir()} == sample_files
    semg = "t,ch1\n" + "".join(f"{k / 1000},{np.sin(k)}\n" for k in range(25000))
    keep = _upload(client).json()
    files = {"file": ("d.csv", plain_demo(), "text/csv"), "semg": ("s.csv", semg, "text/csv")}
    doomed = client.post("/api/recordings", files=files).json()
    assert client.post(f"/api/recordings/{doomed['id']}/optimize", json={"constraint": "ball"}).status_code == 200
    root = studio.store.root
    before = {p.name for p in root.iterdir()}
    assert {f"{doomed['id']}{s}" for s in (".csv", "_semg.csv", ".meta.json")} <= before
    assert client.delete(f"/api/recordings/{doomed['id']}").status_code == 200
    assert before - {p.name for p in root.iterdir()} == {
        f"{doomed['id']}{s}" for s in (".csv", "_semg.csv", ".meta.json")
    }
    for path in ("", "/report.json", "/trajectory.csv", "/history"):
        status = client.get(f"/api/recordings/{doomed['id']}{path}").status_code
        assert status == 404 or (path == "/history" and status == 200), path
    assert client.get(f"/api/recordings/{doomed['id']}/history").json() == []
    assert keep["id"] in {e["id"] for e in client.get("/api/recordings").json()}


def test_an_optimization_finishing_after_the_delete_does_not_bring_results_back(studio, monkeypatch):
    """The delete wins: the late result is dropped and the caller is told the recording is gone."""
    entry = studio.add_recording(plain_demo())
    started, release = _hold_optimizations(studio, monkeypatch)
    outcome = {}

    def run():
        try:
            studio.optimize(entry.id, OptimizationConfig(constraint="ball"))
            outcome["error"] = None
        except NotFoundError as error:
            outcome["error"] = error

    worker = threading.Thread(target=run)
    worker.start()
    assert started.wait(30)
    studio.delete_recording(entry.id)
    release.set()
    worker.join(30)
    assert isinstance(outcome["error"], NotFoundError)
    with pytest.raises(NotFoundError):
        studio.result(entry.id)


# 3. Nothing a user set is lost on restart --------------------------------------------------------


def test_an_uploaded_calibration_survives_a_restart_and_recordings_are_private(client, folders):
    """The calibration is written atomically to the user's folder and is the one in use after a restart."""
    body = client.post("/api/calibration", files={"file": ("c.csv", CALIBRATION.read_bytes(), "text/csv")}).json()
    entry = _upload(client).json()
    restarted = Studio.open(*folders)
    assert restarted.calibration is not None and restarted.calibration.e_max == pytest.approx(body["e_max"], rel=1e-12)
    assert restarted.calibration_body()["windows"] == body["windows"]
    root = folders[0]
    for name in (CALIBRATION_FILE, f"{entry['id']}.csv", f"{entry['id']}.meta.json"):
        mode = stat.S_IMODE((root / name).stat().st_mode)
        assert mode == 0o600, (name, oct(mode))


def test_shared_files_flag_makes_recordings_readable_by_others(folders):
    """Without the private default, the umask decides (group/other readable under the usual 022)."""
    studio = Studio.open(*folders, private=False)
    entry = studio.add_recording(plain_demo())
    mode = stat.S_IMODE((folders[0] / f"{entry.id}.csv").stat().st_mode)
    assert mode & 0o044


# 4. Each caller gets its own result --------------------------------------------------------------


def test_each_optimization_has_an_identity_and_its_own_exports(client):
    """Two optimizations with different tolerances: each result_id fetches its own report and CSV."""
    entry = _upload(client).json()
    url = f"/api/recordings/{entry['id']}"
    loose = client.post(f"{url}/optimize", json={"rho_max": 0.05, "constraint": "ball"}).json()
    tight = client.post(f"{url}/optimize", json={"rho_max": 0.006, "constraint": "ball"}).json()
    assert loose["result_id"] != tight["result_id"]
    for report in (loose, tight):
        fetched = client.get(f"{url}/report.json", params={"result": report["result_id"]}).json()
        assert fetched["rho_max"] == report["rho_max"] and fetched["control_points"] == report["control_points"]
        csv = client.get(f"{url}/trajectory.csv", params={"result": report["result_id"], "rate": 10})
        assert csv.headers["X-Result-Id"] == report["result_id"]
    assert client.get(f"{url}/report.json").json()["result_id"] == tight["result_id"]  # latest = last to finish
    history = client.get(f"{url}/history").json()
    assert [h["result_id"] for h in history] == [loose["result_id"], tight["result_id"]]
    assert client.get(f"{url}/report.json", params={"result": "nope"}).status_code == 404


# 5. One request never stalls the others ----------------------------------------------------------


def test_a_full_pool_answers_503_with_retry_after(folders, monkeypatch):
    """With every slot and place in the queue taken, the next optimization is refused at once."""
    studio = Studio(recordings_module.RecordingStore(*folders), max_running=1, max_waiting=0)
    entry = studio.add_recording(plain_demo())
    started, release = _hold_optimizations(studio, monkeypatch)
    worker = threading.Thread(target=studio.optimize, args=(entry.id, OptimizationConfig(constraint="ball")))
    worker.start()
    try:
        assert started.wait(30)
        with pytest.raises(BusyError):
            studio.optimize(entry.id, OptimizationConfig(constraint="ball"))
        response = TestClient(create_app(studio)).post(f"/api/recordings/{entry.id}/optimize")
        assert response.status_code == 503 and int(response.headers["Retry-After"]) >= 1
    finally:
        release.set()
        worker.join(30)
    assert len(studio.history(entry.id)) == 1


# 6. Limits that cannot be bypassed ---------------------------------------------------------------


def test_a_chunked_body_without_content_length_is_cut_at_the_limit(client, studio):
    """A streamed body (no Content-Length) over 64 MiB is refused with 413 and nothing is stored."""
    chunk = b"0" * (1 << 20)

    def body():
        yield b'--b\r\nContent-Disposition: form-data; name="file"; filename="x.csv"\r\n\r\nt,x,y,z\n'
        for _ in range(70):
            yield chunk

    response = client.post(
        "/api/recordings", content=body(), headers={"Content-Type": "multipart/form-data; boundary=b"}
    )
    assert response.status_code == 413 and "64 MB" in response.json()["detail"]
    assert not any(p.suffix == ".csv" for p in studio.store.root.iterdir())


def test_an_export_over_the_row_bound_is_refused_before_allocation(client):
    """Five samples spanning 10^6 s at 2 kHz would be 2e9 rows: 422 naming a rate that fits."""
    text = "t,x,y,z,stiffness\n" + "".join(f"{k * 250000.0},{0.4 + 0.01 * k},0,0.3,0.5\n" for k in range(5))
    entry = _upload(client, text).json()
    assert client.post(f"/api/recordings/{entry['id']}/optimize", json={"constraint": "ball"}).status_code == 200
    response = client.get(f"/api/recordings/{entry['id']}/trajectory.csv", params={"rate": 2000})
    assert response.status_code == 422 and "choose a rate" in response.json()["detail"]


# 7. One bad file, one bad value, never breaks the rest -------------------------------------------


def test_a_damaged_file_in_the_folder_is_skipped_and_the_rest_listed(client, studio, caplog):
    """Non-UTF-8 demonstrations and malformed metadata are skipped or ignored with a warning in the log."""
    good = _upload(client).json()
    root = studio.store.root
    (root / "broken.csv").write_bytes(b"\xff\xfe\x00garbage")
    (root / "strange.csv").write_text(plain_demo())
    (root / "strange.meta.json").write_text("{not json")
    (root / "listy.csv").write_text(plain_demo())
    (root / "listy.meta.json").write_text("[1, 2]")
    with caplog.at_level(logging.WARNING):
        response = client.get("/api/recordings")
    assert response.status_code == 200
    ids = {e["id"] for e in response.json()}
    assert {good["id"], "strange", "listy", "obstacle_course_synthetic"} <= ids and "broken" not in ids
    assert "broken" in caplog.text and "strange" in caplog.text


def test_listing_reads_metadata_and_parses_no_demonstration(folders, monkeypatch):
    """After a restart, listing recordings saved by the studio parses none of them."""
    studio = Studio.open(*folders)
    for k in range(3):
        studio.add_recording(plain_demo(), f"take {k}")
    restarted = recordings_module.RecordingStore(folders[0])
    calls = []
    monkeypatch.setattr(recordings_module, "parse_demonstration_csv", lambda text: calls.append(1))
    entries = restarted.list()
    assert len(entries) == 3 and calls == []
    assert {e.n_samples for e in entries} == {200}


@pytest.mark.parametrize(("code", "status"), [(errno.EROFS, 503), (errno.ENOSPC, 507), (errno.EACCES, 503)])
def test_an_unwritable_or_full_folder_gives_a_clear_error(client, monkeypatch, code, status):
    """Saving into a read-only or full folder answers 503 / 507 with detail, and nothing is half-written."""

    def fail(path, text, mode=None):
        raise OSError(code, "simulated", str(path))

    monkeypatch.setattr(recordings_module, "atomic_write_text", fail)
    response = _upload(client)
    assert response.status_code == status and "cannot save the recording" in response.json()["detail"]
    assert client.get("/api/health").status_code == 200


def test_the_studio_starts_on_a_folder_it_cannot_create(tmp_path):
    """A recordings path that cannot be a folder still starts the studio; listing shows the samples."""
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    studio = Studio.open(blocker / "recordings", RECORDINGS)
    assert "obstacle_course_synthetic" in {e.id for e in studio.store.list()}


# 8. The remaining 500s ---------------------------------------------------------------------------


def test_a_huge_csv_field_is_a_clear_422(client):
    """A cell of 200,000 characters is refused with the cell limit in the message."""
    text = "t,x,y,z,stiffness\n" + "1" * 200_000 + ",0,0,0,0\n"
    response = _upload(client, text)
    assert response.status_code == 422 and "characters" in response.json()["detail"]


def test_cr_only_line_endings_are_read(client):
    """Old Mac line endings (CR only) parse to the same demonstration as LF."""
    text = plain_demo(50)
    lf = _upload(client, text).json()
    cr = _upload(client, text.replace("\n", "\r")).json()
    assert cr["n_samples"] == lf["n_samples"] == 50 and cr["duration_s"] == lf["duration_s"]


def test_huge_quaternion_entries_are_normalized_not_500(client):
    """Quaternion columns of 1e300 are a valid direction: normalized without overflow."""
    t = np.linspace(0, 5, 40)
    rows = "".join(f"{a},{0.4 + 0.01 * a},0,0.3,1e300,0,0,1e300,0.5\n" for a in t)
    entry = _upload(client, "t,x,y,z,qw,qx,qy,qz,stiffness\n" + rows).json()
    assert entry["has_orientation"]
    report = client.post(f"/api/recordings/{entry['id']}/optimize", json={"constraint": "ball"})
    assert report.status_code == 200
    reference = np.array(report.json()["orientation"]["reference_quaternion_wxyz"])
    np.testing.assert_allclose(np.abs(reference), [2**-0.5, 0, 0, 2**-0.5], atol=1e-9)


def test_coordinates_in_the_wrong_unit_are_explained(client):
    """x = 1e300 (or millimetres) is refused with the unit, not a solver failure."""
    text = "t,x,y,z,stiffness\n" + "".join(f"{k},{1e300 if k == 2 else 0.4},0,0.3,0.5\n" for k in range(10))
    response = _upload(client, text)
    assert response.status_code == 422 and "positions are in metres" in response.json()["detail"]


def test_malformed_json_is_named_as_such(client):
    """A body that is not JSON says so, instead of a parser's location code."""
    entry = _upload(client).json()
    response = client.post(
        f"/api/recordings/{entry['id']}/optimize", content=b"{not json", headers={"Content-Type": "application/json"}
    )
    assert response.status_code == 422 and "not valid JSON" in response.json()["detail"]
