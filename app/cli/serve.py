"""``serve``: start the studio (the same as ``python server.py``)."""

from __future__ import annotations

import argparse

__all__ = ["register"]


def register(sub) -> None:
    """Add the serve subcommand (its options are the server's own, see ``serve --help``)."""
    serve = sub.add_parser("serve", help="start the studio (the same as python server.py)", add_help=False)
    serve.add_argument("rest", nargs=argparse.REMAINDER)
    serve.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Hand over to the server's own command line."""
    from app.server import main as serve_main

    code = serve_main(args.rest)
    if code:
        raise SystemExit(code)
