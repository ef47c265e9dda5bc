"""The declared parameters: one source for defaults and bounds, checked the same way everywhere."""

from __future__ import annotations

import math

import pytest

from app.errors import InvalidParameterError
from app.parameters import describe, specs
from app.splines import OptimizationConfig


def test_every_default_is_valid_and_the_config_reports_it():
    """A default configuration carries exactly the declared defaults (one source for each)."""
    config = OptimizationConfig()
    for spec in specs(OptimizationConfig):
        value = getattr(config, spec.name)
        value = value.value if hasattr(value, "value") else value
        assert value == spec.default, spec.name
        spec.check(spec.default)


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


def test_the_description_served_to_the_page_matches_the_specs():
    """GET /api/config's parameter list is the dataclass declaration, key by key."""
    described = {d["key"]: d for d in describe(OptimizationConfig)}
    assert described["lambda"]["default"] == OptimizationConfig().lam
    assert described["rho_max"]["display"]["unit"] == "mm"
    assert described["constraint"]["choices"] == ["box", "ball", "cylinder"]
