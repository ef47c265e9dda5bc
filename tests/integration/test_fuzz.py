"""Fuzzing the HTTP API from its own OpenAPI schema (schemathesis): no input gives a 5xx answer."""

import shutil
from pathlib import Path

import pytest
import schemathesis
from hypothesis import given, settings

from app.api import create_app
from app.studio import Studio

ROOT = Path(__file__).resolve().parents[2]
_FOLDER = Path(__import__("tempfile").mkdtemp(prefix="fuzz-recordings-"))
shutil.copy(ROOT / "recordings" / "obstacle_course_synthetic.csv", _FOLDER / "sample.csv")
APP = create_app(Studio.open(_FOLDER))
schema = schemathesis.openapi.from_asgi("/openapi.json", APP)

EXAMPLES_PER_OPERATION = 40  # up to 40 a route and method (26 of them): about 1,000 requests in all
# Each request of these waits a fixed time: two look for LSL streams on the network, the event stream
# stays open a while. Fewer examples keep them fuzzed at a tenth of the time.
SLOW_ROUTES = {"GET /api/streams": 8, "POST /api/stream": 8, "GET /api/events": 8}
# One test a route and method, named by it: pytest-xdist schedules tests by their names, and schemathesis'
# own parametrize names every operation's test alike (under xdist only one of them would run).
OPERATIONS = {op.label: op for op in (result.ok() for result in schema.get_all_operations())}


@pytest.mark.parametrize("label", sorted(OPERATIONS))
def test_no_server_errors(label):
    """Every generated request is answered without a 5xx, and errors carry a string detail."""
    sent = []

    @settings(max_examples=SLOW_ROUTES.get(label, EXAMPLES_PER_OPERATION), deadline=None, derandomize=True)
    @given(case=OPERATIONS[label].as_strategy())
    def answer_without_a_server_error(case):
        response = case.call()
        sent.append(response.status_code)
        status = response.status_code
        assert status < 500, f"{case.method} {case.formatted_path}: {status} {response.text[:300]}"
        content_type = " ".join(response.headers.get("content-type", []))
        if status >= 400 and "application/json" in content_type:
            assert isinstance(response.json().get("detail"), str)

    answer_without_a_server_error()
    assert sent, f"{label}: no request was sent"  # the route really was fuzzed


def test_every_route_and_method_is_fuzzed():
    """The schema's routes and methods are the fuzzed ones: a route added to the API is fuzzed too."""
    spec = APP.openapi()
    methods = {"get", "put", "post", "delete", "patch"}
    declared = {f"{m.upper()} {path}" for path, item in spec["paths"].items() for m in item if m in methods}
    assert declared == set(OPERATIONS) and len(declared) >= 20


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
