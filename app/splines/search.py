"""The first stage of paper 000 Alg. 1: the smallest N whose approximating spline is feasible.

Feasibility of the lambda = 0 spline is not monotone in N (paper 000 Fig. 5), so the search scans
N upwards from the start value and stops at the first feasible one: the smallest N whose
least-squares fit is feasible (the constrained problem itself may be feasible with fewer).
The least-squares fits depend on the samples only, not on rho or lambda, so a
:class:`FitCache` keeps them: when only the tolerance limits move (the live sliders), the scan
re-reads cached deviations instead of refitting.
"""

from __future__ import annotations

import hashlib
import os
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from app.errors import BudgetExceededError, InfeasibleError
from app.splines.smoothing import SplineFitProblem

__all__ = ["FitCache", "SearchResult", "minimum_control_points"]

_SINGULAR = object()


class FitCache:
    """Least-squares (lambda = 0) fits of one set of samples, for every N tried so far.

    Args:
        u: Shape (n + 1,), sample parameters in [0, 1].
        points: Shape (n + 1, d), samples q_j.
        weights: Shape (n + 1,), w_j.
        degree: p.
        memory_limit_bytes: deviations are kept per N up to this many bytes; beyond it only the
            control points are kept and the deviations are re-evaluated when needed.
    """

    def __init__(
        self,
        u: np.ndarray,
        points: np.ndarray,
        weights: np.ndarray,
        degree: int = 3,
        memory_limit_bytes: int = 256 * 2**20,
    ) -> None:
        self.u, self.points, self.weights, self.degree = u, points, weights, degree
        self.key = fit_key(u, points, weights, degree)
        self._control_points: dict[int, object] = {}
        self._deviations: dict[int, np.ndarray] = {}
        self._problems: OrderedDict[int, SplineFitProblem] = OrderedDict()
        self._memory_limit = memory_limit_bytes
        self._memory = 0
        self._lock = threading.Lock()
        self.lock = threading.RLock()  # held by the optimization using these fits (optimizer.py)

    @property
    def n_samples(self) -> int:
        """n + 1."""
        return self.points.shape[0]

    def problem(self, n_control_points: int) -> SplineFitProblem:
        """The fit data at this N (the few most recent are kept)."""
        with self._lock:
            problem = self._problems.get(n_control_points)
            if problem is not None:
                self._problems.move_to_end(n_control_points)
                return problem
        problem = SplineFitProblem(self.u, self.points, self.weights, n_control_points, self.degree)
        with self._lock:
            self._problems[n_control_points] = problem
            while len(self._problems) > 3:
                self._problems.popitem(last=False)
        return problem

    def approximating(self, n_control_points: int) -> np.ndarray | None:
        """Shape (N + 1, d), the lambda = 0 control points, or None if the fit is singular."""
        cached = self._control_points.get(n_control_points)
        if cached is None:
            self._fit(n_control_points)
            cached = self._control_points[n_control_points]
        return None if cached is _SINGULAR else cached

    def deviations(self, n_control_points: int) -> np.ndarray | None:
        """Shape (n + 1, d), s(u_j) - q_j of the approximating spline, or None if singular."""
        dev = self._deviations.get(n_control_points)
        if dev is not None:
            return dev
        cached = self._control_points.get(n_control_points)
        if cached is None:
            return self._fit(n_control_points)
        if cached is _SINGULAR:
            return None
        return self._keep(n_control_points, self.problem(n_control_points).deviations(cached))

    def _fit(self, n_control_points: int) -> np.ndarray | None:
        # Thread-safe: the search fits two values of N at once (numpy releases the GIL).
        problem = SplineFitProblem(self.u, self.points, self.weights, n_control_points, self.degree)
        try:
            control_points = problem.solve(0.0)
        except np.linalg.LinAlgError:
            self._control_points[n_control_points] = _SINGULAR
            return None
        self._control_points[n_control_points] = control_points
        return self._keep(n_control_points, problem.deviations(control_points))

    def _keep(self, n_control_points: int, dev: np.ndarray) -> np.ndarray:
        with self._lock:
            if self._memory + dev.nbytes <= self._memory_limit and n_control_points not in self._deviations:
                self._deviations[n_control_points] = dev
                self._memory += dev.nbytes
        return dev


def fit_key(u: np.ndarray, points: np.ndarray, weights: np.ndarray, degree: int) -> str:
    """A digest of the samples a fit depends on (to know when a cache still applies)."""
    digest = hashlib.blake2b(digest_size=16)
    for array in (u, points, weights):
        digest.update(np.ascontiguousarray(array, dtype=float).tobytes())
    digest.update(str(degree).encode())
    return digest.hexdigest()


@dataclass(frozen=True)
class SearchResult:
    """Outcome of the minimum-N search.

    Attributes:
        n_control_points: N + 1 of the smallest feasible approximating spline.
        control_points: Shape (N + 1, d), that spline (the warm start of the second stage).
        max_violation_ratio: its largest deviation / rho, <= 1.
        n_tried: how many values of N were checked.
        seconds: wall time of the search.
    """

    n_control_points: int
    control_points: np.ndarray
    max_violation_ratio: float
    n_tried: int
    seconds: float


def minimum_control_points(
    cache: FitCache,
    ratios: Callable[[np.ndarray], np.ndarray],
    tolerance_of: Callable[[int], str],
    n_start: int = 3,
    deadline: float | None = None,
) -> SearchResult:
    """Scan N = n_start, n_start + 1, ... until the approximating spline meets every constraint.

    Args:
        cache: the least-squares fits of the samples.
        ratios: maps deviations, shape (n + 1, d), to violation ratios, shape (n + 1,).
        tolerance_of: describes sample j's tolerance for error messages.
        n_start: the first N (N + 1 control points), at least the degree.
        deadline: time.perf_counter() value after which the search gives up.

    Raises:
        InfeasibleError: no N up to the number of samples is feasible.
        BudgetExceededError: the deadline passed first.
    """
    start = time.perf_counter()
    n_max = cache.n_samples - 1
    best: tuple[float, int, int] | None = None  # (max ratio, N, worst sample)
    n_tried = 0
    workers = max(1, min(_WORKERS, n_max))
    candidates = range(max(n_start, cache.degree), n_max + 1)
    with ThreadPoolExecutor(workers) if workers > 1 else _Inline() as pool:
        # Fit `workers` consecutive values of N at once, then read them in increasing order: the
        # first feasible one is the answer, exactly as in a sequential scan.
        for first in range(0, len(candidates), workers):
            batch = candidates[first : first + workers]
            results = list(pool.map(lambda n: _check(cache, ratios, n), batch))
            for n, outcome in zip(batch, results, strict=True):
                n_tried += 1
                if outcome is None:
                    continue
                ratio, worst = outcome
                if ratio <= 1.0:
                    return SearchResult(n + 1, cache.approximating(n + 1), ratio, n_tried, time.perf_counter() - start)
                if best is None or ratio < best[0]:
                    best = (ratio, n, worst)
            if deadline is not None and time.perf_counter() > deadline:
                where = (
                    f"; the closest was N = {best[1]}, off by {best[0]:.3g}x at sample {best[2]} "
                    f"({tolerance_of(best[2])})"
                    if best
                    else ""
                )
                raise BudgetExceededError(
                    f"the minimum-N search ran out of its time budget after N = {batch[-1]} of at most {n_max}"
                    f"{where}; raise the tolerances or the time budget"
                )
    if best is None:
        raise InfeasibleError("no number of control points gives a well-posed fit of these samples")
    ratio, n, worst = best
    raise InfeasibleError(
        f"no spline with up to {n_max + 1} control points meets every tolerance: the closest "
        f"(N = {n}) misses sample {worst} ({tolerance_of(worst)}) by a factor {ratio:.3g}; "
        "raise rho_min or check that sample"
    )


_WORKERS = min(2, os.cpu_count() or 1)


def _check(cache: FitCache, ratios: Callable[[np.ndarray], np.ndarray], n: int) -> tuple[float, int] | None:
    dev = cache.deviations(n + 1)
    if dev is None:
        return None
    r = ratios(dev)
    worst = int(np.argmax(r))
    return float(r[worst]), worst


class _Inline:
    """A stand-in for an executor on one core."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def map(self, fn, items):
        return map(fn, items)
