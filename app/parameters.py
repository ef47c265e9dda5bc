"""Declared parameters: every default, bound, unit and help text lives in one dataclass field.

A configuration dataclass declares each field with :func:`parameter`; the command line, the HTTP
schema, the page (through ``GET /api/config``) and the GUI sliders all read that declaration
(:func:`describe`), so a default or a bound is written once. :func:`check_bounds` is what every
configuration calls in ``__post_init__``.
"""

from __future__ import annotations

import math
import re
from dataclasses import MISSING, dataclass, field, fields
from decimal import Decimal
from typing import Any

from app.errors import InvalidParameterError

__all__ = [
    "ParameterSpec",
    "check_bounds",
    "describe",
    "from_mapping",
    "js_number",
    "parameter",
    "parse_number",
    "spec_of",
    "specs",
]

_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|[+-]?(?:nan|inf|infinity)", re.IGNORECASE)


def parse_number(value: Any) -> float:
    """A number from a value or its text, strictly: ASCII digits, one sign, '.', an exponent (Python's
    float() also reads "1_0" as 10, other scripts' digits and surrounding spaces).

    Raises:
        TypeError, ValueError: not a number (True and False are not numbers either).
    """
    if isinstance(value, bool):
        raise TypeError("a bool is not a number")
    if isinstance(value, str):
        if len(value) > 100 or not _NUMBER.fullmatch(value.strip()):
            raise ValueError(f"not a number: {value[:40]!r}")
        return float(value)
    return float(value)


def js_number(value: float) -> str:
    """A number as JavaScript's ``String(x)`` writes it (0.01, 1000, 1e-7), so both faces word it alike."""
    value = float(value)
    if not math.isfinite(value):
        return {math.inf: "Infinity", -math.inf: "-Infinity"}.get(value, "NaN")
    if value == int(value) and abs(value) < 1e21:
        return str(int(value))
    text = repr(value)  # the shortest digits that read back the same, as JavaScript's
    mantissa, _, exponent = text.partition("e")
    if exponent and -7 < int(exponent) < 21:  # JavaScript writes these positionally
        return format(Decimal(text), "f")
    if exponent:
        return f"{mantissa}e{'+' if int(exponent) > 0 else '-'}{abs(int(exponent))}"
    return text


@dataclass(frozen=True)
class ParameterSpec:
    """How one configuration field is shown and checked.

    Attributes:
        name: the dataclass field name.
        default: its default value.
        help: one line for a user.
        unit: the SI unit ("" for none).
        low, high: the valid closed range (None: unbounded on that side).
        low_open: True when ``low`` itself is not valid (> instead of >=).
        choices: the valid values of a named choice, else None; for a number (mains 50 | 60 Hz), the
            valid numbers as JavaScript writes them (``js_number``).
        key: the name in HTTP bodies and on the page (default: ``name``).
        flag: the command line option (default: ``--`` + name with dashes).
        display_scale: factor from SI to the unit sliders show (1000 for mm), and display_unit.
        slider: (low, high, step) in display units for a GUI slider, or None.
    """

    name: str
    default: Any
    help: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    choices: tuple[str, ...] | None = None
    key: str = ""
    flag: str = ""
    display_scale: float = 1.0
    display_unit: str = ""
    slider: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if not self.key:  # a spec declared on its own (not a dataclass field) names itself
            object.__setattr__(self, "key", self.name)
        if not self.flag:
            object.__setattr__(self, "flag", "--" + self.key.replace("_", "-"))

    def check(self, value: Any) -> None:
        """Raise InvalidParameterError unless value is valid; the message names the valid range."""
        if self.choices is not None:
            if self.numeric:  # a number among a few (mains 50 | 60 Hz): 50, 50.0 and "50" alike
                try:
                    number = parse_number(value)
                    shown = js_number(number)
                except (TypeError, ValueError):
                    number, shown = math.nan, repr(value[:40]) if isinstance(value, str) else str(value)[:40]
                if not (math.isfinite(number) and js_number(number) in self.choices):
                    raise InvalidParameterError(f"{self.key} must be {self.range_text()}, got {shown}")
                return
            if str(value) not in self.choices:
                raise InvalidParameterError(
                    f"{self.key} must be one of {' | '.join(self.choices)}, got {str(value)[:40]!r}"
                )
            return
        if isinstance(self.default, bool):
            return
        valid = self.range_text()
        kind, finite = (f"{text} {valid}".rstrip() for text in (self.kind(), "a finite number"))
        try:
            number = parse_number(value)  # strict: True, "1_0" and other scripts' digits are not numbers
        except (TypeError, ValueError):
            shown = repr(value[:40]) if isinstance(value, str) else str(value)[:40]
            raise InvalidParameterError(f"{self.key} must be {kind}, got {shown}") from None
        if not math.isfinite(number):
            raise InvalidParameterError(f"{self.key} must be {finite}, got {value}")
        if self.whole and number != int(number):
            raise InvalidParameterError(f"{self.key} must be {kind}, got {value}")
        too_low = self.low is not None and (number < self.low or (self.low_open and number <= self.low))
        too_high = self.high is not None and number > self.high
        if too_low or too_high:
            raise InvalidParameterError(f"{self.key} must be {valid}, got {number:g}{self._unit()}")

    @property
    def numeric(self) -> bool:
        """The value is a number (an int or float default; not a bool, not a named choice's text)."""
        return isinstance(self.default, int | float) and not isinstance(self.default, bool)

    @property
    def whole(self) -> bool:
        """Only whole numbers are valid (an int default)."""
        return isinstance(self.default, int) and not isinstance(self.default, bool)

    def kind(self) -> str:
        """'a whole number' or 'a number'."""
        return "a whole number" if self.whole else "a number"

    def _unit(self) -> str:
        return f" {self.unit}" if self.unit else ""

    def display_range(self) -> tuple[float | None, float | None]:
        """The valid range in the display unit (to 12 digits: 1e-5 m shows as 0.01 mm)."""

        def shown(bound: float | None) -> float | None:
            return None if bound is None else float(f"{bound * self.display_scale:.12g}")

        return shown(self.low), shown(self.high)

    def display_refusal(self, value: float) -> str | None:
        """Why a number typed in the display unit is refused, or None: the page's and the panel's words.

        Validity is the declaration's (``low``, ``high``), never a slider's drawn range.
        """
        low, high = self.display_range()
        unit = f" {self.display_unit or self.unit}".rstrip()
        if math.isfinite(value):
            si = value / self.display_scale
            too_low = self.low is not None and (si < self.low or (self.low_open and si <= self.low))
            if not too_low and (self.high is None or si <= self.high):
                return None
        if low is not None and high is not None:
            valid = f"{'greater than' if self.low_open else 'between'} {js_number(low)} and {js_number(high)}"
        elif low is not None:
            valid = f"{'greater than' if self.low_open else 'at least'} {js_number(low)}"
        else:
            valid = f"at most {js_number(high)}" if high is not None else "a finite number"
        return f"{self.key} must be {valid}{unit}, got {js_number(value)}{unit}"

    def range_text(self) -> str:
        """'in (0, 1] m', '>= 0', 'one of 50 | 60 Hz' (a number among a few), ... ."""
        if self.choices is not None and self.numeric:
            return f"one of {' | '.join(self.choices)}{self._unit()}"
        if self.low is not None and self.high is not None:
            return f"in {'(' if self.low_open else '['}{self.low:g}, {self.high:g}]{self._unit()}"
        if self.low is not None:
            return f"{'>' if self.low_open else '>='} {self.low:g}{self._unit()}"
        if self.high is not None:
            return f"<= {self.high:g}{self._unit()}"
        return ""

    def json_schema(self) -> dict:
        """The declared bounds as JSON Schema keywords (minimum / exclusiveMinimum, maximum)."""
        out: dict = {}
        if self.choices is not None and self.numeric:
            out["enum"] = [float(c) for c in self.choices]
        if self.low is not None:
            out["exclusiveMinimum" if self.low_open else "minimum"] = self.low
        if self.high is not None:
            out["maximum"] = self.high
        return out

    def to_dict(self) -> dict:
        """The JSON description served to the page."""
        out = {
            "name": self.name,
            "key": self.key,
            "default": self.default,
            "help": self.help,
            "unit": self.unit,
            "min": self.low,
            "max": self.high,
            "min_exclusive": self.low_open,
        }
        if self.choices is not None:
            out["choices"] = list(self.choices)
        if self.slider is not None:
            low, high = self.display_range()
            out["display"] = {
                "scale": self.display_scale,
                "unit": self.display_unit,
                "min": low,  # the valid range in the display unit
                "max": high,
                "slider": list(self.slider),  # the slider's drawn range: a hint, not validity
            }
        return out


def parameter(default: Any, help: str, **spec: Any) -> Any:
    """A dataclass field carrying its :class:`ParameterSpec` (everything but name and default)."""
    return field(default=default, metadata={"parameter": (help, spec)})


def specs(cls: type) -> list[ParameterSpec]:
    """The declared parameters of a configuration dataclass, in field order."""
    out = []
    for f in fields(cls):
        if "parameter" not in f.metadata:
            continue
        help_text, spec = f.metadata["parameter"]
        default = f.default if f.default is not MISSING else None
        if hasattr(default, "value"):  # an Enum default shows as its value
            default = default.value
        spec = dict(spec)
        spec.setdefault("key", f.name)
        spec.setdefault("flag", "--" + spec["key"].replace("_", "-"))
        out.append(ParameterSpec(name=f.name, default=default, help=help_text, **spec))
    return out


def spec_of(cls: type, name: str) -> ParameterSpec:
    """The declared parameter ``name`` of cls (a face that exposes one field, e.g. ``--mains``)."""
    for spec in specs(cls):
        if spec.name == name:
            return spec
    raise KeyError(f"{cls.__name__} declares no parameter {name!r}")


def describe(cls: type) -> list[dict]:
    """The JSON description of every declared parameter of cls."""
    return [spec.to_dict() for spec in specs(cls)]


def check_bounds(config: Any) -> None:
    """Check every declared field of a configuration instance against its spec."""
    for spec in specs(type(config)):
        value = getattr(config, spec.name)
        spec.check(value.value if hasattr(value, "value") else value)


def from_mapping(cls: type, values: Any) -> Any:
    """An instance of cls from any mapping keyed by field name or by HTTP key; None means default."""
    by_key = {spec.key: spec.name for spec in specs(cls)}
    names = {f.name for f in fields(cls) if f.init}
    chosen = {}
    for key, value in dict(values).items():
        name = by_key.get(key, key)
        if name in names and value is not None:
            chosen[name] = value
    return cls(**chosen)
