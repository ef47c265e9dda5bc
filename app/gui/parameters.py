"""The optimization parameters as the panel shows them: units, defaults, ranges and checks.

Every default, unit, help text and slider range is the declaration of the field in
:class:`app.splines.OptimizationConfig` (:func:`app.parameters.specs`); this module only shows
lambda on a log10 scale and words every refusal in the unit of the field the user typed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from app.errors import InvalidParameterError, TeachingError
from app.parameters import ParameterSpec, js_number, specs
from app.splines import ConstraintType, OptimizationConfig

__all__ = [
    "PANEL_BY_NAME",
    "PANEL_PARAMETERS",
    "PanelParameter",
    "ParameterError",
    "config_parameters",
    "panel_config",
    "panel_values",
]

_PANEL_FIELDS = ("rho_min", "rho_max", "rho_min_rot", "rho_max_rot", "lam")
_PAIRS = (("rho_min", "rho_max"), ("rho_min_rot", "rho_max_rot"))
_LOG_LAMBDA_FLOOR = -12.0
# What each field does, for the tooltip (the declaration's help says what it is).
_EFFECT = {
    "rho_min": "The tube's narrowest radius, where you were stiffest (sigma = 1).",
    "rho_max": "The tube's widest radius, where your arm was relaxed (sigma = 0).",
    "rho_min_rot": "Taught orientations only: the narrowest orientation tolerance.",
    "rho_max_rot": "Taught orientations only: the widest orientation tolerance.",
    "lam": "Larger is smoother and farther from the demonstration (still inside the tube).",
}  # lambda = 0 (no smoothing) is valid but has no log10: the slider stops here


class ParameterError(InvalidParameterError):
    """A panel value was refused; ``field`` names the config field it is about."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


@dataclass(frozen=True)
class PanelParameter:
    """One numeric field of the Optimize panel, from its declaration.

    Attributes:
        spec: the declared parameter.
        label: the panel's label, with its unit.
        low, high, step: the slider's range and step in the panel's unit.
    """

    spec: ParameterSpec
    label: str
    low: float
    high: float
    step: float

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def log(self) -> bool:
        return self.spec.slider is None  # lambda: shown as log10

    @property
    def unit(self) -> str:
        return "" if self.log else self.spec.display_unit

    @property
    def hint(self) -> str:
        scale = " (log10 of lambda; paper: -5)" if self.log else f" [{self.unit}]"
        return f"{self.spec.help}{scale}. {_EFFECT.get(self.name, '')}".strip()

    def to_panel(self, value: float) -> float:
        """The config value (SI) in the panel's unit."""
        if self.log:
            return math.log10(value) if value > 0 else _LOG_LAMBDA_FLOOR
        return value * self.spec.display_scale

    def to_config(self, value: float) -> float:
        """The panel value in the config's unit (SI); a log10 beyond a float's range is inf (then refused)."""
        if not self.log:
            return value / self.spec.display_scale
        return 10.0**value if value < 308.0 else math.inf

    def text(self, value: float) -> str:
        return f"{js_number(value)} {self.unit}".strip()

    def refusal(self, value: float) -> str | None:
        """Why a panel value is refused, in the page's words (lambda: of the lambda its log10 gives), or None."""
        if not math.isfinite(value):
            return f'{self.spec.key} must be a number, got "{js_number(value)}"'
        if self.log:
            lam = self.to_config(value)
            refusal = self.spec.display_refusal(lam)
            return None if refusal is None else f"{refusal} (log10 lambda = {js_number(value)})"
        return self.spec.display_refusal(value)


def _panel_parameter(spec: ParameterSpec) -> PanelParameter:
    if spec.slider is not None:
        low, high, step = spec.slider
        return PanelParameter(spec, f"{spec.name} [{spec.display_unit}]", low, high, step)
    low = math.log10(spec.low) if spec.low else _LOG_LAMBDA_FLOOR
    high = math.log10(spec.high) if spec.high else 0.0
    return PanelParameter(spec, f"log10 {spec.key}", max(low, _LOG_LAMBDA_FLOOR), high, 0.1)


PANEL_PARAMETERS = tuple(_panel_parameter(s) for s in specs(OptimizationConfig) if s.name in _PANEL_FIELDS)
PANEL_BY_NAME = {p.name: p for p in PANEL_PARAMETERS}


def panel_values(config: OptimizationConfig | None = None) -> dict[str, float | str]:
    """The panel's values for a config (default: the declared defaults), in the panel's units.

    A value outside a slider's drawn range is kept as it is (the range is a hint; the panel widens
    the slider to show it), except lambda = 0, which has no log10 and shows at the slider's floor.
    """
    config = config or OptimizationConfig()
    values: dict[str, float | str] = {p.name: round(p.to_panel(getattr(config, p.name)), 6) for p in PANEL_PARAMETERS}
    values["constraint"] = ConstraintType(config.constraint).value
    return values


def panel_config(values: dict, base: OptimizationConfig | None = None) -> OptimizationConfig:
    """The config for the panel's values, or a :class:`ParameterError` in the field's own unit.

    Args:
        values: panel values by config field name (mm, deg, log10 lambda) and ``constraint``.
        base: the config whose other fields (time budget, uniform stiffness, ...) are kept.

    Raises:
        ParameterError: a value is not a finite number, is outside its declared range (never merely
            outside its slider's drawn range), or rho_max < rho_min.
    """
    checked = {}
    for p in PANEL_PARAMETERS:
        value = values[p.name]
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ParameterError(p.name, f'{p.spec.key} must be a number, got "{str(value)[:40]}"') from None
        refusal = p.refusal(value)
        if refusal is not None:
            raise ParameterError(p.name, refusal)
        checked[p.name] = value
    for low_name, high_name in _PAIRS:
        if checked[high_name] < checked[low_name]:
            high, low = PANEL_BY_NAME[high_name], PANEL_BY_NAME[low_name]
            raise ParameterError(
                high_name,
                f"{high.name} ({high.text(checked[high_name])}) must not be smaller than "
                f"{low.name} ({low.text(checked[low_name])})",
            )
    chosen = {p.name: p.to_config(checked[p.name]) for p in PANEL_PARAMETERS}
    chosen["constraint"] = values.get("constraint", "cylinder")
    base_values = {f.name: getattr(base, f.name) for f in fields(OptimizationConfig)} if base else {}
    try:
        return OptimizationConfig(**(base_values | chosen))
    except TeachingError as error:
        raise ParameterError("constraint", str(error)) from error


def config_parameters(config: OptimizationConfig) -> dict:
    """The panel's parameters of a config by HTTP key, SI units (the shared selection's form)."""
    out = {p.spec.key: float(getattr(config, p.name)) for p in PANEL_PARAMETERS}
    out["constraint"] = ConstraintType(config.constraint).value
    return out
