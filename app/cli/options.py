"""Argument types and the options generated from declared configuration fields."""

from __future__ import annotations

import argparse
import math

from app.errors import InvalidParameterError
from app.parameters import specs

__all__ = ["add_config_options", "add_place_option", "positive_float"]


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def positive_float(text: str) -> float:
    """A finite number > 0."""
    value = _number(text)
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number > 0")
    return value


def _checked(spec):
    def convert(text: str):
        value = text if spec.choices is not None else _number(text)
        if spec.choices is None and isinstance(spec.default, int) and not isinstance(spec.default, bool):
            if value != int(value):
                raise argparse.ArgumentTypeError(f"{text!r} must be a whole number")
            value = int(value)
        try:
            spec.check(value)
        except InvalidParameterError as error:
            raise argparse.ArgumentTypeError(str(error)) from None
        return value

    convert.__name__ = spec.key  # argparse names the type in its messages
    return convert


def add_place_option(parser: argparse.ArgumentParser) -> None:
    """``--place X,Y,Z[,YAW_DEG]``: where the demonstration goes in the robot's frame (parsed by Placement.parse)."""
    parser.add_argument(
        "--place",
        metavar="X,Y,Z[,YAW_DEG]",
        help="place the demonstration in the robot's frame: rotate it by YAW_DEG about z, then move it by X,Y,Z [m]",
    )


def add_config_options(parser: argparse.ArgumentParser, cls: type, skip: tuple[str, ...] = ()) -> None:
    """One option per declared field of a configuration dataclass, with its default, range and unit.

    The parsed value lands under the field's name, so ``cls.from_mapping(vars(args))`` builds it.
    """
    for spec in specs(cls):
        if spec.name in skip:
            continue
        unit = f" [{spec.unit}]" if spec.unit else ""
        shown = f"{spec.default:g}" if isinstance(spec.default, float) else str(spec.default)
        valid = f"; {spec.range_text()}" if spec.range_text() else ""
        kwargs = {"dest": spec.name, "default": None, "help": f"{spec.help}{unit} ({shown}{valid})"}
        if spec.choices is not None:  # checked by the dataclass, whose message lists the valid names
            kwargs |= {"metavar": "|".join(spec.choices)}
        else:
            kwargs |= {"type": _checked(spec), "metavar": (spec.unit or "VALUE").upper()}
        parser.add_argument(spec.flag, **kwargs)
