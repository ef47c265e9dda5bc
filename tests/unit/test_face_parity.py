"""One declaration, three faces: the command line, the HTTP API and the panel accept and refuse the same values.

Every declared field (app.parameters) of every configuration a face exposes is tried with values inside,
at and outside its bounds (0, negatives, NaN, inf, huge numbers, the exact bounds, the values next to
them, the open bound itself, text that is not a number, names that are not choices). Each face is run as
it runs for a user, in this process and without sockets:

- the command line: the real parser (``app.cli.build_parser``) and the configuration its handler builds
  from the parsed options (``from_mapping(vars(args))`` as ``optimize`` does, ``capture_protocol`` as
  ``calibrate --stream`` does);
- the HTTP API: the real application (FastAPI's TestClient, in-process) over a stand-in studio that
  records the configuration a route hands it and then answers "not found" (so nothing is optimized);
- the panel: its own conversion (``app.gui.parameters.panel_config`` in the panel's units, mm, deg and
  log10 lambda; ``checked_speed`` and the export's ``ExportConfig``).

A value is accepted by one face exactly when it is accepted by the others and by the dataclass itself
(the declaration is the reference), and an accepted value is applied alike. The one deliberate difference
is named here: an HTTP caller's time budget is capped at TIME_BUDGET_S (it waits for the answer).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
from types import SimpleNamespace

import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.lsl import set_scope

set_scope("machine")  # before any LSL use in this process: nothing leaves the machine

from app.api import create_app  # noqa: E402
from app.cli import build_parser  # noqa: E402
from app.cli._live import capture_protocol  # noqa: E402
from app.cli.options import MAINS  # noqa: E402
from app.errors import TeachingError  # noqa: E402
from app.gui.parameters import PANEL_BY_NAME, ParameterError, panel_config, panel_values  # noqa: E402
from app.gui.use_panels import SPEED, checked_speed  # noqa: E402
from app.lsl import CaptureProtocol  # noqa: E402
from app.parameters import ParameterSpec, parse_number, specs  # noqa: E402
from app.recordings import NotFoundError  # noqa: E402
from app.robot import TIME_LAWS, ExportConfig  # noqa: E402
from app.semg.filters import EmgChainConfig  # noqa: E402
from app.splines import OptimizationConfig  # noqa: E402
from app.splines.config import TIME_BUDGET_S  # noqa: E402

PARSER = build_parser()
FAST = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def on_every_value(spec, check, extra=()) -> None:
    """check(value) for the declaration's edges, the ``extra`` values, and the values hypothesis draws for it."""
    for value in [*edges(spec), *extra]:
        check(value)
    FAST(given(value=drawn(spec))(check))()


class _Studio:
    """Records what a route hands the studio, then answers 404: the parameters were accepted."""

    def __init__(self) -> None:
        self.seen = None
        self.live = SimpleNamespace(start_capture=self._capture)

    def optimize(self, recording_id, config, export, place):
        self.seen = (config, export)
        raise NotFoundError("stand-in studio: no recordings")

    def set_calibration_from_semg(self, text, rate_hz, mains_hz, persist=True):
        self.seen = (rate_hz, mains_hz)
        raise NotFoundError("stand-in studio: no calibration")

    def _capture(self, protocol):
        self.seen = protocol
        raise NotFoundError("stand-in studio: no stream")


STUDIO = _Studio()
CLIENT = TestClient(create_app(STUDIO))


# -- values to try ------------------------------------------------------------------------------------------


def _near(x: float) -> list[float]:
    return [x, math.nextafter(x, -math.inf), math.nextafter(x, math.inf)]


def edges(spec: ParameterSpec) -> list:
    """The values every face must agree on: specials, each bound, its neighbours, and past them."""
    if spec.choices is not None and not spec.numeric:
        return [*spec.choices, "", "x", spec.choices[0].upper(), f" {spec.choices[0]}", "1", spec.choices[0] * 20]
    out = [0.0, -0.0, 1.0, -1.0, math.nan, math.inf, -math.inf, 1e300, -1e300, 1e-300, 2**53 + 1.0]
    out += [float(spec.default)] if spec.default is not None else []
    for bound in (spec.low, spec.high):
        if bound is not None:
            out += _near(float(bound)) + [bound * 2 + 1, bound / 2 - 1]
    if spec.choices is not None:  # a number among a few: each, and one between them
        out += [float(c) for c in spec.choices] + [sum(float(c) for c in spec.choices) / 2]
    if spec.whole:
        out += [3.5, 2.0, 7.0]
    return out


def drawn(spec: ParameterSpec) -> st.SearchStrategy:
    """Random values around the declared range (and a few texts) on top of the edges."""
    if spec.choices is not None and not spec.numeric:
        return st.one_of(st.sampled_from(spec.choices), st.text(max_size=12))
    low = spec.low if spec.low is not None else -1e6
    high = spec.high if spec.high is not None else 1e6
    span = max(high - low, 1.0)
    numbers = st.floats(low - span, high + span, allow_nan=False)
    if spec.whole:
        numbers = st.one_of(numbers, st.integers(int(low - span), int(high + span)).map(float))
    texts = st.sampled_from(["1_0", "0x10", "", "abc", "1e400", "--1", "½", "٣"])
    return st.one_of(st.sampled_from(edges(spec)), numbers, texts)


def _text(value) -> str:
    return value if isinstance(value, str) else repr(float(value))


# -- the faces ----------------------------------------------------------------------------------------------


def cli(argv: list[str], build):
    """(True, what the handler builds) or (False, the message) for argv."""
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            args = PARSER.parse_args(argv)
    except SystemExit:
        return False, err.getvalue()
    try:
        return True, build(args)
    except TeachingError as error:
        return False, str(error)


def http(path: str, **request) -> tuple[bool, object]:
    """(True, what the route handed the studio) or (False, the message)."""
    STUDIO.seen = None
    answer = CLIENT.post(path, **request)
    if answer.status_code == 422:
        return False, answer.json()["detail"]
    assert answer.status_code == 404, (answer.status_code, answer.text)  # accepted: the stand-in's answer
    return True, STUDIO.seen


def declared(cls, name: str, value) -> bool:
    """The reference: whether the dataclass takes the value (a number's text as the number it reads as)."""
    spec = next(s for s in specs(cls) if s.name == name)
    try:
        if isinstance(value, str) and spec.numeric:
            value = parse_number(value)
        cls(**{name: value})
    except (TypeError, ValueError):
        return False
    except TeachingError:
        return False
    return True


def _same(a, b) -> bool:
    a, b = getattr(a, "value", a), getattr(b, "value", b)
    return a == b and type(a) is type(b)


# -- OptimizationConfig and ExportConfig: command line, HTTP, panel -----------------------------------------

_OPT = {spec.name: spec for spec in specs(OptimizationConfig)}
_EXPORT = {spec.name: spec for spec in specs(ExportConfig)}


def _partners() -> dict[str, tuple[str, float]]:
    """For each field of a (smaller, larger) pair, its partner at the far end of its range (as the panel
    writes it), so that the field's own bounds decide and not the pair's order."""
    out = {}
    for low, high in (("rho_min", "rho_max"), ("rho_min_rot", "rho_max_rot")):
        far_high = PANEL_BY_NAME[high].to_panel(_OPT[high].high * (1 - 1e-12))
        far_low = PANEL_BY_NAME[low].to_panel(_OPT[low].low * (1 + 1e-12))
        out[low] = (high, PANEL_BY_NAME[high].to_config(far_high))
        out[high] = (low, PANEL_BY_NAME[low].to_config(far_low))
    return out


PARTNER = _partners()


def _cli_optimize(spec: ParameterSpec, value):
    argv = ["optimize", "demo.csv", f"{spec.flag}={_text(value)}"]
    if spec.name in PARTNER:
        partner, far = PARTNER[spec.name]
        argv.append(f"{_OPT[partner].flag}={far!r}")
    return cli(argv, lambda a: (OptimizationConfig.from_mapping(vars(a)), ExportConfig.from_mapping(vars(a))))


def _http_optimize(spec: ParameterSpec, value):
    body = {spec.key: value}
    if spec.name in PARTNER:
        partner, far = PARTNER[spec.name]
        body[_OPT[partner].key] = far
    content = json.dumps(body)  # NaN and Infinity as Python's json writes and reads them
    return http("/api/recordings/r1/optimize", content=content, headers={"Content-Type": "application/json"})


def _panel_optimize(name: str, panel_value):
    values = panel_values() | {name: panel_value}
    if name in PARTNER:
        partner, far = PARTNER[name]
        values[partner] = PANEL_BY_NAME[partner].to_panel(far)
    try:
        return True, panel_config(values)
    except ParameterError as error:
        return False, str(error)


def _declared_optimize(name: str, value) -> bool:
    if name not in PARTNER:
        return declared(OptimizationConfig, name, value)
    partner, far = PARTNER[name]
    try:
        OptimizationConfig(**{name: parse_number(value) if isinstance(value, str) else value, partner: far})
    except (TypeError, ValueError, TeachingError):
        return False
    return True


def _check_optimize(name: str, value) -> None:
    spec = _OPT[name]
    panel = PANEL_BY_NAME.get(name)
    shown = None
    if panel is not None and not isinstance(value, str):
        # The panel is typed in its own unit: the value as the user types it there, and what it means in SI.
        shown = panel.to_panel(value) if not panel.log or value > 0 else None
        if shown is not None and not math.isnan(value):
            value = panel.to_config(shown)
    expected = _declared_optimize(name, value)
    on_cli, cli_out = _cli_optimize(spec, value)
    on_http, http_out = _http_optimize(spec, value)
    http_expected = expected and not (name == "time_budget_s" and float(value) > TIME_BUDGET_S)
    assert on_cli == expected, (name, value, cli_out)
    assert on_http == http_expected, (name, value, http_out)
    if on_cli and on_http:
        assert _same(getattr(cli_out[0], name), getattr(http_out[0], name)), (name, value)
    if not on_cli:
        assert spec.key in cli_out or name in cli_out, cli_out  # the refusal names the field
    if shown is not None:
        on_panel, panel_out = _panel_optimize(name, shown)
        assert on_panel == expected, (name, value, shown, panel_out)
        if on_panel:
            assert _same(getattr(panel_out, name), getattr(cli_out[0], name)), (name, value)
    if name == "constraint":  # the panel's dropdown hands panel_config the name as it is
        on_panel, panel_out = _panel_optimize_constraint(value)
        assert on_panel == expected, (value, panel_out)


def _panel_optimize_constraint(value):
    try:
        return True, panel_config(panel_values() | {"constraint": value})
    except ParameterError as error:
        return False, str(error)


@pytest.mark.parametrize("name", list(_OPT))
def test_every_optimization_field_has_the_same_edges_on_every_face(name):
    """The exact bounds, their neighbours, 0, NaN, inf and huge values: the same verdict everywhere."""
    for value in edges(_OPT[name]):
        _check_optimize(name, value)


@pytest.mark.parametrize("name", list(_OPT))
def test_every_optimization_field_takes_the_same_values_on_every_face(name):
    FAST(given(value=drawn(_OPT[name]))(lambda value: _check_optimize(name, value)))()


def test_the_panel_fields_are_declared_fields_and_the_faces_cover_every_field():
    """A field the panel shows is one the command line and HTTP take too; no declared field lacks a flag."""
    assert set(PANEL_BY_NAME) <= set(_OPT)
    options = {action.dest for action in PARSER._subparsers._group_actions[0].choices["optimize"]._actions}
    assert set(_OPT) | set(_EXPORT) <= options
    schema = CLIENT.get("/openapi.json").json()["components"]["schemas"]["OptimizeRequest"]["properties"]
    assert {spec.key for spec in (*_OPT.values(), *_EXPORT.values())} <= set(schema)


def _check_export(name: str, value) -> None:
    spec = _EXPORT[name]
    expected = declared(ExportConfig, name, value)
    on_cli, cli_out = _cli_optimize(spec, value)
    on_http, http_out = _http_optimize(spec, value)
    assert on_cli == expected, (name, value, cli_out)
    assert on_http == expected, (name, value, http_out)
    if expected:
        assert _same(getattr(cli_out[1], name), getattr(http_out[1], name)), (name, value)
    if name == "speed":  # the panel's speed field is text; the export is built from what it reads
        try:
            speed = checked_speed(_text(value))
            on_panel, panel_out = True, ExportConfig("constant-speed", speed)
        except TeachingError as error:
            on_panel, panel_out = False, str(error)
        assert on_panel == expected, (value, panel_out)
        if on_panel:
            assert _same(panel_out.speed, cli_out[1].speed)
    else:  # the time law is a dropdown of the declared choices
        assert tuple(TIME_LAWS) == spec.choices


@pytest.mark.parametrize("name", list(_EXPORT))
def test_every_export_field_has_the_same_verdict_on_every_face(name):
    on_every_value(_EXPORT[name], lambda value: _check_export(name, value))


# -- the mains frequency: calibrate --mains and the calibration form --------------------------------------


def _check_mains(value) -> None:
    spec = MAINS
    expected = declared(EmgChainConfig, "mains_hz", value)
    on_cli, cli_out = cli(["calibrate", "mvc.csv", "--out", "cal.json", f"--mains={_text(value)}"], lambda a: a.mains)
    on_http, http_out = http("/api/calibration", files={"file": ("mvc.csv", b"1,2\n")}, data={spec.key: _text(value)})
    http_out = http_out[1] if on_http else http_out
    assert on_cli == expected, (value, cli_out)
    if value == "":  # a form sends every field: an empty one is one left out, so the default
        assert (on_http, http_out) == (True, MAINS.default)
        return
    assert on_http == expected, (value, http_out)
    if expected:
        assert _same(cli_out, http_out) and cli_out == EmgChainConfig(mains_hz=value).mains_hz, (cli_out, http_out)
    else:
        assert "50 | 60" in cli_out and "50 | 60" in http_out, (cli_out, http_out)


def test_the_mains_frequency_has_the_same_verdict_on_every_face():
    on_every_value(MAINS, _check_mains, ["50", "60.0", "5e1", " 60", "50 Hz", "fifty", "050.000000000", "6e1"])


def test_the_mains_defaults_are_the_declaration():
    """Absent, every face notches the declared default."""
    spec = next(s for s in specs(EmgChainConfig) if s.name == "mains_hz")
    assert PARSER.parse_args(["calibrate", "x.csv", "--out", "c.json"]).mains == spec.default
    assert http("/api/calibration", files={"file": ("mvc.csv", b"1,2\n")}) == (True, (None, spec.default))
    assert PARSER.parse_args(["calibrate", "x.csv", "--out", "c.json"]).semg_rate is None


# -- the rate of an sEMG file without a t column: calibrate --semg-rate and the calibration form's rate -----


def _check_semg_rate(value) -> None:
    spec = next(s for s in specs(EmgChainConfig) if s.name == "rate_hz")
    try:  # the chain's declared range (the notch's least rate is checked when calibrating, as for a t column)
        spec.check(value)
        expected = True
    except TeachingError:
        expected = False
    on_cli, cli_out = cli(["calibrate", "mvc.csv", "--out", "c.json", f"--semg-rate={_text(value)}"], vars)
    on_http, http_out = http("/api/calibration", files={"file": ("mvc.csv", b"1,2\n")}, data={"rate": _text(value)})
    if value == "":  # an empty form field is one left out
        assert (on_http, http_out) == (True, (None, MAINS.default))
        return
    assert on_cli == expected, (value, cli_out)
    assert on_http == expected, (value, http_out)
    if expected:
        assert _same(cli_out["semg_rate"], http_out[0]), (cli_out["semg_rate"], http_out)


def test_the_rate_of_a_file_has_the_same_verdict_on_every_face():
    spec = next(s for s in specs(EmgChainConfig) if s.name == "rate_hz")
    on_every_value(spec, _check_semg_rate, ["1000", "1_000", " 500", "1e3", ""])


# -- the guided capture's protocol: calibrate --stream's options and POST /api/stream/calibration ---------

_CAPTURE = {spec.name: spec for spec in specs(CaptureProtocol)}


def _check_capture(name: str, value) -> None:
    spec = _CAPTURE[name]
    expected = declared(CaptureProtocol, name, value)
    argv = ["calibrate", "--stream", "type=EMG", "--out", "c.json", f"{spec.flag}={_text(value)}"]
    on_cli, cli_out = cli(argv, capture_protocol)  # what the handler builds before it connects
    body = json.dumps({spec.key: value})
    on_http, http_out = http("/api/stream/calibration", content=body, headers={"Content-Type": "application/json"})
    assert on_cli == expected, (name, value, cli_out)
    assert on_http == expected, (name, value, http_out)
    if expected:
        assert _same(getattr(http_out, name), getattr(cli_out, name)), (name, value)
        assert http_out == cli_out


@pytest.mark.parametrize("name", list(_CAPTURE))
def test_every_capture_field_has_the_same_verdict_on_every_face(name):
    on_every_value(_CAPTURE[name], lambda value: _check_capture(name, value))


def test_the_speed_spec_of_the_panel_is_the_declaration():
    assert SPEED == _EXPORT["speed"]
