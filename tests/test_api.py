"""The HTTP API against the real app: the whole flow, and each error status of the contract."""

import csv
import io
import shutil
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.api import MAX_UPLOAD_BYTES, create_app
from app.studio import Studio

ROOT = Path(__file__).resolve().parents[1]
RECORDINGS = ROOT / "recordings"


@pytest.fixture()
def client(tmp_path):
    return TestClient(create_app(Studio.open(tmp_path / "recordings"), viser_url="http://127.0.0.1:8080"))


def _upload(client, name="demo", path=RECORDINGS / "obstacle_course_synthetic.csv", semg=None):
    files = {"file": (path.name, path.read_bytes(), "text/csv")}
    if semg is not None:
        files["semg"] = (semg.name, semg.read_bytes(), "text/csv")
    return client.post("/api/recordings", files=files, data={"name": name})


def test_health_config_docs_and_page(client):
    """Health, config, OpenAPI docs and the page are served."""
    assert client.get("/api/health").json() == {"status": "ok"}
    assert client.get("/api/config").json()["viser_url"] == "http://127.0.0.1:8080"
    assert "/api/recordings/{recording_id}/optimize" in client.get("/openapi.json").json()["paths"]
    assert client.get("/docs").status_code == 200
    page = client.get("/")
    assert page.status_code == 200 and "Teaching studio" in page.text


def test_whole_flow_upload_calibrate_optimize_download(client, tmp_path):
    """Upload a demonstration with its sEMG, calibrate, optimize, download: the CSV stays in the tube."""
    calibration = client.post(
        "/api/calibration",
        files={"file": ("mvc.csv", (RECORDINGS / "mvc_calibration_synthetic_semg.csv").read_bytes(), "text/csv")},
    )
    assert calibration.status_code == 200
    body = calibration.json()
    assert len(body["windows"]) == 3 and body["channels"] == 8 and body["e_max"] > 0
    entry = _upload(client, "course", semg=RECORDINGS / "obstacle_course_synthetic_semg.csv").json()
    assert entry["n_samples"] == 6001 and entry["has_semg"] is True
    assert [e["id"] for e in client.get("/api/recordings").json()] == [entry["id"]]
    assert client.get(f"/api/recordings/{entry['id']}").json() == entry
    report = client.post(f"/api/recordings/{entry['id']}/optimize", json={"rho_min": 0.004, "constraint": "ball"})
    assert report.status_code == 200, report.text
    data = report.json()
    assert data["constraint"] == "ball" and data["feasible"] is True and data["max_violation_ratio"] <= 1 + 1e-6
    download = client.get(f"/api/recordings/{entry['id']}/trajectory.csv", params={"rate": 50})
    assert download.status_code == 200 and download.headers["content-type"].startswith("text/csv")
    rows = list(csv.reader(io.StringIO(download.text)))
    body = np.array(rows[1:], dtype=float)
    assert rows[0][:4] == ["t", "x", "y", "z"] and rows[0][-1] == "q7"
    np.testing.assert_allclose(np.diff(body[:, 0]), 0.02, atol=1e-9)
    assert client.delete(f"/api/recordings/{entry['id']}").status_code == 200
    assert client.get("/api/recordings").json() == []


@pytest.mark.parametrize("bad_id", ["nope", "..", "a..b", "x%2Fy", "%2e%2e"])
def test_unknown_or_malicious_ids_are_404(client, bad_id):
    """Unknown ids, and ids with '..' or separators, are 404 everywhere."""
    for method, path in (("get", ""), ("delete", ""), ("post", "/optimize"), ("get", "/trajectory.csv")):
        response = getattr(client, method)(f"/api/recordings/{bad_id}{path}")
        assert response.status_code == 404, (method, path, response.text)
        assert isinstance(response.json()["detail"], str)


def test_download_before_optimizing_is_404(client):
    """The trajectory of a recording that was never optimized is not found, with a hint."""
    entry = _upload(client).json()
    response = client.get(f"/api/recordings/{entry['id']}/trajectory.csv")
    assert response.status_code == 404 and "optimize" in response.json()["detail"]


def test_upload_too_large_is_413(client):
    """An upload over the limit is refused with 413 before it is stored."""
    big = b"t,x,y,z,stiffness\n" + b"0,0,0,0,0\n" * (MAX_UPLOAD_BYTES // 10 + 10)
    response = client.post("/api/recordings", files={"file": ("big.csv", big, "text/csv")})
    assert response.status_code == 413
    assert client.get("/api/recordings").json() == []


@pytest.mark.parametrize(
    ("payload", "message"),
    [
        ({"rho_min": 0.03}, "must not be larger than rho_max"),
        ({"rho_min": -1}, "rho_min must be in [1e-05, 1] m"),
        ({"lambda": 1e308}, "lambda must be in [0, 1000]"),
        ({"lambda": -1}, "lambda must be in [0, 1000]"),
        ({"constraint": "cube"}, "box, ball, cylinder"),
        ({"rho_min": "abc"}, "rho_min"),
        ({"unknown": 1}, "unknown"),
    ],
)
def test_invalid_parameters_are_422(client, payload, message):
    """Bad optimization parameters give 422 with a message saying what is valid."""
    entry = _upload(client).json()
    response = client.post(f"/api/recordings/{entry['id']}/optimize", json=payload)
    assert response.status_code == 422 and message in response.json()["detail"]


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"", "empty"),
        (b"\x00\x01\x02binary", "binary"),
        (b"\xff\xfe\xfa not utf8", "UTF-8"),
        (b"t;x;y\n0;1;2\n", "missing column"),
        (b"t,x,y,z,stiffness\n0,0,0,0,0\n", "at least 4 samples"),
        (b"t,x,y,z,stiffness\n0,0,0,0,0\n1,nan,0,0,0\n2,0,0,0,0\n3,0,0,0,0\n", "NaN"),
        (b"t,x,y,z,stiffness\n0,0,0,0,0\n0,1,0,0,0\n2,0,0,0,0\n3,0,0,0,0\n", "strictly increasing"),
    ],
)
def test_unreadable_demonstrations_are_422_and_not_stored(client, content, message):
    """Unreadable or incomplete demonstrations give 422 and nothing is stored."""
    response = client.post("/api/recordings", files={"file": ("bad.csv", content, "text/csv")})
    assert response.status_code == 422 and message in response.json()["detail"], response.text
    assert client.get("/api/recordings").json() == []


def test_bad_calibration_files_are_422(client):
    """A flat or empty sEMG recording cannot calibrate: 422 with the reason."""
    flat = "t,ch1,ch2\n" + "".join(f"{k / 1000},1,1\n" for k in range(3000))
    response = client.post("/api/calibration", files={"file": ("flat.csv", flat.encode(), "text/csv")})
    assert response.status_code == 422 and "flat" in response.json()["detail"]
    assert client.get("/api/calibration").status_code == 404


def test_bad_rate_is_422(client):
    """A rate outside (0, 2000] Hz is refused."""
    entry = _upload(client).json()
    client.post(f"/api/recordings/{entry['id']}/optimize", json={})
    for rate in (0, -5, 5000, "fast"):
        response = client.get(f"/api/recordings/{entry['id']}/trajectory.csv", params={"rate": rate})
        assert response.status_code == 422


def test_recordings_persist_across_restarts(tmp_path):
    """A recording uploaded to one app is listed by a new app on the same folder."""
    folder = tmp_path / "recordings"
    first = TestClient(create_app(Studio.open(folder)))
    entry = _upload(first, "kept").json()
    second = TestClient(create_app(Studio.open(folder)))
    assert [e["id"] for e in second.get("/api/recordings").json()] == [entry["id"]]
    assert second.get(f"/api/recordings/{entry['id']}").json()["name"] == "kept"


def test_shipped_samples_are_listed_as_recordings(tmp_path):
    """Bundled samples appear as read-only recordings; their sEMG and truth files do not."""
    samples = tmp_path / "samples"
    samples.mkdir()
    for name in (
        "obstacle_course_synthetic.csv",
        "obstacle_course_synthetic_semg.csv",
        "obstacle_course_synthetic_semg_truth.csv",
        "tilted_welding_synthetic.csv",
        "mvc_calibration_synthetic_semg.csv",
    ):
        shutil.copy(RECORDINGS / name, samples / name)
    client = TestClient(create_app(Studio.open(tmp_path / "user", samples)))
    entries = client.get("/api/recordings").json()
    assert [e["id"] for e in entries] == ["obstacle_course_synthetic", "tilted_welding_synthetic"]
    assert all(e["sample"] for e in entries)


def test_plain_demonstration_is_accepted_with_a_uniform_stiffness(client):
    """A t,x,y,z upload is stored; optimizing it uses the request's uniform stiffness for every sample."""
    rows = "".join(f"{k * 0.1},{0.4 + 0.01 * k},{0.1 * (k % 3) * 0.001},0.3\n" for k in range(40))
    entry = client.post("/api/recordings", files={"file": ("plain.csv", "t,x,y,z\n" + rows, "text/csv")}).json()
    body = {"rho_min": 0.002, "rho_max": 0.01, "uniform_stiffness": 0.5, "constraint": "ball"}
    report = client.post(f"/api/recordings/{entry['id']}/optimize", json=body).json()
    assert report["feasible"] and report["max_violation_ratio"] <= 1 + 1e-6
