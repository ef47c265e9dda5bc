"""Reproduction of both papers' tables and figures from the shipped samples and built-in scenarios.

``reproduce(out_dir, quick=False)`` runs everything and writes ``out_dir/index.html`` (self-contained)
and ``out_dir/results.json``; ``python -m app reproduce`` is the command line.
"""

from app.reproduce.comparison import OPERATIONS, build_claims, build_tables, evaluate, resolve
from app.reproduce.paper import PaperValue, paper_values
from app.reproduce.report import COMMAND, default_recordings, reproduce

__all__ = [
    "COMMAND",
    "OPERATIONS",
    "PaperValue",
    "build_claims",
    "build_tables",
    "default_recordings",
    "evaluate",
    "paper_values",
    "reproduce",
    "resolve",
]
