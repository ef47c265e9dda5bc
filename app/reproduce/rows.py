"""Table rows that a reader can recompute from results.json.

A row names the measured numbers (dotted paths into ``results["measured"]``) and the paper's
numbers (keys of ``results["paper"]``) it is made of, and the operation that combines each side;
a test (or a reader) recomputes every cell from the file.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from app.reproduce.paper import paper_values

__all__ = ["OPERATIONS", "Table", "evaluate", "percent_change", "resolve"]


def percent_change(before: float, after: float) -> float:
    """The change from ``before`` to ``after`` in percent of ``before``: every "change" the report gives."""
    return 100.0 * (after - before) / before


OPERATIONS: dict[str, Callable[..., float]] = {
    "value": lambda a: a,
    "cm": lambda a: 100.0 * a,  # [m] -> [cm]
    "mm": lambda a: 1000.0 * a,  # [m] -> [mm]
    "ms": lambda a: 1000.0 * a,  # [s] -> [ms]
    "percent_change": percent_change,
    "ratio": lambda a, b: a / b,
    "log10_ratio": lambda a, b: math.log10(a / b),
}


def resolve(tree: dict, path: str):
    """The value at a dotted path ("p000.table1.original.pav_torque.3") of nested dicts and lists."""
    node = tree
    for part in path.split("."):
        node = node[int(part)] if isinstance(node, list) else node[part]
    return node


def evaluate(op: str, values: list) -> float | None:
    """Apply a row's operation; None if a value is missing or not finite."""
    if any(v is None or (isinstance(v, float) and not math.isfinite(v)) for v in values):
        return None
    return float(OPERATIONS[op](*values))


class Table:
    """Rows of one table, each built from named measured numbers and the paper's values."""

    def __init__(self, measured: dict, table_id: str, title: str, source: str) -> None:
        self.measured, self.paper = measured, paper_values()
        self.table = {"id": table_id, "title": title, "rows": []}
        self.source = source

    def add(
        self,
        row: str,
        column: str,
        unit: str,
        op: str,
        ours,
        theirs=(),
        note: str = "",
        paper_op: str | None = None,
    ) -> None:
        """One cell: ours from the measured paths by ``op``, the paper's from its keys by ``paper_op``
        (``op`` unless given: a printed change is read as printed, not recomputed from rounded entries)."""
        paper_op = paper_op or op
        ours_value = evaluate(op, [resolve(self.measured, path) for path in ours])
        paper_value = evaluate(paper_op, [self.paper[key].value for key in theirs]) if theirs else None
        self.table["rows"].append(
            {
                "table": self.source,
                "row": row,
                "column": column,
                "unit": unit,
                "op": op,
                "paper_op": paper_op,
                "ours_from": list(ours),
                "paper_from": list(theirs),
                "ours": ours_value,
                "paper": paper_value,
                "note": note,
            }
        )
