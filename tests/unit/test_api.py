"""The HTTP API against the real app: the whole flow, and each error status of the contract."""

import csv
import io
import shutil

import numpy as np
import pytest
from fastapi.testclient import TestClient
from support import RECORDINGS

from app.api import MAX_UPLOAD_BYTES, create_app
from app.studio import Studio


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


@pytest.mark.parametrize("suffix", ["csv", "mcap"])
@pytest.mark.parametrize(
    ("query", "message"),
    [
        ({"rate": "nan"}, "rate must be a finite number in (0, 2000] Hz, got nan"),
        ({"rate": "NaN"}, "rate must be a finite number in (0, 2000] Hz, got NaN"),
        ({"rate": "inf"}, "rate must be a finite number in (0, 2000] Hz, got inf"),
        ({"rate": "5000"}, "rate must be in (0, 2000] Hz, got 5000 Hz"),
        ({"rate": "0"}, "rate must be in (0, 2000] Hz, got 0 Hz"),
        ({"rate": "fast"}, "rate must be a number in (0, 2000] Hz, got 'fast'"),
        ({"speed": "nan"}, "speed must be a finite number in (0, 1.7] m/s, got nan"),
        ({"speed": "0"}, "speed must be in (0, 1.7] m/s, got 0 m/s"),
    ],
)
def test_a_bad_export_rate_or_speed_says_the_finite_range(client, suffix, query, message):
    """?rate=nan (inf, too high, text) and ?speed=nan: 422 saying a finite number in the valid range."""
    response = client.get(f"/api/recordings/any/trajectory.{suffix}", params=query)
    assert response.status_code == 422
    assert response.json() == {"detail": message}


@pytest.mark.parametrize(
    ("payload", "message"),
    [
        ({"rho_min": "abc"}, "rho_min must be a number in [1e-05, 1] m, got 'abc'"),
        ({"n_start": 3.5}, "n_start must be a whole number in [3, 100000], got 3.5"),
        ({"n_start": True}, "n_start must be a whole number in [3, 100000], got True"),
        ({"lambda": "NaN"}, "lambda must be a finite number in [0, 1000], got NaN"),
        ({"time_budget_s": 100}, "time_budget_s must be in (0, 60] s, got 100 s"),  # HTTP's own cap
    ],
)
def test_a_body_number_that_is_not_one_names_its_range(client, payload, message):
    """A number field holding text, a fraction for a whole number or true: 422 with the field's range."""
    response = client.post("/api/recordings/any/optimize", json=payload)
    assert response.status_code == 422
    assert response.json() == {"detail": message}


def test_the_schema_documents_the_http_time_budget_cap(client):
    """The optimize body's time_budget_s is documented with the cap the route applies (60 s), not the
    library's 3600 s, and with the HTTP default."""
    schema = client.get("/openapi.json").json()["components"]["schemas"]["OptimizeRequest"]["properties"]
    budget = schema["time_budget_s"]
    assert budget["maximum"] == 60.0 and "default 30" in budget["description"]


def test_a_calibration_rate_for_a_file_with_times_is_not_used_and_says_so(client):
    """POST /api/calibration with rate=2000 for a 1 kHz file with t: the calibration is the file's own
    (rate_hz 1000, the same e_max and windows) and its warnings say the rate had no effect."""
    mvc = (RECORDINGS / "mvc_calibration_synthetic_semg.csv").read_bytes()
    plain = client.post("/api/calibration", files={"file": ("mvc.csv", mvc, "text/csv")}).json()
    odd = client.post("/api/calibration", files={"file": ("mvc.csv", mvc, "text/csv")}, data={"rate": "2000"}).json()
    assert odd["rate_hz"] == plain["rate_hz"] == 1000.0
    assert (odd["e_max"], odd["windows"]) == (plain["e_max"], plain["windows"])
    assert odd["warnings"] == [
        *plain["warnings"],
        "the rate 2000 Hz has no effect: the file has a t column, whose times give its rate (1000 Hz); a rate "
        "applies to a file without a t column",
    ]


def test_docs_work_offline_and_point_to_the_schema(client):
    """/docs is the studio's own page (no CDN: nothing loaded from another host) listing every route and
    linking /openapi.json; FastAPI's Swagger and ReDoc pages are off."""
    import re

    page = client.get("/docs")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert re.findall(r"""(?:src|href)=["']?(?:https?:)?//""", page.text) == []
    assert "<script" not in page.text
    assert 'href="/openapi.json"' in page.text and "docs/api.md" in page.text
    for path, operations in client.get("/openapi.json").json()["paths"].items():
        for method in operations:
            assert f"<code>{method.upper()}</code></td><td><code>{path}</code>" in page.text
    assert client.get("/redoc").status_code == 404
    assert client.get("/docs/oauth2-redirect").status_code == 404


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
