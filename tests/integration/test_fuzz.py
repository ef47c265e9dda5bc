"""Fuzzing the HTTP API from its own OpenAPI schema (schemathesis): no input gives a 5xx answer."""

import shutil
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, settings

from app.api import create_app
from app.studio import Studio

ROOT = Path(__file__).resolve().parents[2]
_FOLDER = Path(__import__("tempfile").mkdtemp(prefix="fuzz-recordings-"))
shutil.copy(ROOT / "recordings" / "obstacle_course_synthetic.csv", _FOLDER / "sample.csv")
APP = create_app(Studio.open(_FOLDER))
schema = schemathesis.openapi.from_asgi("/openapi.json", APP)

EXAMPLES_PER_OPERATION = 40  # up to 40 a route and method (26 of them)
MINIMUM_PER_OPERATION = 1  # each route and method is really sent requests


@pytest.fixture
def sent():
    """The requests one operation's fuzz run sent, checked after it (in the same test, whatever the order)."""
    count = {"requests": 0}
    yield count
    assert count["requests"] >= MINIMUM_PER_OPERATION, f"only {count['requests']} requests were sent"


@schema.parametrize()
@settings(
    max_examples=EXAMPLES_PER_OPERATION,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],  # `sent` counts the whole run, by design
)
def test_no_server_errors(case, sent):
    """Every generated request is answered without a 5xx, and errors carry a string detail."""
    response = case.call()
    sent["requests"] += 1
    status = response.status_code
    assert status < 500, f"{case.method} {case.formatted_path}: {status} {response.text[:300]}"
    content_type = " ".join(response.headers.get("content-type", []))
    if status >= 400 and "application/json" in content_type:
        assert isinstance(response.json().get("detail"), str)


def test_every_route_and_method_is_fuzzed(request):
    """The fuzz run has one test for each operation of the schema (each checks its own requests were sent)."""
    operations = {op.ok().label if hasattr(op, "ok") else op.label for op in schema.get_all_operations()}
    assert len(operations) >= 20, sorted(operations)
    collected = [item for item in request.session.items if item.originalname == "test_no_server_errors"]
    if len(collected) < len(operations):
        pytest.skip(f"{len(collected)} of the fuzz run's {len(operations)} operations were selected")
    assert len(collected) == len(operations)


def test_the_fuzzed_schema_carries_the_time_law_speed_and_placement():
    """The routes fuzzed above take the export's time law and speed and the robot's placement: their values are
    among what the fuzz run generates (a route without them in its schema would never be sent them)."""
    spec = APP.openapi()
    exports = [p for p in spec["paths"] if p.endswith(("trajectory.csv", "trajectory.mcap", "report.json"))]
    assert len(exports) == 3
    for path in exports:
        names = {p["name"] for p in spec["paths"][path]["get"]["parameters"]}
        assert {"time_law", "speed", "rate"} <= names, (path, names)
    placement = spec["paths"]["/api/recordings/{recording_id}/placement"]["put"]
    assert placement["requestBody"]["content"], "PUT .../placement has no body to fuzz"
