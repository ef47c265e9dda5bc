"""The spline options over HTTP: control_points, tangent, cylinder_along, semg_alignment."""

from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.api import create_app
from app.studio import Studio

RECORDINGS = Path(__file__).resolve().parents[2] / "recordings"


@pytest.fixture()
def client_and_id(tmp_path):
    client = TestClient(create_app(Studio.open(tmp_path / "recordings"), viser_url="http://127.0.0.1:8080"))
    path = RECORDINGS / "obstacle_course_synthetic.csv"
    entry = client.post(
        "/api/recordings", files={"file": (path.name, path.read_bytes(), "text/csv")}, data={"name": "course"}
    ).json()
    return client, entry["id"]


def test_the_options_are_described_for_the_page(client_and_id):
    """GET /api/config lists the four options with their choices or range and their defaults."""
    client, _ = client_and_id
    parameters = {p["key"]: p for p in client.get("/api/config").json()["parameters"]}
    assert parameters["control_points"]["choices"] == ["paper", "minimal"]
    assert parameters["control_points"]["default"] == "paper"
    assert parameters["tangent"]["choices"] == ["smooth", "paper"] and parameters["tangent"]["default"] == "smooth"
    assert parameters["cylinder_along"]["default"] == 1.0 and parameters["cylinder_along"]["min_exclusive"]
    assert parameters["semg_alignment"]["choices"] == ["centred", "causal"]


def test_optimize_with_minimal_control_points(client_and_id):
    """control_points = minimal: fewer or as many control points as Alg. 1, both reported, feasible."""
    client, rid = client_and_id
    response = client.post(f"/api/recordings/{rid}/optimize", json={"constraint": "box", "control_points": "minimal"})
    assert response.status_code == 200, response.text
    data = response.json()
    assert data["n_control_points"] <= data["n_control_points_paper"] == data["paper"]["n_control_points"]
    assert data["feasible"] and data["control_points_mode"] == "minimal"


def test_optimize_with_tangent_cylinder_along_and_alignment(client_and_id):
    client, rid = client_and_id
    body = {"tangent": "paper", "cylinder_along": 1.5, "semg_alignment": "causal"}
    response = client.post(f"/api/recordings/{rid}/optimize", json=body)
    assert response.status_code == 200, response.text
    data = response.json()
    assert data["tangent"] == "paper" and data["cylinder_along"] == 1.5 and data["feasible"]


@pytest.mark.parametrize(
    ("payload", "message"),
    [
        ({"control_points": "fewest"}, "paper | minimal"),
        ({"tangent": "raw"}, "smooth | paper"),
        ({"cylinder_along": -1}, "cylinder_along"),
        ({"semg_alignment": "ahead"}, "centred | causal"),
    ],
)
def test_bad_options_are_422_with_the_valid_values(client_and_id, payload, message):
    client, rid = client_and_id
    response = client.post(f"/api/recordings/{rid}/optimize", json=payload)
    assert response.status_code == 422
    assert message in str(response.json()["detail"])
