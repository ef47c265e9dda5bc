"""HTTP request bodies generated from the configuration dataclasses (one source for each default)."""

from __future__ import annotations

import dataclasses
from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, create_model

from app.parameters import ParameterSpec, specs
from app.robot import ExportConfig
from app.splines import OptimizationConfig
from app.splines.config import HTTP_TIME_BUDGET_S, TIME_BUDGET_S

__all__ = ["PLACE_DESCRIPTION", "OptimizeRequest", "checked_number", "request_model"]


class _Body(BaseModel):
    model_config = ConfigDict(populate_by_name=True, extra="forbid")

    def config_values(self) -> dict:
        """The fields by dataclass name, None for those not given."""
        return self.model_dump(by_alias=False)


def request_model(
    name: str, *configs: type, overrides: dict | None = None, highs: dict | None = None
) -> type[BaseModel]:
    """A pydantic model with one optional field per declared parameter of the configs.

    A number is checked against its declared range as the body is read (checked_number), a choice by
    the dataclass itself; both messages name what is valid, and the schema documents it. ``overrides``
    changes defaults and ``highs`` upper bounds, by field name, for this face of the app.
    """
    overrides, highs = overrides or {}, highs or {}
    fields = {}
    for config in configs:
        for spec in specs(config):
            if spec.name in highs:
                spec = dataclasses.replace(spec, high=highs[spec.name])
            default = overrides.get(spec.name, spec.default)
            alias = spec.key if spec.key != spec.name else None
            if spec.choices is None:
                fields[spec.name] = (checked_number(spec, f"default {default}"), Field(None, alias=alias))
                continue
            # A choice is a plain string here: the dataclass's own message lists the valid names.
            description = f"{spec.help}; {' | '.join(spec.choices)}; default {default}"
            field = Field(None, description=description, alias=alias, json_schema_extra={"enum": list(spec.choices)})
            fields[spec.name] = (str | None, field)
    return create_model(name, __base__=_Body, **fields)


def checked_number(spec: ParameterSpec, description: str | None = None) -> Any:
    """An optional number field checked by a declared parameter (None: not given); description is added to
    the spec's help, unit and range.

    A bad value (not a number, NaN, inf, out of range) is refused with the spec's own message, which names
    the valid range, instead of pydantic's; the schema carries the bounds (minimum / exclusiveMinimum, maximum).
    """

    def check(value: Any) -> Any:
        if value is not None:
            spec.check(value)
        return value

    kind = int if spec.whole else float
    unit = f" [{spec.unit}]" if spec.unit else ""
    text = f"{spec.help}{unit}; {spec.range_text() or 'any'}" + (f"; {description}" if description else "")
    return Annotated[kind | None, BeforeValidator(check), Field(description=text, json_schema_extra=spec.json_schema())]


PLACE_DESCRIPTION = (
    "placement of the demonstration in the robot's frame, saved with the recording: [x, y, z] or "
    '[x, y, z, yaw_deg] [m, m, m, deg], {"translation": [x, y, z], "yaw_deg": yaw}, or "x,y,z[,yaw_deg]"'
)

OptimizeRequest = create_model(
    "OptimizeRequest",
    __base__=request_model(
        "OptimizeBody",
        OptimizationConfig,
        ExportConfig,
        overrides={"time_budget_s": HTTP_TIME_BUDGET_S},
        highs={"time_budget_s": TIME_BUDGET_S},  # an HTTP caller waits at most this long
    ),
    place=(list[float] | dict[str, float | list[float]] | str | None, Field(None, description=PLACE_DESCRIPTION)),
)
