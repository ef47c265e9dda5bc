"""The sEMG chain, the live link, the teaching controller and the guided capture are declared configurations.

Each accepts a value of one of its fields exactly when the field's declaration does (app.parameters),
except where two fields meet (the notch and the high-pass under the Nyquist frequency, the RMS window
holding a sample), which is written out here independently; every refusal names the field and what is
valid.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.errors import InvalidParameterError
from app.lsl import set_scope

set_scope("machine")  # before any LSL use in this process: nothing leaves the machine

from app.lsl import CaptureProtocol, LiveConfig  # noqa: E402
from app.parameters import ParameterSpec, specs  # noqa: E402
from app.robot import TeachingConfig  # noqa: E402
from app.semg.filters import MAINS_HZ, EmgChainConfig  # noqa: E402

CONFIGS = (EmgChainConfig, LiveConfig, TeachingConfig, CaptureProtocol)
FIELDS = [(cls, spec) for cls in CONFIGS for spec in specs(cls) if spec.numeric]


def _values(spec: ParameterSpec) -> st.SearchStrategy:
    edges = [0.0, -0.0, -1.0, 1.0, math.nan, math.inf, -math.inf, 1e300, -1e300, 1e-300, 0.5, 2.5, 55.0]
    for bound in (spec.low, spec.high):
        if bound is not None:
            edges += [bound, math.nextafter(bound, -math.inf), math.nextafter(bound, math.inf), 2 * bound + 1]
    edges += [float(c) for c in spec.choices or ()] + [float(spec.default)]
    low = spec.low if spec.low is not None else -1e4
    high = spec.high if spec.high is not None else 1e4
    return st.one_of(st.sampled_from(edges), st.floats(low - (high - low), high + (high - low), allow_nan=False))


def _declared(spec: ParameterSpec, value: float) -> bool:
    """What the declaration alone says (written out: a closed or open low, a high, whole, a choice)."""
    if not math.isfinite(value):
        return False
    if spec.choices is not None:
        return value in MAINS_HZ
    if spec.whole and value != int(value):
        return False
    above = spec.low is None or (value > spec.low if spec.low_open else value >= spec.low)
    return above and (spec.high is None or value <= spec.high)


def _across_fields(cls: type, name: str, value: float) -> bool:
    """Where two fields meet, at every other field's default (the chain: 1000 Hz, 50 Hz mains, 20 Hz, 0.2 s)."""
    if cls is not EmgChainConfig:
        return True
    rate = value if name == "rate_hz" else 1000.0
    highpass = value if name == "highpass_hz" else 20.0
    window = value if name == "window_s" else 0.2
    mains = value if name == "mains_hz" else 50.0
    return rate / 2 > 1.05 * mains and highpass < rate / 2 and round(window * rate) >= 1


@pytest.mark.parametrize(("cls", "spec"), FIELDS, ids=[f"{c.__name__}.{s.name}" for c, s in FIELDS])
def test_a_field_is_valid_exactly_when_its_declaration_says(cls, spec):
    @settings(max_examples=60, deadline=None)
    @given(value=_values(spec))
    def check(value):
        expected = _declared(spec, value) and _across_fields(cls, spec.name, value)
        try:
            config = cls(**{spec.name: value})
        except InvalidParameterError as error:
            assert not expected, (spec.name, value, error)
            named = spec.name in str(error) or "rate" in str(error)  # the notch's message names the rate
            assert named, str(error)
            if not _declared(spec, value):
                assert spec.range_text() in str(error), str(error)  # what is valid, as declared
            return
        assert expected, (spec.name, value)
        assert getattr(config, spec.name) == value  # applied as given

    check()


@pytest.mark.parametrize("cls", CONFIGS)
def test_the_defaults_are_the_declarations(cls):
    """Built with no arguments, every field holds its declared default, and the defaults are valid."""
    config = cls()
    for spec in specs(cls):
        assert getattr(config, spec.name) == spec.default


def test_the_mains_is_a_number_among_two():
    """50 and 60 Hz, written any way a number is written, and nothing else; the message lists both."""
    spec = next(s for s in specs(EmgChainConfig) if s.name == "mains_hz")
    for good in (50, 60, 50.0, "50", "60.0", "5e1", " 60 "):
        spec.check(good)
    for bad in (55, 0, -50, math.nan, math.inf, "50 Hz", "fifty", "", True, None, "1_0"):
        with pytest.raises(InvalidParameterError, match=r"mains_hz must be one of 50 \| 60 Hz, got"):
            spec.check(bad)
    assert spec.json_schema() == {"enum": [50.0, 60.0]}


def test_the_chain_refuses_a_highpass_above_nyquist_saying_both():
    with pytest.raises(InvalidParameterError, match=r"highpass_hz must be in \(0, 150\) Hz .*300 Hz.*got 200 Hz"):
        EmgChainConfig(rate_hz=300.0, highpass_hz=200.0)


def test_a_teaching_config_needs_a_true_or_false_lock():
    with pytest.raises(InvalidParameterError, match="lock_orientation must be true or false, got yes"):
        TeachingConfig(lock_orientation="yes")
