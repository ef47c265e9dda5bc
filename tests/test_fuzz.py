"""Fuzzing the HTTP API from its own OpenAPI schema (schemathesis): no input gives a 5xx answer."""

import shutil
from pathlib import Path

import pytest
import schemathesis
from hypothesis import settings

from app.api import create_app
from app.studio import Studio

ROOT = Path(__file__).resolve().parents[1]
_FOLDER = Path(__import__("tempfile").mkdtemp(prefix="fuzz-recordings-"))
shutil.copy(ROOT / "recordings" / "obstacle_course_synthetic.csv", _FOLDER / "sample.csv")
APP = create_app(Studio.open(_FOLDER))
schema = schemathesis.openapi.from_asgi("/openapi.json", APP)

EXAMPLES_PER_OPERATION = 110  # up to 110 a route and method (26 of them): over 1,000 requests in all
SENT = {"requests": 0}
FUZZED: set[str] = set()  # the operations that were sent requests


@schema.parametrize()
@settings(max_examples=EXAMPLES_PER_OPERATION, deadline=None, derandomize=True)
def test_no_server_errors(case):
    """Every generated request is answered without a 5xx, and errors carry a string detail."""
    response = case.call()
    SENT["requests"] += 1
    FUZZED.add(case.operation.label)
    status = response.status_code
    assert status < 500, f"{case.method} {case.formatted_path}: {status} {response.text[:300]}"
    content_type = " ".join(response.headers.get("content-type", []))
    if status >= 400 and "application/json" in content_type:
        assert isinstance(response.json().get("detail"), str)


def test_at_least_a_thousand_requests_were_sent(request):
    """The fuzz run above really sent 1,000 requests or more (when it ran in this session)."""
    operations = list(schema.get_all_operations())
    fuzzed = [item for item in request.session.items if item.originalname == "test_no_server_errors"]
    if len(fuzzed) < len(operations):
        pytest.skip(f"{len(fuzzed)} of the fuzz run's operations were selected (-k or a single test), not all")
    assert len(FUZZED) == len(operations), sorted(FUZZED)  # every route and method was really sent requests
    assert SENT["requests"] >= 1000, SENT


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
