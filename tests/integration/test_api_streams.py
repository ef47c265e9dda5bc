"""The live-stream routes against the real app and a real LSL outlet on this machine (machine scope)."""

from __future__ import annotations

import uuid

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.lsl import set_scope

set_scope("machine")  # before any LSL use in this process: nothing leaves the machine

from support import RECORDINGS, push_once_started, until_found, wait_for  # noqa: E402

from app.api import create_app  # noqa: E402
from app.io import read_semg, semg_csv  # noqa: E402
from app.lsl import lsl  # noqa: E402
from app.semg import stiffness_from_semg  # noqa: E402
from app.studio import Studio  # noqa: E402


@pytest.fixture
def studio(tmp_path):
    studio = Studio.open(tmp_path / "recordings")
    mvc = read_semg(RECORDINGS / "mvc_calibration_synthetic_semg.csv")
    studio.set_calibration_from_semg(semg_csv(mvc.t, mvc.signal))
    yield studio
    studio.live.close()


@pytest.fixture
def client(studio):
    return TestClient(create_app(studio, viser_url="http://127.0.0.1:8080"))


def _outlet(name, channels=8, rate=1000.0):
    pylsl = lsl()
    return pylsl.StreamOutlet(pylsl.StreamInfo(name, "EMG", channels, rate, pylsl.cf_double64, name))


def test_list_connect_state_and_disconnect(client, studio):
    """GET /api/streams lists the outlet; POST connects it; GET shows the live stiffness; DELETE ends it."""
    name = f"ApiEMG-{uuid.uuid4().hex[:10]}"
    out = _outlet(name)
    listed = until_found(lambda: client.get("/api/streams", params={"name": name, "wait_s": 1.0}).json())
    assert [(s["name"], s["channels"], s["rate_hz"], s["type"]) for s in listed] == [(name, 8, 1000.0, "EMG")]
    assert client.get("/api/stream").json()["connected"] is False
    body = client.post("/api/stream", json={"selector": {"name": name}, "channels": "1-8"}).json()
    assert body["connected"] and body["calibrated"] and body["channels"] == list(range(1, 9))
    course = read_semg(RECORDINGS / "obstacle_course_synthetic_semg.csv").signal[:3000]
    t = lsl().local_clock() + np.arange(len(course)) / 1000.0
    out.push_chunk(course, list(t))
    assert wait_for(lambda: client.get("/api/stream").json()["samples"] == 3000, timeout=10)
    state = client.get("/api/stream").json()
    expected = stiffness_from_semg(course, 1000.0, studio.calibration, "causal")[-1]
    assert state["sigma"] == pytest.approx(expected, abs=1e-9) and state["gaps"] == 0
    assert state["capture"] == {"state": "idle"}
    assert client.delete("/api/stream").json() == {"connected": False, "disconnected": True}
    assert client.delete("/api/stream").json()["disconnected"] is False
    del out


def test_errors_are_4xx_with_messages(client):
    """No such stream is 404; a bad selector, bad channels or a capture without a stream are 422."""
    missing = client.post("/api/stream", json={"selector": f"name=Nobody-{uuid.uuid4().hex}"})
    assert missing.status_code == 404 and "no LSL stream matches" in missing.json()["detail"]
    bad = client.post("/api/stream", json={"selector": "kind=EMG"})
    assert bad.status_code == 422 and "type=EMG" in bad.json()["detail"]
    name = f"ApiEMG-{uuid.uuid4().hex[:10]}"
    out = _outlet(name, channels=4)
    few = client.post("/api/stream", json={"selector": f"name={name}"})
    assert few.status_code == 422 and "too few channels" in few.json()["detail"]
    channels = client.post("/api/stream", json={"selector": f"name={name}", "channels": [0, 1]})
    assert channels.status_code == 422 and "channel numbers >= 1" in channels.json()["detail"]
    capture = client.post("/api/stream/calibration", json={})
    assert capture.status_code == 422 and "no stream is connected" in capture.json()["detail"]
    del out


def test_live_calibration_becomes_the_current_calibration(client, studio):
    """The guided capture over HTTP ends as the studio's calibration (GET /api/calibration)."""
    name = f"ApiEMG-{uuid.uuid4().hex[:10]}"
    out = _outlet(name)
    mvc = read_semg(RECORDINGS / "mvc_calibration_synthetic_semg.csv")  # read first: the capture waits 2 s for data
    assert client.post("/api/stream", json={"selector": f"name={name}"}).status_code == 200
    started = client.post("/api/stream/calibration", json={"lead_in_s": 1.5, "contract_s": 2.0, "relax_s": 3.5})
    assert started.json()["state"] == "running"
    t = lsl().local_clock() + np.arange(len(mvc.signal)) / 1000.0
    push_once_started(out, mvc.signal, t, lambda: "prompt" in client.get("/api/stream/calibration").json())
    assert wait_for(lambda: client.get("/api/stream/calibration").json()["state"] != "running", timeout=20)
    done = client.get("/api/stream/calibration").json()
    assert done["state"] == "done" and len(done["calibration"]["windows"]) == 3
    assert client.get("/api/calibration").json()["e_max"] == done["calibration"]["e_max"]
    assert studio.calibration.e_max == done["calibration"]["e_max"]
    del out
