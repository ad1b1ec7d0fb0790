"""Regression guard: the memory of ``afford learn-conditions`` per experience (issue 20 §2).

The peak RSS of a child ``afford learn-conditions`` (its own ``ru_maxrss``, from ``os.wait4``)
on a 5000-experience random-exploration log, minus the peak on a 300-experience one (the
interpreter, imports and the fixed-size caches), per extra experience. Measured (load ~20):
7.7 KB per experience now, 31 KB before the logistic band's grid was computed in blocks (the
cause of 2.97 GB at 100k). The bound, 16 KB, is twice today's figure. 5000 rather than the
issue's 20 000 experiences keep the test at ~25 s; the 20k figures are ``bench/memory.py``'s
(README, *Memory*).
"""

from __future__ import annotations

import os
import subprocess
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from conftest import EXPLORE, afford_command, cli_env

from afford.conditions import bands, search
from afford.conditions.features import FeatureSpace
from afford.conditions.ga import GAConfig
from afford.conditions.problem import Problem, scores
from afford.worlds.foraging.config import ForagingConfig

#: KB of peak RSS per experience above the small log's peak (twice the measured 7.7)
BOUND_KB_PER_EXPERIENCE = 16.0
SIZES = (300, 5000)


def peak_rss_mb(args: list[str]) -> float:
    """Peak RSS of one child process (its own, not the largest of all children so far)."""
    p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         env=cli_env())
    _, status, usage = os.wait4(p.pid, 0)
    assert p.stderr is not None
    err = p.stderr.read().decode(errors="replace")
    p.stderr.close()
    p.returncode = os.waitstatus_to_exitcode(status)
    assert p.returncode == 0, err[-2000:]
    return usage.ru_maxrss / 1024  # Linux: KB


def test_learn_conditions_memory_per_experience(tmp_path: Path, foraging: ForagingConfig) -> None:
    from afford.simulate import run_simulate

    peaks = {}
    for n in SIZES:
        run = tmp_path / f"sim-{n}"
        run_simulate(foraging, EXPLORE, run, experiences=n, seed=0, progress=False)
        peaks[n] = peak_rss_mb([*afford_command(), "learn-conditions", str(run), "--out",
                                str(tmp_path / f"c{n}.yaml")])
    per = (peaks[SIZES[1]] - peaks[SIZES[0]]) * 1024 / (SIZES[1] - SIZES[0])
    assert per <= BOUND_KB_PER_EXPERIENCE, \
        f"learn-conditions: {per:.1f} KB per experience (peaks {peaks} MB), expected <= " \
        f"{BOUND_KB_PER_EXPERIENCE}"


def _dense_cut_scores(codes: np.ndarray, base: np.ndarray, L: int, K: int, covers_first: bool,
                      tau: float) -> np.ndarray:
    """The whole-array computation refine_threshold used before issue 20 (the reference)."""
    m = codes.size
    onehot = np.zeros((m, (L + 1) * K))
    onehot[np.arange(m), codes] = 1.0
    cum = np.zeros((m + 1, (L + 1) * K))
    np.cumsum(onehot, axis=0, out=cum[1:])
    tot = cum[m]
    cum_cls = cum.reshape(m + 1, L + 1, K).sum(axis=1)
    if covers_first:
        covered, others = cum_cls, base + tot - cum
    else:
        covered, others = cum_cls[m] - cum_cls, base + cum
    return scores(covered, tau) + scores(others.reshape(m + 1, L + 1, K), tau).sum(axis=1)


@pytest.mark.parametrize("block", [1, 7, 300, 1 << 18])
def test_cut_scores_blocks_equal_the_whole_array_bit_for_bit(
        block: int, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(search, "CUT_BLOCK", block)
    rng = np.random.default_rng(block)
    for _ in range(60):
        L, K = int(rng.integers(0, 12)), int(rng.integers(1, 4))
        codes = rng.integers(0, (L + 1) * K, int(rng.integers(2, 2000)))
        base = rng.integers(0, 60, (L + 1) * K).astype(np.float64)
        tau = float(rng.choice([0.5, 0.9, 0.95, 0.5 + 0.5 * rng.random()]))
        first = bool(rng.integers(2))
        want = _dense_cut_scores(codes, base, L, K, first, tau)
        got = search.cut_scores(codes, base, L, K, first, tau)
        assert got.tobytes() == want.tobytes()


def test_refine_threshold_memory_is_flat_in_the_samples() -> None:
    """Exact threshold refinement of a 10-rule list on 200 000 samples (a 1M-experience log's
    condition): with whole (cuts x region-class) arrays it traced 100 MiB, in blocks 19 MiB
    (the problem's mask caches included)."""
    n = 200_000
    rng = np.random.default_rng(0)
    X = rng.random((n, 3))
    y = (X[:, 0] > 0.5).astype(np.int64)
    p = Problem(X, y, 2, FeatureSpace.generic(3), GAConfig(), 0.9, rng)
    g = [((0, ">", 0.9 - 0.05 * i), (1, "<=", 0.95)) for i in range(10)]
    tracemalloc.start()
    try:
        search.refine_threshold(p, g, 9, 0)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak / 2**20 <= 40, f"refine_threshold traced {peak / 2**20:.0f} MiB, expected <= 40"


@pytest.mark.parametrize("block", [1, 50, 200, 4000])
def test_logistic_grid_blocks_equal_the_whole_grid_bit_for_bit(
        block: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """Either branch of the blocked grid (whole scale rows per block, or part of one row) gives
    every cell bit for bit what one whole-grid array gives."""
    rng = np.random.default_rng(block)
    centres, scales = np.linspace(-3.0, 3.0, 9), np.geomspace(0.01, 50.0, 5)
    for n in (1, 3, 4, 39, 41, 199, 801, 1500):
        u = rng.normal(size=n) * 10
        cf = (rng.random(n) < 0.5).astype(np.float64)
        monkeypatch.setattr(bands, "LL_BLOCK", 10**9)
        want = bands._log_likelihoods(u, cf, centres, scales)
        monkeypatch.setattr(bands, "LL_BLOCK", block)
        assert bands._log_likelihoods(u, cf, centres, scales).tobytes() == want.tobytes()


def test_logistic_band_memory_is_small() -> None:
    """The noisy-threshold band over 20 000 informative readings: 8 MiB work arrays (four live
    at once) traced 37 MiB at every log size, 2 MiB ones trace 10."""
    rng = np.random.default_rng(0)
    u = rng.normal(size=20_000) * 100
    c = rng.random(u.size) < 1 / (1 + np.exp(-u / 20))
    tracemalloc.start()
    try:
        bands.logistic_band(u, c, 0.0, 0.95, 2)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak / 2**20 <= 16, f"logistic_band traced {peak / 2**20:.0f} MiB, expected <= 16"
