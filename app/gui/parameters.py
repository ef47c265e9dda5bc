"""The optimization parameters as the panel shows them: units, defaults, bounds and checks.

Defaults and bounds are those of :class:`app.splines.OptimizationConfig` (the one source of
both); this module only converts them to the panel's units (mm, degrees, log10 lambda) and words
every refusal in the unit of the field the user typed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from app.errors import InvalidParameterError, TeachingError
from app.splines import ConstraintType, OptimizationConfig

__all__ = ["PANEL_PARAMETERS", "PanelParameter", "ParameterError", "config_bounds", "panel_config", "panel_values"]


class ParameterError(InvalidParameterError):
    """A panel value was refused; ``field`` names the panel field it is about."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


@dataclass(frozen=True)
class PanelParameter:
    """One numeric field of the Optimize panel.

    Attributes:
        name: the OptimizationConfig field.
        label: the panel's label, with its unit.
        unit: the unit shown in messages ("mm", "deg", "" for log10 lambda).
        step: the slider's step, in the panel's unit.
        hint: the tooltip.
    """

    name: str
    label: str
    unit: str
    step: float
    hint: str

    def to_panel(self, value: float) -> float:
        """The config value (SI) in the panel's unit."""
        if self.unit == "mm":
            return value * 1000.0
        if self.unit == "deg":
            return math.degrees(value)
        return math.log10(value) if value > 0 else -math.inf

    def to_config(self, value: float) -> float:
        """The panel value in the config's unit (SI)."""
        if self.unit == "mm":
            return value / 1000.0
        if self.unit == "deg":
            return math.radians(value)
        return 10.0**value

    def text(self, value: float) -> str:
        """The value with its unit, as messages show it."""
        return f"{value:g} {self.unit}".strip()


PANEL_PARAMETERS = (
    PanelParameter("rho_min", "rho_min [mm]", "mm", 0.1, "Tolerance where you were stiffest (sigma = 1): the tube's narrowest radius."),
    PanelParameter("rho_max", "rho_max [mm]", "mm", 0.5, "Tolerance where your arm was relaxed (sigma = 0): the tube's widest radius."),
    PanelParameter("rho_min_rot", "rho_min rot [deg]", "deg", 0.05, "Orientation tolerance at full stiffness (taught orientations only)."),
    PanelParameter("rho_max_rot", "rho_max rot [deg]", "deg", 0.1, "Orientation tolerance of a relaxed hand (taught orientations only)."),
    PanelParameter("lam", "log10 lambda", "", 0.1, "Smoothing weight of the roughness J2 (paper: 1e-5, i.e. -5). Larger is smoother."),
)
_BY_NAME = {p.name: p for p in PANEL_PARAMETERS}
_PAIRS = (("rho_min", "rho_max"), ("rho_min_rot", "rho_max_rot"))

# Slider ranges in SI units, used only until OptimizationConfig carries its own bounds.
_FALLBACK_BOUNDS = {
    "rho_min": (0.0005, 0.020),
    "rho_max": (0.001, 0.060),
    "rho_min_rot": (math.radians(0.05), math.radians(5.0)),
    "rho_max_rot": (math.radians(0.1), math.radians(10.0)),
    "lam": (1e-9, 1e-1),
}


def config_bounds() -> dict[str, tuple[float, float]]:
    """(low, high) of each panel parameter in SI units, from the config dataclass when it has them."""
    out = dict(_FALLBACK_BOUNDS)
    bounds_of = getattr(OptimizationConfig, "bounds", None)
    if callable(bounds_of):
        out.update({k: tuple(v) for k, v in bounds_of().items() if k in _BY_NAME})
    for f in fields(OptimizationConfig):
        if f.name in _BY_NAME and "bounds" in f.metadata:
            out[f.name] = tuple(f.metadata["bounds"])
    return out


def panel_bounds(parameter: PanelParameter) -> tuple[float, float]:
    """The slider's range in the panel's unit."""
    low, high = config_bounds()[parameter.name]
    if parameter.name == "lam" and low <= 0:
        low = 1e-12
    return round(parameter.to_panel(low), 6), round(parameter.to_panel(high), 6)


def panel_values(config: OptimizationConfig | None = None) -> dict[str, float | str]:
    """The panel's values for a config (default: the dataclass's defaults)."""
    config = config or OptimizationConfig()
    values: dict[str, float | str] = {}
    for p in PANEL_PARAMETERS:
        low, high = panel_bounds(p)
        value = p.to_panel(getattr(config, p.name))
        values[p.name] = round(min(max(value, low), high), 6)
    values["constraint"] = ConstraintType(config.constraint).value
    return values


def panel_config(values: dict, base: OptimizationConfig | None = None) -> OptimizationConfig:
    """The config for the panel's values, or a :class:`ParameterError` in the field's own unit.

    Args:
        values: panel values by config field name (mm, deg, log10 lambda) and ``constraint``.
        base: the config whose other fields (time budget, ...) are kept.

    Raises:
        ParameterError: a value is not a finite number, is out of its range, or rho_max < rho_min.
    """
    checked = {}
    for p in PANEL_PARAMETERS:
        value = values[p.name]
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ParameterError(p.name, f"{p.label} must be a number, got {value!r}") from None
        low, high = panel_bounds(p)
        if not math.isfinite(value) or not low - 1e-9 <= value <= high + 1e-9:
            raise ParameterError(
                p.name, f"{p.label} must be between {p.text(low)} and {p.text(high)}, got {p.text(value)}"
            )
        checked[p.name] = value
    for low_name, high_name in _PAIRS:
        if checked[high_name] < checked[low_name]:
            high, low = _BY_NAME[high_name], _BY_NAME[low_name]
            raise ParameterError(
                high_name,
                f"{high.label.split(' [')[0]} ({high.text(checked[high_name])}) must not be smaller than "
                f"{low.label.split(' [')[0]} ({low.text(checked[low_name])})",
            )
    constraint = values.get("constraint", "cylinder")
    config = {p.name: p.to_config(checked[p.name]) for p in PANEL_PARAMETERS}
    config["constraint"] = constraint
    try:
        base_values = {f.name: getattr(base, f.name) for f in fields(OptimizationConfig)} if base else {}
        return OptimizationConfig(**(base_values | config))
    except TeachingError as error:
        raise ParameterError("constraint", str(error)) from error
