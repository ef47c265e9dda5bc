"""The command line: ``python -m app SUBCOMMAND`` (docs/cli.md).

Each subcommand is one module with ``register(subparsers)``, which adds its parser and sets its
handler; a new subcommand is a new module listed in COMMANDS. Every handler raises the project's
own exceptions, which :func:`main` prints as one line on stderr with exit status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from app.cli.options import OneLineParser
from app.errors import TeachingError

__all__ = ["COMMANDS", "build_parser", "main"]

COMMANDS = ("optimize", "execute", "calibrate", "stiffness", "semg-stream", "guide", "reproduce", "robot-sim", "serve")


def build_parser() -> argparse.ArgumentParser:
    """The parser of every subcommand."""
    parser = OneLineParser(
        prog="python -m app",
        description="Programming by demonstration with an sEMG accuracy channel (paper 000, 001).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="SUBCOMMAND", parser_class=OneLineParser)
    for name in COMMANDS:
        importlib.import_module(f"app.cli.{name.replace('-', '_')}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["serve"]:  # the server parses its own options (and its own --help)
        from app.cli.serve import main as serve_main

        return serve_main(argv[1:])
    args = build_parser().parse_args(argv)
    try:
        args.handler(args)
    except TeachingError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"error: {error.filename or ''}: {error.strerror}", file=sys.stderr)
        return 2
    return 0
