"""Start the studio: the FastAPI app under uvicorn and the viser scene, in one process.

Its command line (``python server.py --help``, ``python -m app serve``) is app.cli.serve; :func:`run`
starts what the parsed options ask for. Both bind to 127.0.0.1 unless told otherwise; binding
elsewhere prints a warning, because the studio has no authentication. Both answer only requests
addressed to the studio and accept changes only from its own pages (app/security.py). The bundled
sample demonstration, its sEMG calibration and an optimized spline are loaded at start, so a new
user sees a tube and a spline at once. What users record goes to their own folder
(``--recordings``, by default outside the checkout); the bundled samples are read-only.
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

__all__ = ["SAMPLES", "default_recordings_folder", "run"]


def default_recordings_folder() -> Path:
    """Where the user's recordings go: $EMG_STUDIO_HOME, else $XDG_DATA_HOME/emg-teaching-studio/recordings."""
    if os.environ.get("EMG_STUDIO_HOME"):
        return Path(os.environ["EMG_STUDIO_HOME"]) / "recordings"
    data = Path(os.environ.get("XDG_DATA_HOME") or Path.home() / ".local" / "share")
    return data / "emg-teaching-studio" / "recordings"


def run(args: argparse.Namespace) -> int:
    """Start the studio as the parsed options of app.cli.serve ask; returns the exit status when it stops.

    Args:
        args: host, port, viser_port, recordings, samples, no_samples, shared_files, no_gui, lsl_scope.
    """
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
