"""How an optimized path is exported for the robot: time law, speed, placement, rate, joints.

``time_law`` and ``speed`` are declared parameters (app.parameters): the command line
(``--time-law``, ``--speed``), the HTTP optimize body and ``GET /api/config`` read them from here.
The placement is a value of its own (``--place X,Y,Z[,YAW_DEG]``, ``"place"`` in a request).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from app.parameters import check_bounds, parameter, specs
from app.robot.limits import PANDA_LIMITS
from app.robot.placement import Placement
from app.robot.timing import DEFAULT_SPEED, TIME_LAWS, TimeLawName, time_law_name
from app.splines import RATE

__all__ = ["ExportConfig"]


@dataclass(frozen=True)
class ExportConfig:
    """How to export an optimized path.

    Attributes:
        time_law: demonstration | scaled | time-optimal | constant-speed.
        speed: tool speed of the constant-speed law [m/s].
        placement: where the demonstration goes in the robot's frame.
        rate_hz: sample rate of the export [Hz]; None: the demonstration's own samples under the
            demonstration law, the demonstration's mean rate under the others.
        joints: compute the joint trajectory (False: Cartesian only, joint ratios unknown).
    """

    time_law: TimeLawName | str = parameter(
        TimeLawName.DEMONSTRATION, "time law of the exported trajectory", choices=TIME_LAWS
    )
    speed: float = parameter(
        DEFAULT_SPEED, "tool speed of the constant-speed time law", unit="m/s", low=0.0, low_open=True,
        high=PANDA_LIMITS.translation[0],
    )  # fmt: skip
    placement: Placement = field(default_factory=Placement)
    rate_hz: float | None = None
    joints: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "time_law", time_law_name(self.time_law))
        object.__setattr__(self, "placement", Placement.from_value(self.placement))
        check_bounds(self)
        object.__setattr__(self, "speed", float(self.speed))
        if self.rate_hz is not None:
            RATE.check(self.rate_hz)
            object.__setattr__(self, "rate_hz", float(self.rate_hz))

    @classmethod
    def from_mapping(cls, values, **overrides) -> ExportConfig:
        """From parsed options or a request body: ``time_law``, ``speed``, ``place`` (or ``placement``);
        unknown keys are ignored, None means the default; overrides (rate_hz, joints, ...) win."""
        values = dict(values)
        chosen = {}
        for spec in specs(cls):
            value = values.get(spec.name, values.get(spec.key))
            if value is not None:
                chosen[spec.name] = value
        place = values.get("place", values.get("placement"))
        if place is not None:
            chosen["placement"] = Placement.from_value(place)
        chosen |= {k: v for k, v in overrides.items() if v is not None}
        return cls(**chosen)

    def with_placement(self, placement: Placement | None) -> ExportConfig:
        """The same export at another placement (None: unchanged)."""
        if placement is None:
            return self
        return ExportConfig(self.time_law, self.speed, placement, self.rate_hz, self.joints)

    def describe(self) -> dict:
        """The options as JSON (the report's ``export`` object)."""
        return {
            "time_law": self.time_law.value,
            "speed": self.speed,
            "place": self.placement.to_dict(),
            "rate": self.rate_hz,
            "joints": self.joints,
        }
