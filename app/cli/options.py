"""Argument types and the options generated from declared parameters (app.parameters).

Every bounded option is declared as a :class:`~app.parameters.ParameterSpec`, so that its ``--help``
names the valid range and a bad value is refused with the same message as over HTTP.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

from app.errors import InvalidParameterError
from app.parameters import ParameterSpec, parse_number, spec_of, specs
from app.security import PAGE_PORT
from app.semg.filters import EmgChainConfig

__all__ = [
    "MAINS",
    "PORT",
    "OneLineParser",
    "SEMG_RATE",
    "add_config_options",
    "add_parameter_option",
    "add_place_option",
    "checked",
    "given",
    "warn_no_effect",
]

SEMG_RATE = dataclasses.replace(  # the chain's declared rate range, for a file that does not carry its times
    spec_of(EmgChainConfig, "rate_hz"), name="semg_rate", key="semg_rate", default=None,
    help="rate of an sEMG file without a t column", flag="--semg-rate",
)  # fmt: skip
MAINS = dataclasses.replace(spec_of(EmgChainConfig, "mains_hz"), key="mains", flag="--mains")  # 50 | 60 Hz
PORT = ParameterSpec(name="port", default=PAGE_PORT, help="a TCP port", low=1, high=65535)


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr, as for every other failure."""

    def error(self, message: str):
        self.exit(2, f"error: {self.prog}: {message} (see --help)\n")


def checked(spec: ParameterSpec):
    """The argparse type of a declared parameter: its value, or its message (with the valid range)."""

    def convert(text: str):
        if spec.choices is not None and not spec.numeric:
            value = text
        else:
            try:
                value = parse_number(text)  # strict: "1_0" is not 10
            except ValueError:
                value = text  # spec.check says what was expected
        try:
            spec.check(value)
        except InvalidParameterError as error:
            raise argparse.ArgumentTypeError(str(error)) from None
        return int(value) if spec.whole else float(value) if spec.numeric else value

    convert.__name__ = spec.key  # argparse names the type in its messages
    convert.spec = spec  # what --help shows, and what the tests check it shows
    return convert


def _help(spec: ParameterSpec, text: str | None, default, default_text: str | None) -> str:
    """The option's help: its text, unit, default and valid range, e.g. ``tolerance [m] (0.005; in [1e-05, 1] m)``."""
    unit = f" [{spec.unit}]" if spec.unit else ""
    default = spec.default if default is None else default
    if default_text is None and default is not None:
        default_text = f"{default:g}" if isinstance(default, float) else str(default)
    shown = [default_text] if default_text else []
    shown += [spec.range_text()] if (spec.choices is None or spec.numeric) and spec.range_text() else []
    return f"{text or spec.help}{unit}" + (f" ({'; '.join(shown)})" if shown else "")


def add_parameter_option(
    parser: argparse.ArgumentParser,
    spec: ParameterSpec,
    help: str | None = None,
    metavar: str | None = None,
    dest: str | None = None,
    default=None,
    default_text: str | None = None,
    flag: str | None = None,
) -> None:
    """An option for one declared parameter; its help always ends with the default and the valid range.

    Args:
        help: the text before the unit, default and range (the spec's own help when None).
        metavar, dest: as argparse's (default: the unit in capitals, the spec's name).
        default: what argparse stores when the option is absent (None: absent, so the caller can tell).
        default_text: what the help says the default is (default: ``default``, else the spec's).
        flag: the option's name (default: the spec's flag).
    """
    kwargs = {"dest": dest or spec.name, "default": default, "help": _help(spec, help, default, default_text)}
    if spec.choices is not None and not spec.numeric:  # checked by the dataclass, whose message lists the names
        kwargs |= {"metavar": metavar or "|".join(spec.choices)}
    elif spec.choices is not None:  # a number among a few (mains 50 | 60 Hz): checked here, stored as a float
        kwargs |= {"type": checked(spec), "metavar": metavar or "|".join(spec.choices)}
    else:
        kwargs |= {"type": checked(spec), "metavar": metavar or (spec.unit or "VALUE").upper()}
    parser.add_argument(flag or spec.flag, **kwargs)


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
        if spec.name not in skip:
            add_parameter_option(parser, spec)


def given(args: argparse.Namespace, *names: str) -> list[str]:
    """The options among ``names`` (dests) that were given on the command line, as their flags."""
    out = []
    for name in names:
        value = getattr(args, name, None)
        if value is not None and value is not False:
            out.append("--" + name.replace("_", "-"))
    return out


def warn_no_effect(options: list[str] | str, why: str, fix: str) -> None:
    """One line on stderr: ``warning: OPTION has no effect: WHY; FIX``."""
    options = [options] if isinstance(options, str) else options
    if options:
        verb = "has" if len(options) == 1 else "have"
        print(f"warning: {', '.join(options)} {verb} no effect: {why}; {fix}", file=sys.stderr)
