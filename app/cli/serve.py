"""``serve``: start the studio (the same as ``python server.py``): the server's command line.

The options are parsed and checked here; app.server.run starts what they ask for.
"""

from __future__ import annotations

import argparse
import sys

from app.cli.options import PORT, OneLineParser, add_parameter_option, warn_no_effect
from app.security import PAGE_PORT, SCENE_PORT
from app.server import SAMPLES, default_recordings_folder
from app.server import run as start

__all__ = ["build_parser", "main", "parse_args", "register"]


def register(sub) -> None:
    """Add the serve subcommand (its options are the server's own, see ``serve --help``)."""
    serve = sub.add_parser("serve", help="start the studio (the same as python server.py)", add_help=False)
    serve.add_argument("rest", nargs=argparse.REMAINDER)
    serve.set_defaults(handler=run)


def run(args: argparse.Namespace) -> None:
    """Hand over to the server's own command line."""
    code = main(args.rest)
    if code:
        raise SystemExit(code)


def build_parser() -> argparse.ArgumentParser:
    """The server's options (``python server.py --help``, ``python -m app serve --help``)."""
    parser = OneLineParser(prog="python server.py", description="Start the teaching studio.")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind both servers to (127.0.0.1)")
    add_parameter_option(parser, PORT, "HTTP port of the page and API", metavar="PORT", default=PAGE_PORT)
    add_parameter_option(
        parser, PORT, "port of the 3D scene", metavar="PORT", dest="viser_port", default=SCENE_PORT, flag="--viser-port"
    )
    parser.add_argument(
        "--recordings",
        default=str(default_recordings_folder()),
        help=f"folder of your recordings and calibration ({default_recordings_folder()})",
    )
    parser.add_argument(
        "--samples", default=str(SAMPLES), help="folder of the bundled, read-only samples (the project's recordings/)"
    )
    parser.add_argument("--no-samples", action="store_true", help="do not list the bundled samples")
    parser.add_argument(
        "--shared-files",
        action="store_true",
        help="write recordings readable by other users too (default: owner only; they are biometric data)",
    )
    parser.add_argument("--no-gui", action="store_true", help="serve the API and page without the 3D scene")
    parser.add_argument(
        "--lsl-scope",
        default="machine",
        metavar="SCOPE",
        help="where live sEMG streams (LSL) are discovered: machine (default: this computer only), link, site, "
        "organization, global, or the path of an lsl_api.cfg",
    )
    return parser


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    return build_parser().parse_args(argv)


def _check_ports(args: argparse.Namespace) -> str | None:
    for name, port in (("--port", args.port), ("--viser-port", args.viser_port)):
        if not 1 <= port <= 65535:
            return f"{name} must be a port number in 1-65535, got {port}"
    if args.port == args.viser_port:
        return "--port and --viser-port must differ"
    return None


def _warn_unused(argv: list[str], args: argparse.Namespace) -> None:
    """Warn of the options that change nothing here: the scene's port without a scene, the samples' folder
    without the samples."""

    def given(flag: str) -> bool:
        return any(a == flag or a.startswith(flag + "=") for a in argv)

    if args.no_gui and given("--viser-port"):
        warn_no_effect(f"--viser-port {args.viser_port}", "--no-gui starts no 3D scene", "leave out --no-gui")
    if args.no_samples and given("--samples"):
        warn_no_effect(f"--samples {args.samples}", "--no-samples lists no samples", "leave out --no-samples")


def main(argv: list[str] | None = None) -> int:
    """``python server.py [options]``: parse and check the options, then start the studio; the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parse_args(argv)
    _warn_unused(argv, args)
    if args.host not in ("127.0.0.1", "localhost", "::1"):
        print(
            f"warning: binding to {args.host}: anyone who can reach this address can use the studio "
            "and read and write its recordings (there is no authentication)",
            file=sys.stderr,
        )
    problem = _check_ports(args)
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    return start(args)
