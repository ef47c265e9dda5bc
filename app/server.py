"""Start the studio: the FastAPI app under uvicorn and the viser scene, in one process.

Both bind to 127.0.0.1 unless told otherwise; binding elsewhere prints a warning, because the
studio has no authentication. The bundled sample demonstration, its sEMG calibration and an
optimized spline are loaded at start, so a new user sees a tube and a spline at once.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = "obstacle_course_synthetic"
SAMPLE_CALIBRATION = "mvc_calibration_synthetic_semg.csv"

__all__ = ["main", "parse_args"]


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python server.py", description="Start the teaching studio.")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind both servers to (127.0.0.1)")
    parser.add_argument("--port", type=int, default=8000, help="HTTP port of the page and API (8000)")
    parser.add_argument("--viser-port", type=int, default=8080, help="port of the 3D scene (8080)")
    parser.add_argument("--recordings", default=str(ROOT / "recordings"), help="folder of the recordings")
    parser.add_argument("--no-gui", action="store_true", help="serve the API and page without the 3D scene")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.host not in ("127.0.0.1", "localhost", "::1"):
        print(
            f"warning: binding to {args.host}: anyone who can reach this address can use the studio "
            "and read and write its recordings (there is no authentication)",
            file=sys.stderr,
        )
    for name, port in (("--port", args.port), ("--viser-port", args.viser_port)):
        if not 1 <= port <= 65535:
            print(f"error: {name} must be a port number in 1-65535, got {port}", file=sys.stderr)
            return 2
    if args.port == args.viser_port:
        print("error: --port and --viser-port must differ", file=sys.stderr)
        return 2
    import uvicorn

    from app.api import create_app
    from app.studio import Studio

    start = time.perf_counter()
    studio = Studio.open(args.recordings)
    calibration = Path(args.recordings) / SAMPLE_CALIBRATION
    if calibration.is_file():
        studio.set_calibration_from_semg(calibration.read_text(encoding="utf-8"))
    gui = None
    viser_url = ""
    if not args.no_gui:
        import viser

        from app.gui import StudioGui

        server = viser.ViserServer(host=args.host, port=args.viser_port, label="Teaching studio", verbose=False)
        initial = SAMPLE if SAMPLE in studio.store.ids() else (studio.store.ids() or [None])[0]
        gui = StudioGui(server, studio, initial=initial)
        shown_host = "127.0.0.1" if args.host in ("0.0.0.0", "::") else args.host
        viser_url = f"http://{shown_host}:{args.viser_port}"
    app = create_app(studio, viser_url, scene_state=gui.snapshot if gui else None)
    shown = "127.0.0.1" if args.host in ("0.0.0.0", "::") else args.host
    print(f"Teaching studio ready in {time.perf_counter() - start:.1f} s: open http://{shown}:{args.port}/", flush=True)
    uvicorn.run(app, host=args.host, port=args.port, log_level="warning")
    if gui is not None:
        gui.stop()
    return 0
