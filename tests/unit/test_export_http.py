"""Robot-ready exports over HTTP: time laws, placement, limit and reach headers, ROS 2 MCAP."""

import io
import shutil

import numpy as np
import pytest
from fastapi.testclient import TestClient
from support import RECORDINGS

from app.api import create_app
from app.io import read_trajectory_mcap
from app.robot import LIMIT_KEYS, PANDA_LIMITS
from app.studio import Studio


@pytest.fixture()
def client(tmp_path):
    return TestClient(create_app(Studio.open(tmp_path / "recordings"), viser_url="http://127.0.0.1:8080"))


def _upload(client, name: str) -> str:
    path = RECORDINGS / f"{name}.csv"
    response = client.post("/api/recordings", files={"file": (path.name, path.read_bytes(), "text/csv")})
    assert response.status_code == 200, response.text
    return response.json()["id"]


def _csv(text: str) -> dict[str, np.ndarray]:
    header = text.split("\n", 1)[0].split(",")
    values = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1, ndmin=2)
    return {name: values[:, k] for k, name in enumerate(header)}


def test_time_optimal_export_over_http_is_within_limits_and_matches_its_mcap(client):
    """optimize with time_law, then its report: ratios <= 1; the CSV at 1 kHz is within the joint limits
    by finite differences; the MCAP holds the same joint samples."""
    rid = _upload(client, "tilted_welding_synthetic")
    optimized = client.post(f"/api/recordings/{rid}/optimize", json={"time_law": "time-optimal"})
    assert optimized.status_code == 200, optimized.text
    result_id = optimized.headers["X-Result-Id"]
    assert result_id == optimized.json()["result_id"] and optimized.json()["export"]["time_law"] == "time-optimal"
    response = client.get(f"/api/recordings/{rid}/report.json", params={"result": result_id})
    report = response.json()
    assert report["time_law"] == "time-optimal" and set(report["limit_ratios"]) == set(LIMIT_KEYS)
    assert all(v <= 1 for v in report["limit_ratios"].values())
    assert "X-Limits-Exceeded" not in response.headers and "X-First-Unreachable" not in response.headers
    csv_response = client.get(f"/api/recordings/{rid}/trajectory.csv", params={"rate": 1000, "result": result_id})
    assert csv_response.status_code == 200 and csv_response.headers["X-Time-Law"] == "time-optimal"
    c = _csv(csv_response.text)
    assert c["t"][0] == 0.0
    q = np.column_stack([c[f"q{k}"] for k in range(1, 8)])
    for order, limit in enumerate((PANDA_LIMITS.dq_max, PANDA_LIMITS.ddq_max, PANDA_LIMITS.dddq_max), start=1):
        assert np.all(np.abs(np.diff(q, n=order, axis=0)) / 1e-3**order <= limit + 1e-6)
    mcap = client.get(f"/api/recordings/{rid}/trajectory.mcap", params={"rate": 1000})
    assert mcap.status_code == 200 and mcap.headers["content-disposition"].endswith('.mcap"')
    points = read_trajectory_mcap(mcap.content)["/joint_trajectory"].points
    assert len(points) == len(c["t"])
    np.testing.assert_array_equal(points[len(points) // 2].positions, q[len(points) // 2])
    # a query may ask another time law of the same optimization
    slow = client.get(f"/api/recordings/{rid}/trajectory.csv", params={"time_law": "constant-speed", "speed": 0.05})
    assert slow.headers["X-Time-Law"] == "constant-speed"
    assert _csv(slow.text)["t"][-1] > c["t"][-1]


def test_exceeded_limits_are_flagged_in_a_header(client):
    """The tilted welding demonstration's own timing exceeds a joint acceleration limit: the header says so."""
    rid = _upload(client, "tilted_welding_synthetic")
    client.post(f"/api/recordings/{rid}/optimize", json={})
    response = client.get(f"/api/recordings/{rid}/report.json")
    report = response.json()
    assert report["time_law"] == "demonstration" and report["limit_ratios"]["acceleration"] > 1
    assert "acceleration" in response.headers["X-Limits-Exceeded"]
    download = client.get(f"/api/recordings/{rid}/trajectory.csv")
    assert "acceleration" in download.headers["X-Limits-Exceeded"]


def test_placement_is_saved_with_the_recording_and_applied_to_the_export(client, tmp_path):
    """PUT placement, then optimize: the export is moved and turned; a new studio on the folder keeps it."""
    rid = _upload(client, "obstacle_course_synthetic")
    put = client.put(f"/api/recordings/{rid}/placement", json={"place": [0.05, -0.02, 0.01, 90]})
    assert put.status_code == 200 and put.json() == {"translation": [0.05, -0.02, 0.01], "yaw_deg": 90.0}
    client.post(f"/api/recordings/{rid}/optimize", json={})
    assert client.get(f"/api/recordings/{rid}/report.json").json()["placement"]["yaw_deg"] == 90.0
    placed = _csv(client.get(f"/api/recordings/{rid}/trajectory.csv").text)
    demo = np.loadtxt(RECORDINGS / "obstacle_course_synthetic.csv", delimiter=",", skiprows=1)
    # yaw 90 degrees: (x, y) -> (-y, x); the spline stays within ~2.5 cm of the samples
    assert np.max(np.abs(placed["x"] - (-demo[:, 2] + 0.05))) < 0.03
    assert np.max(np.abs(placed["y"] - (demo[:, 1] - 0.02))) < 0.03
    again = TestClient(create_app(Studio.open(tmp_path / "recordings"), viser_url="http://127.0.0.1:8080"))
    assert again.get(f"/api/recordings/{rid}/placement").json()["yaw_deg"] == 90.0
    # the optimize request's place replaces it
    client.post(f"/api/recordings/{rid}/optimize", json={"place": "0,0,0"})
    moved = client.get(f"/api/recordings/{rid}/report.json").json()
    assert moved["placement"] == {"translation": [0.0, 0.0, 0.0], "yaw_deg": 0.0}


def test_out_of_reach_export_has_no_joints_and_names_the_first_sample(client):
    """Placed 2 m away: optimize and download still work, without q1..q7, and the headers name sample 0."""
    rid = _upload(client, "obstacle_course_synthetic")
    assert client.post(f"/api/recordings/{rid}/optimize", json={"place": [2.0, 0.0, 0.0]}).status_code == 200
    response = client.get(f"/api/recordings/{rid}/report.json")
    assert response.headers["X-First-Unreachable"].startswith("index=0;")
    assert response.json()["first_unreachable"]["index"] == 0
    download = client.get(f"/api/recordings/{rid}/trajectory.csv")
    assert download.status_code == 200 and "q1" not in download.text.split("\n", 1)[0]
    assert download.headers["X-First-Unreachable"].startswith("index=0;")
    messages = read_trajectory_mcap(client.get(f"/api/recordings/{rid}/trajectory.mcap").content)
    assert set(messages) == {"/path"}


def test_a_sample_recording_can_be_placed_in_memory(tmp_path):
    """Bundled samples are read-only: their placement is kept by the running studio (not written)."""
    samples = tmp_path / "samples"
    samples.mkdir()
    shutil.copy(RECORDINGS / "obstacle_course_synthetic.csv", samples)
    client = TestClient(create_app(Studio.open(tmp_path / "user", samples), viser_url="http://127.0.0.1:8080"))
    rid = client.get("/api/recordings").json()[0]["id"]
    assert client.put(f"/api/recordings/{rid}/placement", json={"place": "0.01,0,0"}).status_code == 200
    assert client.get(f"/api/recordings/{rid}/placement").json()["translation"] == [0.01, 0.0, 0.0]
    assert sorted(p.name for p in samples.iterdir()) == ["obstacle_course_synthetic.csv"]


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ({"time_law": "fastest"}, "constant-speed"),
        ({"speed": 5.0}, "speed must be in (0, 1.7] m/s"),
        ({"place": [1.0, 2.0]}, "[x, y, z]"),
        ({"place": "a,b,c"}, "X,Y,Z"),
    ],
)
def test_bad_export_options_are_422_with_the_valid_values(client, body, message):
    """Unknown time laws, speeds beyond the Panda's limit and malformed placements: 422 saying what is valid."""
    rid = _upload(client, "obstacle_course_synthetic")
    response = client.post(f"/api/recordings/{rid}/optimize", json=body)
    assert response.status_code == 422
    assert message in response.json()["detail"]


def test_config_lists_the_export_parameters(client):
    """GET /api/config describes time_law (with its choices) and speed."""
    config = client.get("/api/config").json()
    names = {p["name"]: p for p in config["export_parameters"]}
    assert names["time_law"]["choices"] == ["demonstration", "scaled", "time-optimal", "constant-speed"]
    assert names["speed"]["default"] == 0.1 and names["speed"]["max"] == 1.7
