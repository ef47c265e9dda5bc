"""One command for both papers: run, compare, draw, write DIR/index.html and DIR/results.json."""

from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from app.reproduce.claims_000 import claims_000
from app.reproduce.claims_001 import claims_001
from app.reproduce.demonstration_runs import recordings_read, run_paper_000
from app.reproduce.guidance_runs import collect_paper_001, submit_paper_001
from app.reproduce.html import render_html
from app.reproduce.paper import paper_values
from app.reproduce.provenance import provenance
from app.reproduce.tables_000 import tables_000
from app.reproduce.tables_001 import tables_001

__all__ = ["COMMAND", "build_claims", "build_tables", "default_recordings", "reproduce"]

COMMAND = "python -m app reproduce"


def default_recordings() -> Path:
    """The shipped samples folder (recordings/ next to the package)."""
    return Path(__file__).resolve().parents[2] / "recordings"


def build_tables(measured: dict) -> list[dict]:
    """Every ours-vs-paper table of the report, each with its note on how ours differ."""
    return tables_000(measured) + tables_001(measured)


def build_claims(measured: dict) -> list[dict]:
    """Each claim of both papers that the report addresses, with its verdict and why."""
    return claims_000(measured) + claims_001(measured)


def reproduce(out_dir: str | Path, quick: bool = False, recordings: str | Path | None = None) -> dict:
    """Reproduce both papers' tables and figures that a simulation can address.

    The paper 001 runs go to a process pool first; paper 000 runs in this process meanwhile.

    Args:
        out_dir: folder to write ``index.html`` and ``results.json`` to (created if missing).
        quick: a reduced run (shorter guidance runs, one simulated user, fewer tolerance levels).
        recordings: the samples folder; the shipped ``recordings/`` by default.

    Returns:
        The results, as written to results.json.
    """
    from app.io import atomic_write_text, json_ready, write_json

    start = time.perf_counter()
    folder = Path(recordings) if recordings is not None else default_recordings()
    workers = max(1, min(2, os.cpu_count() or 1))
    with ProcessPoolExecutor(max_workers=workers) as pool:
        pending = submit_paper_001(pool, quick)
        measured_000, series_000 = run_paper_000(folder, quick)
        measured_001, series_001 = collect_paper_001(pending)
    measured = json_ready({"p000": measured_000, "p001": measured_001})
    results = {
        "command": COMMAND + (" --quick" if quick else ""),
        "quick": bool(quick),
        "measured": measured,
        "paper": {key: value._asdict() for key, value in paper_values().items()},
        "tables": json_ready(build_tables(measured)),
        "claims": json_ready(build_claims(measured)),
    }
    from app.reproduce.figures import render_figures  # matplotlib, and its backend switch, only when drawing

    figures = render_figures({"p000": series_000, "p001": series_001}, measured)
    results["figures"] = [{"id": f["id"], "title": f["title"], "caption": f["caption"]} for f in figures]
    results["runtime_s"] = time.perf_counter() - start
    results["provenance"] = provenance(recordings_read(folder))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "results.json", results)
    atomic_write_text(out / "index.html", render_html(results, figures))
    return results
