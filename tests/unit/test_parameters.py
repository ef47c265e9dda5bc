"""The declared parameters: one source for defaults and bounds, checked the same way everywhere."""

from __future__ import annotations

import json
import math
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.errors import InvalidParameterError
from app.parameters import describe, from_mapping, specs
from app.splines import OptimizationConfig


def test_every_default_is_valid_and_the_papers_where_the_paper_fixes_it():
    """Each declared default passes its own bounds, and the defaults paper 000 fixes are its values:
    lambda = 1e-5 (its Sec. on the smoothing B-spline), orientation tolerances 0.1 and 1 degree."""
    for spec in specs(OptimizationConfig):
        spec.check(spec.default)
    config = OptimizationConfig()
    assert config.lam == 1e-5
    assert math.isclose(config.rho_min_rot, math.radians(0.1))
    assert math.isclose(config.rho_max_rot, math.radians(1.0))
    assert config.rho_min < config.rho_max and config.rho_min_rot < config.rho_max_rot


@pytest.mark.parametrize("spec", specs(OptimizationConfig), ids=lambda s: s.name)
def test_values_just_outside_the_declared_range_are_refused(spec):
    """Each bound is enforced by the dataclass itself, with the valid range in the message."""
    if spec.choices is not None:
        with pytest.raises(InvalidParameterError, match="nonsense"):
            OptimizationConfig(**{spec.name: "nonsense"})
        return
    outside = []
    if spec.low is not None:
        outside.append(spec.low if spec.low_open else spec.low - max(abs(spec.low), 1.0) * 1e-3)
    if spec.high is not None:
        outside.append(spec.high + max(abs(spec.high), 1.0) * 1e-3)
    outside.append(math.nan)
    for value in outside:
        with pytest.raises(InvalidParameterError, match=spec.key):
            OptimizationConfig(**{spec.name: value})


def test_the_description_served_to_the_page_builds_the_default_config():
    """GET /api/config's parameter list, read back as the page reads it (JSON, by HTTP key), gives the
    default configuration; a changed value reaches the field its key names; display ranges are SI x scale."""
    described = json.loads(json.dumps(describe(OptimizationConfig)))
    defaults = {d["key"]: d["default"] for d in described}
    assert "lambda" in defaults and "lam" not in defaults  # the HTTP key, not the field name
    assert from_mapping(OptimizationConfig, defaults) == OptimizationConfig()
    assert from_mapping(OptimizationConfig, defaults | {"lambda": 3e-4}).lam == 3e-4
    by_key = {d["key"]: d for d in described}
    assert by_key["rho_max"]["display"]["unit"] == "mm"
    assert by_key["rho_max"]["display"]["min"] == pytest.approx(1e3 * by_key["rho_max"]["min"])
    assert by_key["rho_max_rot"]["display"]["max"] == pytest.approx(180.0)  # pi rad in degrees
    assert by_key["constraint"]["choices"] == ["box", "ball", "cylinder"]


def _api_accepts(name: str, si_value: float) -> bool:
    try:
        OptimizationConfig(**{name: si_value})
    except InvalidParameterError:
        return False
    return True


@settings(max_examples=300, deadline=None)
@given(data=st.data())
def test_the_panel_accepts_exactly_what_the_api_accepts(data):
    """Validity is the declaration's, not the slider's drawn range: for any value, in or out of the slider
    and the declared range, the 3D panel applies it exactly when OptimizationConfig (the HTTP API and the
    command line) accepts it; a value the panel refuses is refused in the page's words."""
    from app.gui.parameters import PANEL_PARAMETERS, ParameterError, panel_config, panel_values

    p = data.draw(st.sampled_from(PANEL_PARAMETERS))
    low, high = (p.low, p.high) if p.log else p.spec.display_range()
    value = data.draw(
        st.one_of(
            st.floats(allow_nan=False, allow_infinity=False, width=32),
            st.floats(p.low - 2 * (p.high - p.low), p.high + 2 * (p.high - p.low)),
            st.sampled_from([low, high, p.low, p.high, 0.0, -0.0]),
        )
    )
    if not p.log:
        si = value / p.spec.display_scale
    else:  # a log10 beyond a float's range is an infinite lambda (refused)
        si = 10.0**value if value < math.log10(sys.float_info.max) else math.inf
    accepted = _api_accepts(p.name, si)
    try:
        panel_config(panel_values() | {p.name: value})
    except ParameterError as error:
        assert not accepted, f"the panel refused {value} for {p.name}, which the API accepts: {error}"
        assert error.field in (p.name, "rho_max", "rho_max_rot")
        if error.field == p.name and "smaller than" not in str(error):
            assert f"{p.spec.key} must be between" in str(error)
        return
    assert accepted, f"the panel applied {value} for {p.name}, which the API refuses"


def test_the_page_and_the_panel_word_a_refusal_alike():
    """The page formats numbers as JavaScript does; the server's words use the same digits."""
    from app.parameters import js_number

    rho_min = next(s for s in specs(OptimizationConfig) if s.name == "rho_min")
    assert rho_min.display_range() == (0.01, 1000.0)  # 1e-5 m in mm, without the float's 0.010000000000000002
    assert rho_min.display_refusal(0.0) == "rho_min must be between 0.01 and 1000 mm, got 0 mm"
    assert rho_min.display_refusal(0.2) is None  # below the slider's 0.5 mm, valid by the declaration
    assert [js_number(v) for v in (1e-5, 1e-7, 2.5, 1e21, -0.0)] == ["0.00001", "1e-7", "2.5", "1e+21", "0"]
