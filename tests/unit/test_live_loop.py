"""The live loop's parts without a server: newest-wins bookkeeping, parse-once caching, decimation for drawing.

- :class:`LiveOptimization` is driven by random sequences of slider moves and job ends, against a
  model of the rule it must keep: at most one job in flight, the newest wanted config is the one
  that runs next, a result older than the picture is never drawn, a failure is not retried.
- The studio's recordings are parsed once per file version (a counter of parses), invalidated when
  a file changes or is deleted, and bounded in bytes.
- ``decimate`` keeps each series' extremes within its budget.
"""

from __future__ import annotations

import os
import shutil
import threading
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from app.gui.optimizing import LiveOptimization, same_config
from app.gui.scene import decimate
from app.parsed import ParsedCache
from app.recordings import NotFoundError
from app.splines import OptimizationConfig
from app.studio import Studio

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = "obstacle_course_synthetic"


# ---------------------------------------------------------------- newest wins


@pytest.mark.parametrize("seed", range(25))
def test_newest_wins_over_random_drags(seed):
    """Random moves and job ends: one job at a time, the newest value runs next, nothing older is drawn over newer."""
    rng = np.random.default_rng(seed)
    live = LiveOptimization()
    wanted = OptimizationConfig(rho_min=0.005)
    shown = None  # the config drawn
    drawn_seqs, running = [], []
    for _ in range(200):
        action = rng.choice(["move", "finish", "fail", "poll"], p=[0.4, 0.3, 0.05, 0.25])
        if action == "move":
            wanted = replace(wanted, rho_min=float(rng.integers(30, 70)) * 1e-4)
        elif action in ("finish", "fail") and running:
            job = running.pop()
            draw = live.finished(job, ok=action == "finish")
            if draw:
                assert not drawn_seqs or job.seq > drawn_seqs[-1]  # never older than the picture
                drawn_seqs.append(job.seq)
                shown = job.config
            assert action == "finish" or not draw
        job = live.next_job("rec", wanted, shown)
        if job is not None:
            assert not running, "two optimizations in flight"
            assert same_config(job.config, wanted)  # the newest value, never one in between
            running.append(job)
    # The drag stops: the last value is drawn within a bounded number of job ends (no backlog).
    for _ in range(3):
        if running:
            job = running.pop()
            if live.finished(job, ok=True):
                shown = job.config
        job = live.next_job("rec", wanted, shown)
        if job is not None:
            running.append(job)
    if running:
        job = running.pop()
        assert live.finished(job, ok=True)
        shown = job.config
    # The last value is drawn, unless its optimization failed (then it is not retried: no storm).
    assert same_config(shown, wanted) or live.failed("rec", wanted)
    assert live.next_job("rec", wanted, shown) is None  # nothing more to run


def test_a_result_older_than_a_restored_one_is_not_drawn():
    live = LiveOptimization()
    job = live.next_job("rec", OptimizationConfig(rho_min=0.004), None)
    live.drew_other()  # History > Restore drew an earlier result meanwhile
    assert not live.finished(job, ok=True) and live.skipped == 1


def test_a_failed_optimization_is_not_retried_until_the_values_change():
    """No retry storm: a failing config (uniform stiffness applied) is submitted once, not whenever the worker frees."""
    live = LiveOptimization()
    config = replace(OptimizationConfig(rho_min=0.004), uniform_stiffness=0.3)
    job = live.next_job("rec", config, None)
    assert not live.finished(job, ok=False)
    for _ in range(50):
        assert live.next_job("rec", config, None) is None
    assert live.submitted == 1
    other = replace(config, uniform_stiffness=0.4)  # the slider moved: a new config is tried
    assert live.next_job("rec", other, None) is not None


def test_a_result_that_cannot_be_drawn_is_not_asked_for_again():
    """A result whose drawing failed counts as failed: the loop does not optimize the same values again."""
    live = LiveOptimization()
    config = OptimizationConfig(rho_min=0.004)
    job = live.next_job("rec", config, None)
    assert live.finished(job, ok=True)  # to be drawn; drawing it then fails
    live.draw_failed(job)
    assert live.next_job("rec", config, None) is None and live.failed("rec", config)
    assert live.next_job("rec", replace(config, rho_min=0.003), None) is not None


def test_the_time_budget_alone_does_not_make_another_optimization():
    a, b = OptimizationConfig(time_budget_s=20.0), OptimizationConfig(time_budget_s=30.0)
    assert same_config(a, b) and not same_config(a, replace(a, lam=1e-4))


# ---------------------------------------------------------------- parse once


@pytest.fixture
def studio(tmp_path):
    for name in (f"{SAMPLE}.csv", f"{SAMPLE}_semg.csv"):
        shutil.copy(ROOT / "recordings" / name, tmp_path / name)
    studio = Studio.open(tmp_path)
    calibration = (ROOT / "recordings" / "mvc_calibration_synthetic_semg.csv").read_text()
    studio.set_calibration_from_semg(calibration, persist=False)
    return studio


def test_each_file_is_parsed_once_across_optimizations(studio):
    """Optimizing with three rho values reads, parses and filters the demonstration and its sEMG once."""
    first = studio.demonstration(SAMPLE)
    for k in range(3):
        studio.optimize(SAMPLE, OptimizationConfig(rho_min=0.004 + 1e-4 * k, time_budget_s=60))
    assert studio.demonstration(SAMPLE) is first  # the same object: the optimizer's memo hits too
    assert studio.store.parsed.parses == {"demonstration": 1, "semg": 1, "stiffness": 1}


def test_a_changed_file_is_parsed_again_and_a_deleted_one_forgotten(studio, tmp_path):
    before = studio.demonstration(SAMPLE)
    path = tmp_path / f"{SAMPLE}.csv"
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:-100]) + "\n")  # the user's file changed: 100 samples fewer
    changed = studio.demonstration(SAMPLE)
    assert changed.n_samples == before.n_samples - 100
    assert studio.store.parsed.parses["demonstration"] == 2 and studio.store.parsed.parses["stiffness"] == 2
    assert studio.store.parsed.parses["semg"] == 1  # the sEMG did not change
    semg = tmp_path / f"{SAMPLE}_semg.csv"
    os.utime(semg, ns=(semg.stat().st_atime_ns, semg.stat().st_mtime_ns + 10**9))  # rewritten in place
    studio.demonstration(SAMPLE)
    assert studio.store.parsed.parses["semg"] == 2
    studio.delete_recording(SAMPLE)
    with pytest.raises(NotFoundError):
        studio.demonstration(SAMPLE)
    assert studio.store.parsed.size_bytes == 0


def test_a_new_calibration_derives_the_stiffness_again(studio):
    studio.demonstration(SAMPLE)
    calibration = (ROOT / "recordings" / "mvc_calibration_synthetic_semg.csv").read_text()
    studio.set_calibration_from_semg(calibration, persist=False)
    studio.demonstration(SAMPLE)
    assert studio.store.parsed.parses["stiffness"] == 2 and studio.store.parsed.parses["semg"] == 1


def test_the_cache_is_bounded_in_bytes_least_recently_used_first():
    cache = ParsedCache(max_bytes=3 * 8000 + 500)
    for key in "abcd":
        cache.get(("array", key), 1, lambda: np.zeros(1000))  # 8,000 bytes each
    assert cache.size_bytes <= cache.max_bytes
    cache.get(("array", "b"), 1, lambda: pytest.fail("b was kept"))
    cache.get(("array", "a"), 1, lambda: np.zeros(1000))  # a was the oldest: evicted, built again
    assert cache.parses["array"] == 5
    assert cache.get(("big", "x"), 1, lambda: np.zeros(10**5)).size == 10**5  # too large: returned, not kept
    assert cache.size_bytes <= cache.max_bytes


def test_concurrent_callers_of_one_key_build_it_once():
    cache, calls, gate = ParsedCache(), [], threading.Event()

    def build():
        calls.append(1)
        gate.wait(5)
        return np.arange(10)

    threads = [threading.Thread(target=cache.get, args=(("k", "r"), 1, build)) for _ in range(8)]
    for thread in threads:
        thread.start()
    gate.set()
    for thread in threads:
        thread.join(10)
    assert len(calls) == 1


# ---------------------------------------------------------------- decimation


@pytest.mark.parametrize("seed", range(20))
def test_decimation_keeps_every_series_extremes_within_its_budget(seed):
    rng = np.random.default_rng(seed)
    n, limit = int(rng.integers(2, 80_000)), int(rng.integers(10, 6000))
    series = [np.cumsum(rng.normal(size=n)) for _ in range(int(rng.integers(1, 4)))]
    if n > 10:
        series[0][rng.integers(0, n)] = np.nan  # a gap is never picked as an extreme
    idx = decimate(n, limit, *series)
    assert np.all(np.diff(idx) > 0) and idx[0] == 0 and idx[-1] == n - 1
    assert len(idx) <= max(limit, 2) or n <= limit
    for values in series:
        finite = np.where(np.isfinite(values), values, np.nan)
        assert np.nanmin(finite[idx]) == np.nanmin(finite) and np.nanmax(finite[idx]) == np.nanmax(finite)
    if n <= limit:
        assert len(idx) == n


def test_a_long_take_is_drawn_within_the_budgets():
    """57,000 samples: at most 600 tube glyphs (the narrowest kept) and 2,000 points a plotted series."""
    from app.gui.plots import POINTS
    from app.gui.result_view import TUBE_GLYPHS
    from app.gui.scene import cylinder_glyphs

    n = 57_000
    s = np.linspace(0, 20, n)
    points = np.c_[np.cos(s), np.sin(s), 0.01 * s] * 0.3
    rho = 0.005 + 0.02 * (0.5 + 0.5 * np.sin(3 * s))
    rho[12_345] = 0.001  # one narrow spot
    positions, wxyz, radii, _ = cylinder_glyphs(points, rho, 0.001, 0.025, limit=TUBE_GLYPHS)
    assert len(positions) <= TUBE_GLYPHS and radii.min() == 0.001 and radii.max() == rho.max()
    np.testing.assert_allclose(np.linalg.norm(wxyz, axis=1), 1.0, atol=1e-9)
    assert len(decimate(n, POINTS, rho, s)) <= POINTS
