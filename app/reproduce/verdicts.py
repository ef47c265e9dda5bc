"""Verdicts: the tests a claim passes or fails, and the claim record the report prints.

Every test here can fail: a claimed difference needs a strict inequality with a margin (a tie is
not a difference), and a claim that holds by construction of our synthetic data is marked
``NOT_TESTABLE`` instead of being tested.
"""

from __future__ import annotations

import math

__all__ = [
    "MARGIN",
    "NOT_REPRODUCED",
    "NOT_TESTABLE",
    "PARTLY",
    "REPRODUCED",
    "VERDICTS",
    "claim",
    "differs_by",
    "ordered_steps",
    "order_verdict",
    "within_points",
]

REPRODUCED, PARTLY, NOT_REPRODUCED = "reproduced", "partly", "not reproduced"
NOT_TESTABLE = "not testable in simulation"
VERDICTS = (REPRODUCED, PARTLY, NOT_REPRODUCED, NOT_TESTABLE)
MARGIN = 0.05  # a claimed "larger" or "smaller" needs at least 5 % between the two values


def differs_by(larger: float, smaller: float, margin: float = MARGIN) -> bool:
    """Whether ``larger`` exceeds ``smaller`` by at least ``margin`` of |smaller| (False on NaN or None)."""
    if larger is None or smaller is None or not (math.isfinite(larger) and math.isfinite(smaller)):
        return False
    return larger > smaller + margin * abs(smaller)


def ordered_steps(values: list[float], increasing: bool, margin: float = MARGIN) -> list[bool]:
    """For each neighbouring pair, whether it moves the claimed way by at least ``margin``."""
    pairs = zip(values, values[1:], strict=False)
    return [differs_by(b, a, margin) if increasing else differs_by(a, b, margin) for a, b in pairs]


def order_verdict(values: list[float], increasing: bool, margin: float = MARGIN) -> str:
    """reproduced if every step moves the claimed way by the margin, partly if some do, else not."""
    steps = ordered_steps(values, increasing, margin)
    if steps and all(steps):
        return REPRODUCED
    return PARTLY if any(steps) else NOT_REPRODUCED


def within_points(ours: list[float], theirs: list[float], points: float) -> list[bool]:
    """Per entry, whether two percentages are within ``points`` percentage points."""
    return [abs(a - b) <= points for a, b in zip(ours, theirs, strict=True)]


def claim(
    paper: str,
    source: str,
    quote: str,
    check: str,
    verdict: str,
    evidence: str,
    explanation: str,
) -> dict:
    """One claim of a paper with our verdict.

    Args:
        paper: "000" or "001".
        source: where the paper says it ("Sec. VI-B, Table III").
        quote: the paper's words, verbatim (the test compares it with the paper's text).
        check: what we test, with its thresholds.
        verdict: one of VERDICTS.
        evidence: our numbers.
        explanation: one or two sentences: why the verdict, and what differs from the paper.
    """
    if verdict not in VERDICTS:
        raise ValueError(f"verdict {verdict!r} is not one of {', '.join(VERDICTS)}")
    return {
        "paper": paper,
        "source": source,
        "quote": quote,
        "check": check,
        "verdict": verdict,
        "evidence": evidence,
        "explanation": explanation,
    }
