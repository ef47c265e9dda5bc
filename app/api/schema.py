"""HTTP request bodies generated from the configuration dataclasses (one source for each default)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, create_model

from app.parameters import specs
from app.robot import ExportConfig
from app.splines import OptimizationConfig

__all__ = ["MAX_HTTP_BUDGET_S", "PLACE_DESCRIPTION", "OptimizeRequest", "request_model"]

MAX_HTTP_BUDGET_S = 60.0  # an HTTP caller waits at most this long
HTTP_DEFAULT_BUDGET_S = 30.0


class _Body(BaseModel):
    model_config = ConfigDict(populate_by_name=True, extra="forbid")

    def config_values(self) -> dict:
        """The fields by dataclass name, None for those not given."""
        return self.model_dump(by_alias=False)


def request_model(name: str, *configs: type, overrides: dict | None = None) -> type[BaseModel]:
    """A pydantic model with one optional field per declared parameter of the configs.

    Bounds are checked by the dataclasses themselves (their messages name the valid range); the
    schema documents them.
    """
    overrides = overrides or {}
    fields = {}
    for config in configs:
        for spec in specs(config):
            default = overrides.get(spec.name, spec.default)
            # A choice is a plain string here: the dataclass's own message lists the valid names.
            kind = str if spec.choices is not None else type(spec.default)
            unit = f" [{spec.unit}]" if spec.unit else ""
            valid = " | ".join(spec.choices) if spec.choices is not None else (spec.range_text() or "any")
            description = f"{spec.help}{unit}; {valid}; default {default}"
            extra = {"enum": list(spec.choices)} if spec.choices is not None else None
            alias = spec.key if spec.key != spec.name else None
            field = Field(None, description=description, alias=alias, json_schema_extra=extra)
            fields[spec.name] = (kind | None, field)
    return create_model(name, __base__=_Body, **fields)


PLACE_DESCRIPTION = (
    "placement of the demonstration in the robot's frame, saved with the recording: [x, y, z] or "
    '[x, y, z, yaw_deg] [m, m, m, deg], {"translation": [x, y, z], "yaw_deg": yaw}, or "x,y,z[,yaw_deg]"'
)

OptimizeRequest = create_model(
    "OptimizeRequest",
    __base__=request_model(
        "OptimizeBody", OptimizationConfig, ExportConfig, overrides={"time_budget_s": HTTP_DEFAULT_BUDGET_S}
    ),
    place=(list[float] | dict[str, float | list[float]] | str | None, Field(None, description=PLACE_DESCRIPTION)),
)
