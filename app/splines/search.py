"""The first stage of paper 000 Alg. 1: the first N whose least-squares spline meets every constraint.

Feasibility of the lambda = 0 spline is not monotone in N (paper 000 Fig. 5), so the search scans
N upwards from the start value and stops at the first N whose least-squares fit meets every
constraint. That is Alg. 1's N, a sufficient size: the constrained problem itself is often
feasible with far fewer control points (see :mod:`app.splines.minimal`).

The least-squares fits depend on the samples only, not on rho or lambda, so a :class:`FitCache`
keeps them with, per N, a few *witness* samples where the fit came closest to (or beyond) its
tolerance. Every N below the answer must be shown infeasible, and one violated sample suffices:
the witnesses are checked first (a few ratios instead of 57,000), then a sparse subset of the
samples, and only an N that passes both is evaluated at every sample. The answer is exactly the
sequential scan's; moving a slider re-reads the witnesses instead of refitting.
"""

from __future__ import annotations

import hashlib
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from app.errors import BudgetExceededError, InfeasibleError
from app.splines.bspline import clamped_uniform_knots
from app.splines.constraints import SampleConstraints
from app.splines.moments import BinnedMoments
from app.splines.smoothing import SplineFitProblem, basis_rows, combine_rows

__all__ = ["FitCache", "SearchResult", "paper_control_points"]

_SINGULAR = object()
_WITNESSES = 16  # samples kept per N: the fit's worst under the last constraints checked
_COARSE = 256  # the first subset checked (with the previous N's witnesses): every 256th sample
_STRIDE = 16  # the sparse subset checked before a full evaluation: every 16th sample


class FitCache:
    """Least-squares (lambda = 0) fits of one set of samples, for every N tried so far.

    Args:
        u: Shape (n + 1,), sample parameters in [0, 1].
        points: Shape (n + 1, d), samples q_j.
        weights: Shape (n + 1,), w_j.
        degree: p.
        kept_problems: how many built :class:`SplineFitProblem` (basis at every sample) to keep.
    """

    def __init__(
        self,
        u: np.ndarray,
        points: np.ndarray,
        weights: np.ndarray,
        degree: int = 3,
        kept_problems: int = 4,
    ) -> None:
        self.u, self.points, self.weights, self.degree = u, points, weights, degree
        self.key = fit_key(u, points, weights, degree)
        self._control_points: dict[int, object] = {}
        self._eigenvalues: dict[int, float] = {}  # N + 1 -> mu_min of the interior normal matrix
        self._bands: dict[int, np.ndarray] = {}  # N + 1 -> that matrix, (p + 1, N - 1) banded
        self._witnesses: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # N + 1 -> (samples, deviations)
        self._stack: dict | None = None  # witness_stack's results until the witnesses change
        self._problems: OrderedDict[int, SplineFitProblem] = OrderedDict()
        self._kept = kept_problems
        self._lock = threading.Lock()
        self.lock = threading.RLock()  # held by the optimization using these fits (optimizer.py)
        self.memo: dict = {}  # data derived from the samples alone (tangents), kept with the fits
        self._moments: BinnedMoments | None = None
        self._binned = BinnedMoments.applies(u, degree)

    @property
    def moments(self) -> BinnedMoments | None:
        """The samples' binned power sums, from which every N's normal equations follow (None where
        they do not apply: another degree than 3, or unsorted u)."""
        if not self._binned:
            return None
        with self._lock:
            if self._moments is None:
                self._moments = BinnedMoments.of(self.u, self.weights, self.points)
            return self._moments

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
        problem = SplineFitProblem(self.u, self.points, self.weights, n_control_points, self.degree, self.moments)
        self._keep_problem(problem)
        return problem

    def _keep_problem(self, problem: SplineFitProblem) -> None:
        with self._lock:
            self._problems[problem.n_control_points] = problem
            self._problems.move_to_end(problem.n_control_points)
            while len(self._problems) > self._kept:
                self._problems.popitem(last=False)

    def approximating(self, n_control_points: int) -> np.ndarray | None:
        """Shape (N + 1, d), the lambda = 0 control points, or None if the fit is singular."""
        cached = self._control_points.get(n_control_points)
        if cached is None:
            self.fit(n_control_points)
            cached = self._control_points[n_control_points]
        return None if cached is _SINGULAR else cached

    def is_fitted(self, n_control_points: int) -> bool:
        """The least-squares fit at this N is known (possibly singular)."""
        return n_control_points in self._control_points

    def fit(self, n_control_points: int) -> SplineFitProblem:
        """Fit at this N (thread-safe) and return its data."""
        problem = self.problem(n_control_points)
        if n_control_points not in self._control_points:
            try:
                control_points = problem.solve(0.0)
            except np.linalg.LinAlgError:
                control_points = _SINGULAR
            with self._lock:
                self._control_points[n_control_points] = control_points
                self._bands[n_control_points] = problem.interior_system(0.0)[0]
        return problem

    def smallest_eigenvalue(self, n_control_points: int) -> float:
        """mu_min of B_I^T W B_I at this N (kept: the minimal search needs it for every N)."""
        value = self._eigenvalues.get(n_control_points)
        if value is None:
            band = self._bands.get(n_control_points)
            if band is None:
                self.fit(n_control_points)
                band = self._bands.get(n_control_points, self.problem(n_control_points).interior_system(0.0)[0])
            try:
                value = float(scipy.linalg.eigvals_banded(band, select="i", select_range=(0, 0), check_finite=False)[0])
            except np.linalg.LinAlgError:
                value = 0.0
            self._eigenvalues[n_control_points] = value
        return value

    def deviations(self, n_control_points: int) -> np.ndarray | None:
        """Shape (n + 1, d), s(u_j) - q_j of the approximating spline at every sample, or None if singular."""
        control_points = self.approximating(n_control_points)
        if control_points is None:
            return None
        return self.problem(n_control_points).deviations(control_points)

    def witnesses(self, n_control_points: int) -> tuple[np.ndarray, np.ndarray] | None:
        """(samples, shape (k,); their deviations, shape (k, d)) kept for this N, or None."""
        return self._witnesses.get(n_control_points)

    def keep_witnesses(self, n_control_points: int, samples: np.ndarray, deviations: np.ndarray) -> None:
        """Remember where the fit at this N was worst (the constraints' view at the time)."""
        with self._lock:
            self._witnesses[n_control_points] = (samples, deviations)
            self._stack = None

    def witness_stack(self, candidates: range) -> tuple[np.ndarray, np.ndarray] | None:
        """Witnesses of the leading run of candidates (values of N) that have _WITNESSES of them, stacked:
        samples, shape (m, k), and deviations, shape (m, k, d); None if the first has none."""
        with self._lock:
            if self._stack is None:
                self._stack = {}
            first = candidates[0] if len(candidates) else None
            if first in self._stack:
                return self._stack[first]
            rows = []
            for n in candidates:
                kept = self._witnesses.get(n + 1)
                if kept is None or len(kept[0]) != _WITNESSES:
                    break
                rows.append(kept)
            stack = None
            if rows:
                stack = (np.stack([r[0] for r in rows]), np.stack([r[1] for r in rows]))
            self._stack[first] = stack
            return stack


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
        n_control_points: N + 1 of the first N whose approximating (least-squares) spline is feasible.
        control_points: Shape (N + 1, d), that spline (the warm start of the second stage).
        max_violation_ratio: its largest deviation / rho, <= 1.
        n_tried: how many values of N were checked.
        seconds: wall time of the search.
        ratios: Shape (n + 1,), that spline's violation ratios at every sample (with sample constraints).
    """

    n_control_points: int
    control_points: np.ndarray
    max_violation_ratio: float
    n_tried: int
    seconds: float
    ratios: np.ndarray | None = None


def paper_control_points(
    cache: FitCache,
    ratios: SampleConstraints | Callable[[np.ndarray], np.ndarray],
    tolerance_of: Callable[[int], str],
    n_start: int = 3,
    deadline: float | None = None,
) -> SearchResult:
    """Paper 000 Alg. 1's N: scan N = n_start, n_start + 1, ... until the approximating spline meets every constraint.

    The first N whose least-squares fit is feasible (``control_points="paper"``); the smallest N for which
    any spline is feasible, which may be lower, is app.splines.minimal.minimal_control_points.

    Args:
        cache: the least-squares fits of the samples.
        ratios: the samples' constraints, or any map from deviations, shape (n + 1, d), to
            violation ratios, shape (n + 1,) (then every N is evaluated at every sample).
        tolerance_of: describes sample j's tolerance for error messages.
        n_start: the first N (N + 1 control points), at least the degree.
        deadline: time.perf_counter() value after which the search gives up.

    Raises:
        InfeasibleError: no N up to the number of samples is feasible.
        BudgetExceededError: the deadline passed first.
    """
    start = time.perf_counter()
    n_max = cache.n_samples - 1
    best: tuple[float, int, int] | None = None  # (max ratio found, N, worst sample)
    n_tried = 0
    candidates = range(max(n_start, cache.degree), n_max + 1)
    subsets = _subsets(cache.n_samples)
    previous: np.ndarray | None = None  # the witnesses of the N checked last
    position = 0
    while position < len(candidates):
        if isinstance(ratios, SampleConstraints):
            # Every N from here whose kept witnesses still violate is refuted in one vectorized step.
            skipped, witness_best = _refuted_run(cache, ratios, candidates[position:])
            if skipped:
                n_tried += skipped
                position += skipped
                if witness_best is not None and (best is None or witness_best[0] < best[0]):
                    best = witness_best
                previous = cache.witnesses(candidates[position - 1] + 1)[0]
                if position >= len(candidates):
                    break
        n = candidates[position]
        problem = None if cache.is_fitted(n + 1) else cache.fit(n + 1)
        outcome = _check(cache, ratios, n, problem, previous, subsets)
        n_tried += 1
        position += 1
        if outcome is not None:
            ratio, worst, every = outcome
            if ratio <= 1.0 and every is not None:
                seconds = time.perf_counter() - start
                return SearchResult(n + 1, cache.approximating(n + 1), ratio, n_tried, seconds, every)
            if best is None or ratio < best[0]:
                best = (ratio, n, worst)
            kept = cache.witnesses(n + 1)
            previous = None if kept is None else kept[0]
        if deadline is not None and time.perf_counter() > deadline:
            where = (
                f"; the closest was N = {best[1]}, off by {best[0]:.3g}x at sample {best[2]} ({tolerance_of(best[2])})"
                if best
                else ""
            )
            raise BudgetExceededError(
                f"the minimum-N search ran out of its time budget after N = {n} of at most {n_max}"
                f"{where}; raise the tolerances or the time budget"
            )
    if best is None:
        raise InfeasibleError("no number of control points gives a well-posed fit of these samples")
    ratio, n, worst = best
    raise InfeasibleError(
        f"no spline with up to {n_max + 1} control points meets every tolerance: the closest "
        f"(N = {n}) misses sample {worst} ({tolerance_of(worst)}) by a factor of at least {ratio:.3g}; "
        "raise rho_min or check that sample"
    )


def _subsets(n_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """The sparse subsets checked before a full evaluation: every _COARSE-th sample, every _STRIDE-th."""
    return np.arange(0, n_samples, _COARSE), np.arange(0, n_samples, _STRIDE)


def _check(
    cache: FitCache,
    constraints: SampleConstraints | Callable[[np.ndarray], np.ndarray],
    n: int,
    problem: SplineFitProblem | None,
    previous: np.ndarray | None,
    subsets: tuple[np.ndarray, np.ndarray],
) -> tuple[float, int, np.ndarray | None] | None:
    """(largest ratio found, its sample, the ratios if every sample was evaluated), None if singular.

    A ratio above 1 at any sample proves the fit infeasible, so the cheap checks come first: the
    witnesses kept for this N, then the previous N's witnesses with a coarse subset (the worst
    samples of neighbouring N are mostly the same), then a sparse subset, each evaluated from its
    own basis values; only a fit that passes them all is evaluated at every sample.
    """
    n_cp = n + 1
    if isinstance(constraints, SampleConstraints):
        kept = cache.witnesses(n_cp)
        if kept is not None:
            r = constraints.ratios(kept[1], kept[0])
            worst = int(np.argmax(r))
            if r[worst] > 1.0:
                return float(r[worst]), int(kept[0][worst]), None
        control_points = cache.approximating(n_cp)
        if control_points is None:
            return None
        coarse, stride = subsets
        first = [coarse] + [w for w in (previous, None if kept is None else kept[0]) if w is not None]
        for samples in (np.concatenate(first), stride):  # a repeated sample does no harm
            if problem is not None:
                dev = problem.evaluate_at(samples, control_points) - cache.points[samples]
            else:
                dev = _evaluate_at(cache, n_cp, samples, control_points) - cache.points[samples]
            r = constraints.ratios(dev, samples)
            if r.max() > 1.0:
                return _remember(cache, n_cp, samples, dev, r)
        dev = (problem or cache.problem(n_cp)).deviations(control_points)
        return _remember(cache, n_cp, None, dev, constraints.ratios(dev))
    control_points = cache.approximating(n_cp)
    if control_points is None:
        return None
    dev = (problem or cache.problem(n_cp)).deviations(control_points)
    return _remember(cache, n_cp, None, dev, constraints(dev))


def _refuted_run(
    cache: FitCache, constraints: SampleConstraints, candidates: range
) -> tuple[int, tuple[float, int, int] | None]:
    """How many leading candidates their kept witnesses refute, and the closest of those.

    The witnesses of consecutive N are stacked and their ratios computed at once, so that a live
    re-run over a few hundred refuted N costs one numpy pass instead of a few hundred.
    """
    stack = cache.witness_stack(candidates)
    if stack is None:
        return 0, None
    samples, deviations = stack
    m, k = samples.shape
    r = constraints.ratios(deviations.reshape(m * k, -1), samples.ravel()).reshape(m, k)
    worst = np.argmax(r, axis=1)
    peak = r[np.arange(m), worst]
    held = np.flatnonzero(peak <= 1.0)
    count = int(held[0]) if len(held) else m
    if count == 0:
        return 0, None
    closest = int(np.argmin(peak[:count]))
    return count, (float(peak[closest]), candidates[closest], int(samples[closest, worst[closest]]))


def _evaluate_at(cache: FitCache, n_cp: int, samples: np.ndarray, control_points: np.ndarray) -> np.ndarray:
    """s(u_j) at a few samples from their own basis values (no basis at every sample needed)."""
    spans, rows = basis_rows(clamped_uniform_knots(n_cp, cache.degree), cache.u[samples], cache.degree)
    return combine_rows(spans, rows, control_points)


def _remember(cache, n_cp, samples, dev, r) -> tuple[float, int, np.ndarray | None]:
    """Keep the worst samples as this N's witnesses: (largest ratio, its sample, r if every sample)."""
    k = min(_WITNESSES, len(r))
    top = np.argpartition(r, len(r) - k)[len(r) - k :]
    chosen = top if samples is None else samples[top]
    cache.keep_witnesses(n_cp, chosen, dev[top].copy())
    worst = int(np.argmax(r))
    return float(r[worst]), int(worst if samples is None else samples[worst]), r if samples is None else None
