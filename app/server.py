"""Start the studio: the FastAPI app under uvicorn and the viser scene, in one process.

Both bind to 127.0.0.1 unless told otherwise; binding elsewhere prints a warning, because the
studio has no authentication. Both answer only requests addressed to the studio and accept
changes only from its own pages (app/security.py). The bundled sample demonstration, its sEMG
calibration and an optimized spline are loaded at start, so a new user sees a tube and a spline at
once. What users record goes to their own folder (``--recordings``, by default outside the
checkout); the bundled samples are read-only.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "recordings"
SAMPLE = "obstacle_course_synthetic"
SAMPLE_CALIBRATION = "mvc_calibration_synthetic_semg.csv"

__all__ = ["build_parser", "default_recordings_folder", "main", "parse_args"]


def default_recordings_folder() -> Path:
    """Where the user's recordings go: $EMG_STUDIO_HOME, else $XDG_DATA_HOME/emg-teaching-studio/recordings."""
    if os.environ.get("EMG_STUDIO_HOME"):
        return Path(os.environ["EMG_STUDIO_HOME"]) / "recordings"
    data = Path(os.environ.get("XDG_DATA_HOME") or Path.home() / ".local" / "share")
    return data / "emg-teaching-studio" / "recordings"


def build_parser() -> argparse.ArgumentParser:
    """The server's options (``python server.py --help``, ``python -m app serve --help``)."""
    from app.cli.options import PORT, OneLineParser, add_parameter_option

    parser = OneLineParser(prog="python server.py", description="Start the teaching studio.")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind both servers to (127.0.0.1)")
    add_parameter_option(parser, PORT, "HTTP port of the page and API", metavar="PORT", default=8000)
    add_parameter_option(
        parser, PORT, "port of the 3D scene", metavar="PORT", dest="viser_port", default=8080, flag="--viser-port"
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
    from app.cli.options import warn_no_effect

    def given(flag: str) -> bool:
        return any(a == flag or a.startswith(flag + "=") for a in argv)

    if args.no_gui and given("--viser-port"):
        warn_no_effect(f"--viser-port {args.viser_port}", "--no-gui starts no 3D scene", "leave out --no-gui")
    if args.no_samples and given("--samples"):
        warn_no_effect(f"--samples {args.samples}", "--no-samples lists no samples", "leave out --no-samples")


def main(argv: list[str] | None = None) -> int:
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
    from app.lsl import StreamScopeError, set_scope

    try:
        set_scope(args.lsl_scope)  # before anything discovers or opens an LSL stream
    except StreamScopeError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    import uvicorn

    from app.api import create_app
    from app.security import OriginPolicy
    from app.studio import Studio

    start = time.perf_counter()
    samples = None if args.no_samples else args.samples
    studio = Studio.open(args.recordings, samples, private=not args.shared_files)
    bundled_calibration = Path(args.samples) / SAMPLE_CALIBRATION
    if studio.calibration is None and bundled_calibration.is_file():
        studio.set_calibration_from_semg(bundled_calibration.read_text(encoding="utf-8"), persist=False)
    policy = OriginPolicy.for_server(args.host, (args.port, args.viser_port))
    gui = None
    viser_url = ""
    shown = "127.0.0.1" if args.host in ("0.0.0.0", "::") else args.host
    if not args.no_gui:
        from app.gui import StudioGui
        from app.viser_guard import guarded_viser_server

        server = guarded_viser_server(
            policy, host=args.host, port=args.viser_port, label="Teaching studio", verbose=False
        )
        if server.get_port() != args.viser_port:
            server.stop()
            print(f"error: --viser-port {args.viser_port} is in use; choose another port", file=sys.stderr)
            return 2
        ids = studio.store.ids()
        initial = SAMPLE if SAMPLE in ids else (ids or [None])[0]
        gui = StudioGui(server, studio, initial=initial)
        viser_url = f"http://{shown}:{server.get_port()}"
    app = create_app(studio, viser_url, scene_state=gui.snapshot if gui else None, policy=policy)
    print(f"Teaching studio ready in {time.perf_counter() - start:.1f} s: open http://{shown}:{args.port}/", flush=True)
    # An open page keeps an event stream open: give it 2 s, not forever, when the studio stops.
    uvicorn.run(app, host=args.host, port=args.port, log_level="warning", timeout_graceful_shutdown=2)
    if gui is not None:
        gui.stop()
    studio.live.close()
    return 0
