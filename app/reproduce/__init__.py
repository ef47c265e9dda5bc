"""Reproduction of both papers' tables and figures from the shipped samples and built-in scenarios.

``reproduce(out_dir, quick=False)`` runs everything and writes ``out_dir/index.html`` (self-contained)
and ``out_dir/results.json``; ``python -m app reproduce`` is the command line.
"""

from app.reproduce.paper import PaperValue, paper_values
from app.reproduce.provenance import changed_files, git_changes, provenance
from app.reproduce.report import COMMAND, build_claims, build_tables, default_recordings, reproduce
from app.reproduce.rows import OPERATIONS, evaluate, percent_change, resolve
from app.reproduce.verdicts import VERDICTS

__all__ = [
    "COMMAND",
    "OPERATIONS",
    "VERDICTS",
    "PaperValue",
    "build_claims",
    "build_tables",
    "changed_files",
    "default_recordings",
    "evaluate",
    "git_changes",
    "paper_values",
    "percent_change",
    "provenance",
    "reproduce",
    "resolve",
]
