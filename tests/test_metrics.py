"""``afford.metrics``: experiences to 95% of expert as first crossing and as stays above."""

from __future__ import annotations

import math

import numpy as np
import pytest

from afford.metrics import (
    REACH_SHARE,
    first_crossing,
    keeps_best,
    median_all,
    median_reached,
    reach,
    stays_above,
)
from afford.summary import Curve, experiences_to_cross, experiences_to_reach, summarize_task

XS = [0, 10, 20, 30, 40, 50]


def test_first_crossing_and_stays_above_differ_on_a_dip() -> None:
    ys = [0.0, 0.9, 0.5, 0.85, 0.9, 0.9]
    assert first_crossing(XS, ys, 0.8) == 10
    assert stays_above(XS, ys, 0.8) == 30  # the dip at 20 resets stays-above


def test_never_and_not_at_the_end() -> None:
    assert first_crossing(XS, [0.0] * 6, 0.5) is None
    assert stays_above(XS, [0.0] * 6, 0.5) is None
    ys = [0.0, 0.9, 0.9, 0.9, 0.9, 0.1]  # crossed, but below at the last point
    assert first_crossing(XS, ys, 0.8) == 10
    assert stays_above(XS, ys, 0.8) is None


def test_from_the_start_and_at_the_target() -> None:
    assert stays_above(XS, [1.0] * 6, 0.5) == 0
    assert first_crossing(XS, [1.0] * 6, 0.5) == 0
    t = 0.95 * 0.842656
    assert first_crossing(XS, [0, 0, t, t, t, t], t) == 20  # equal counts as reached


def test_reach_uses_the_share() -> None:
    r = reach(XS, [0.0, 0.5, 0.79, 0.81, 0.81, 0.81], 0.842656)
    assert r.target == pytest.approx(REACH_SHARE * 0.842656)
    assert (r.first_crossing, r.stays_above) == (30, 30)


def test_length_mismatch_is_an_error() -> None:
    with pytest.raises(ValueError, match="as many returns"):
        first_crossing(XS, [0.0], 0.5)
    with pytest.raises(ValueError, match="as many returns"):
        stays_above(XS, [0.0], 0.5)


def test_medians() -> None:
    assert median_reached([None, 10, 30]) == (20.0, 2)
    assert median_reached([None, None]) == (None, 0)
    assert median_all([None, 10, 30], math.inf) == 30.0
    assert median_all([None, None, 10], math.inf) == math.inf


def test_summary_uses_the_same_functions() -> None:
    c = Curve(np.array(XS), np.zeros(6, dtype=int), np.array([0.0, 0.9, 0.5, 0.85, 0.9, 0.9]),
              np.zeros(6, dtype=int))
    assert experiences_to_cross(c, 0.8) == first_crossing(XS, c.returns, 0.8) == 10
    assert experiences_to_reach(c, 0.8) == stays_above(XS, c.returns, 0.8) == 30


@pytest.mark.parametrize(("curve", "kept", "low"), [
    ([0.0, 0.5, 1.0, 0.95, 0.92], True, 0.92),   # reaches 0.9 at 1.0, never below it after
    ([0.0, 0.93, 0.5, 1.0, 1.0], False, 0.5),    # 0.93 >= 0.9 of the best, then a collapse
    ([0.3, 0.2, 0.1], False, 0.1),                # the best is the first point
    ([0.0, 0.0, 0.0], True, 0.0),                 # never above 0: nothing to keep
    ([0.9, 1.0, 0.9], True, 0.9),                 # exactly 90% of the best counts as kept
])
def test_keeps_best(curve: list[float], kept: bool, low: float) -> None:
    assert keeps_best(curve) == (kept, pytest.approx(low))


def test_keeps_best_needs_a_point() -> None:
    with pytest.raises(ValueError, match="keeps_best: expected at least one evaluation point"):
        keeps_best([])


def test_summary_counts_the_seeds_that_keep_their_best_success() -> None:
    """summary.csv's final_success / seeds_with_success / seeds_keep_90 (no collapse): a seed
    that collapses after its best does not keep it; a seed that never succeeds is not counted;
    curves without a success column (runs before it was logged) give no figure."""
    xs, zeros = np.array(XS), np.zeros(6, dtype=int)

    def curve(success: list[float] | None) -> Curve:
        return Curve(xs, zeros, np.array([0.0, 0.2, 0.4, 0.5, 0.5, 0.5]), zeros,
                     None if success is None else np.array(success))

    good, collapse, never = ([0.0, 0.5, 1.0, 1.0, 0.95, 1.0], [0.0, 1.0, 1.0, 0.3, 0.4, 0.5],
                             [0.0] * 6)
    rows, _ = summarize_task("t", {"acquired": [curve(good), curve(collapse), curve(never)],
                                   "old": [curve(None), curve(good)]}, {}, "best")
    acq, old = rows
    assert (acq.with_success, acq.keep) == (2, 1)
    assert acq.final_success == pytest.approx(0.5)
    assert old.keep is None and old.with_success is None and old.final_success is None
