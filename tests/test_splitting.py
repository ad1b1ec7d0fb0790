"""Candidate bipartitions (eq. 13 / 14) and the sum-of-variances choice."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from afford.policy.splitting import (
    Bipartition,
    best_bipartition,
    candidate_bipartitions,
    reinforcement_targets,
    sum_of_variances,
    value_targets,
)

targets = st.lists(
    st.one_of(
        st.sampled_from([0.0, 0.5, 1.0, 2.0]),  # exact ties and gaps equal to eps
        st.floats(min_value=-5, max_value=5, allow_nan=False),
    ),
    max_size=9,
)
epsilons = st.sampled_from([0.0, 0.1, 0.5, 1.0])


def _admissible(v: np.ndarray, mask: np.ndarray, eps: float) -> bool:
    a, b = v[mask], v[~mask]
    return a.size > 0 and b.size > 0 and bool(np.all(np.abs(a[:, None] - b[None, :]) > eps))


@given(targets, epsilons)
def test_candidates_satisfy_eq13_for_every_cross_pair(values: list[float], eps: float) -> None:
    v = np.asarray(values)
    for mask in candidate_bipartitions(v, eps):
        assert mask.dtype == bool and mask.shape == v.shape
        assert _admissible(v, mask, eps)
        assert v[mask].max() < v[~mask].min()  # B1 is the lower block


@given(targets, epsilons)
def test_candidates_are_exactly_the_admissible_bipartitions(
    values: list[float], eps: float
) -> None:
    """Brute force over every subset: the admissible bipartitions (B1 = lower block) are all found."""
    v = np.asarray(values)
    found = {tuple(m) for m in candidate_bipartitions(v, eps)}
    brute = set()
    for bits in itertools.product([False, True], repeat=v.size):
        mask = np.array(bits, dtype=bool)
        if _admissible(v, mask, eps) and v[mask].max() < v[~mask].min():
            brute.add(tuple(mask))
    assert found == brute
    u = np.unique(v)
    assert len(found) == int(np.count_nonzero(np.diff(u) > eps))


def test_gap_equal_to_eps_is_not_a_candidate() -> None:
    assert candidate_bipartitions([0.0, 0.5, 1.0], 0.5) == []
    masks = candidate_bipartitions([0.0, 0.5, 1.2], 0.5)
    assert [m.tolist() for m in masks] == [[True, True, False]]
    assert candidate_bipartitions([], 0.1) == [] and candidate_bipartitions([3.0, 3.0], 0.0) == []


def test_best_bipartition_minimises_sum_of_variances() -> None:
    v = np.array([5.0, 0.0, 1.0, 0.0, 1.0, 0.0])
    best = best_bipartition(v, 0.5)
    assert isinstance(best, Bipartition)
    # candidates: {0,0,0 | 1,1,5} sum var 3.56 and {0,0,0,1,1 | 5} sum var 0.24
    assert best.mask.tolist() == [False, True, True, True, True, True]
    assert best.cut == pytest.approx(3.0)
    assert best.sum_var == pytest.approx(np.var([0, 0, 0, 1, 1]))
    assert best.kind == "value" and best.sizes == (5, 1)
    assert best_bipartition([1.0, 1.0], 0.1) is None
    assert best_bipartition([0.0, 1.0], 0.1, kind="reinforcement").kind == "reinforcement"


@given(targets, epsilons)
def test_best_is_the_minimum_over_candidates(values: list[float], eps: float) -> None:
    v = np.asarray(values)
    cands = candidate_bipartitions(v, eps)
    best = best_bipartition(v, eps)
    if not cands:
        assert best is None
        return
    assert best is not None
    assert best.sum_var == pytest.approx(min(sum_of_variances(v, m) for m in cands))
    assert np.array_equal(best.mask, v <= best.cut)


def test_value_targets_eq13() -> None:
    q = {"a": np.array([0.0, 2.0, 1.0, 0.0]), "b": np.array([-1.0, -3.0, -2.0, -1.5])}
    t = value_targets(["a", "b", "a", "zzz"], q, [False, False, True, True])
    assert t.tolist() == [2.0, -1.0, 0.0, 0.0]  # terminated -> 0, whatever the label
    with pytest.raises(ValueError, match="'zzz' is not in the Q table"):
        value_targets(["zzz"], q, [False])
    assert value_targets(["zzz"], q, [False], default=7.0).tolist() == [7.0]
    with pytest.raises(ValueError, match="one terminated flag per destination"):
        value_targets(["a"], q, [False, True])
    assert reinforcement_targets([1, 0, 1]).tolist() == [1.0, 0.0, 1.0]  # eq. 14


def test_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="finite"):
        candidate_bipartitions([0.0, float("nan")], 0.1)
    with pytest.raises(ValueError, match="eps"):
        candidate_bipartitions([0.0, 1.0], -0.1)
    with pytest.raises(ValueError, match="1-D"):
        candidate_bipartitions([[0.0, 1.0]], 0.1)
    with pytest.raises(ValueError, match="kind"):
        best_bipartition([0.0, 1.0], 0.1, kind="other")
