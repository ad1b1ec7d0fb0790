"""Confidence intervals (afford/stats.py): scipy's Student t interval, its edge cases, its
coverage, and that it is the only interval in the code base."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
import scipy.stats

from afford import evaluate, figures, summary
from afford.stats import CONFIDENCE, mean_ci, t_quantile

ROOT = Path(__file__).resolve().parent.parent

#: The two-sided 95% t quantiles summary.py had typed in (df 1..30), to 3 decimals.
OLD_T95 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
           2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
           2.060, 2.056, 2.052, 2.048, 2.045, 2.042]


@pytest.mark.parametrize("n", [2, 3, 5, 10, 30, 31, 200])
@pytest.mark.parametrize("confidence", [0.5, 0.9, 0.95, 0.99])
def test_mean_ci_is_scipys_t_interval(n: int, confidence: float) -> None:
    v = np.random.default_rng(n).normal(3.0, 2.0, size=n)
    m, lo, hi = mean_ci(v, confidence)
    ref = scipy.stats.t.interval(confidence, n - 1, loc=v.mean(), scale=scipy.stats.sem(v))
    assert m == pytest.approx(float(v.mean()), rel=1e-15)
    assert (lo, hi) == pytest.approx(ref, rel=1e-12, abs=1e-12)


def test_quantiles_round_to_the_old_table() -> None:
    """The old table was scipy's quantile to 3 decimals: intervals move by < 2.5e-4 relative."""
    for df, old in enumerate(OLD_T95, start=1):
        new = t_quantile(0.95, df)
        assert round(new, 3) == old, df
        assert abs(new - old) / new < 2.5e-4
    assert t_quantile(0.95, 1000) == pytest.approx(1.96, abs=3e-3)  # the table's 1.96 beyond 30


def test_edge_cases() -> None:
    nan = mean_ci([])
    assert all(math.isnan(x) for x in nan)
    assert mean_ci([2.5]) == (2.5, 2.5, 2.5)
    assert mean_ci([1.0, 1.0, 1.0]) == (1.0, 1.0, 1.0)
    assert mean_ci(np.array([0, 2])) == pytest.approx((1.0, 1.0 - 12.7062047, 1.0 + 12.7062047))
    for bad in (0.0, 1.0, 95.0, -0.5):
        with pytest.raises(ValueError, match="confidence: expected a number in"):
            mean_ci([1.0, 2.0], bad)


def test_coverage_at_five_seeds() -> None:
    """The 95% interval of 5 normal samples covers the true mean in ~95% of draws (a normal
    1.96 interval would cover ~88%)."""
    rng = np.random.default_rng(7)
    draws = rng.normal(0.0, 1.0, size=(4000, 5))
    covered = [lo <= 0.0 <= hi for lo, hi in (mean_ci(d)[1:] for d in draws)]
    assert np.mean(covered) == pytest.approx(CONFIDENCE, abs=0.012)
    half = 1.96 * draws.std(axis=1, ddof=1) / math.sqrt(5)
    assert np.mean(np.abs(draws.mean(axis=1)) <= half) < 0.9


def test_one_interval_everywhere() -> None:
    """Summary, figures and evaluation use afford.stats.mean_ci; no typed-in quantile is left."""
    assert summary.mean_ci is mean_ci and figures.mean_ci is mean_ci
    assert evaluate.mean_ci is mean_ci
    for p in [*(ROOT / "afford").rglob("*.py"), *(ROOT / "bench").glob("*.py")]:
        if p.name == "intervals.py":  # the bench that compares the intervals
            continue
        text = p.read_text(encoding="utf-8")
        assert not re.search(r"\b1\.96\b|\b12\.706\b", text), p.relative_to(ROOT)
