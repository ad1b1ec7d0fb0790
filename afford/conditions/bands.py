"""Noisy boundaries: chance-conjunct pruning and undetermined bands (paper 2.2, triple-valued).

Two optional steps that post-process a fitted :class:`~afford.conditions.rules.RuleList` with
its training data, using only the public ``RuleList`` / ``Rule`` / ``Test`` API (so they do not
depend on how the rule list was searched for).

Significance pruning (:func:`prune_chance_tests`)
    A test of a rule is kept only if it *significantly* improves the rule list on the training
    data. Removing test ``t`` from rule ``r`` moves the samples that reach ``r``, pass ``r``'s
    other tests and fail ``t`` from the later rules to ``r``'s label. Of those samples, ``a`` are
    right only with ``t`` and ``b`` only without it; under "``t`` does not matter" the ``a + b``
    discordant samples are a fair coin (McNemar's exact test), so the p-value is
    ``P(K >= a | K ~ Binomial(a + b, 1/2))``. Removing a whole rule is tested the same way (its
    samples go to the later rules). Backward elimination: while the largest p-value exceeds
    ``alpha / m`` (Bonferroni over the ``m`` candidates of the current list), that test or rule
    is removed. A conjunct such as ``min_sonar > 0.016`` that fits one or two samples has
    p >= 0.25 and goes; ``size(x) > 250`` (hundreds of discordant samples) stays.
    Rules labelled undetermined are left alone (they avoid errors, they do not gain samples).
    When removing a test gives a definite label to ``n`` readings the list leaves undetermined,
    ``k`` of them right, the test also counts as useful with p-value ``P(K <= k | K ~
    Binomial(n, tau))`` (are they less than ``tau``-pure, the GA's rule for undetermined?); the
    smaller p-value of the two decides. A rule is never removed into an undetermined region.

Undetermined band (:func:`add_bands`)
    With sensor noise the outcome near a threshold is not a function of the reading: the paper's
    third value, *undetermined*, is meant for such regions. For each numeric test ``t`` on
    feature ``f`` of a definite rule ``r``, the samples that reach ``r`` and pass its other tests
    are where ``t`` decides between ``r``'s label ("inside") and the later rules' label
    ("outside"). The *informative* ones are those for which exactly one of the two is right;
    ``c = 1`` when it is the inside label. Along ``f`` (oriented so that inside is high),
    ``P(c = 1 | f)`` is estimated by isotonic (monotone) regression, pool-adjacent-violators,
    the non-parametric maximum-likelihood estimate of a monotone probability. Where that
    estimate is within ``(1 - band_tau, band_tau)`` neither label is ``band_tau``-reliable:
    those readings form one interval (monotone estimate), and a rule
    ``f > lo & f <= hi & <r's other tests> -> undetermined`` is inserted before ``r``, with
    ``lo`` / ``hi`` halfway to the nearest reliable informative readings. A second estimate fits
    a logistic curve with a lapse rate across the threshold (:func:`logistic_band`); its band is
    ``centre +- s * logit(band_tau)`` and its centre becomes the threshold shown (inside the band
    the threshold decides nothing, so this changes no prediction). ``band_method`` picks one or
    the hull of both. A band is added only if it holds at least ``min_samples`` training samples
    the threshold misclassifies and at most half of the informative readings. Noise-free data
    give a pure 0/1 estimate and nothing to absorb: no band.

Neither step does I/O; :mod:`afford.conditions.learn` applies them after the GA when
``configs/conditions.yaml`` switches them on (``prune_alpha``, ``band_tau``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import Field
from scipy.special import bdtr, bdtrc

from afford.conditions.rules import UNDETERMINED, Rule, RuleList, Test
from afford.config import StrictModel


class NoisyBoundaries(StrictModel):
    """The options of the two steps (part of ``configs/conditions.yaml``; defaults measured in
    docs/noise.md)."""

    prune_alpha: float = Field(
        0.05, ge=0, le=0.5, allow_inf_nan=False,
        description="family-wise level of the significance pruning of chance conjuncts after "
                    "the GA (0 = off); [0, 0.5]",
    )
    prune_min: int = Field(
        300, ge=0, le=10**9,
        description="training samples below which the pruning is skipped; [0, 1e9]")
    prune_rules: bool = Field(
        True, description="the pruning may also remove whole rules (else only tests)")
    band_tau: float = Field(
        0.95, ge=0.5, le=1, allow_inf_nan=False,
        description="purity below which readings at a noisy numeric threshold form an "
                    "undetermined band (0.5 = off); [0.5, 1]",
    )
    band_min: int = Field(
        2, ge=1, le=1000,
        description="training samples the threshold misclassifies that a band must hold before "
                    "it is added; [1, 1000]",
    )
    band_method: Literal["logistic", "isotonic", "both"] = Field(
        "both", description="band estimate: logistic fit across the threshold, monotone "
                            "(isotonic) purity estimate, or the hull of both")


# The binomial distribution functions of scipy.special (the ufuncs of scipy.stats.binom's
# sf/cdf, without the ~3x import time of scipy.stats; as afford/stats.py).
def binomial_tail(a: int, n: int, p: float = 0.5) -> float:
    """``P(K >= a)`` for ``K ~ Binomial(n, p)`` (the survival function ``P(K > a - 1)``)."""
    return 1.0 if a <= 0 else float(bdtrc(a - 1, n, p))


def binomial_cdf(k: int, n: int, p: float) -> float:
    """``P(K <= k)`` for ``K ~ Binomial(n, p)``."""
    return float(bdtr(k, n, p))


def _rest(rl: RuleList, i: int, X: np.ndarray) -> np.ndarray:
    """Labels the rules after rule ``i`` (and the default) give every row."""
    return RuleList(rl.rules[i + 1:], rl.default, rl.space).predict(X).astype(object)


def _others(r: Rule, j: int, X: np.ndarray) -> np.ndarray:
    m = np.ones(X.shape[0], dtype=bool)
    for k, t in enumerate(r.tests):
        if k != j:
            m &= t.mask(X)
    return m


@dataclass(frozen=True)
class _Candidate:
    p: float
    n: int  # discordant samples
    rule: int
    test: int  # -1: the whole rule


def _candidates(rl: RuleList, X: np.ndarray, y: np.ndarray, rules: bool, tau: float
                ) -> list[_Candidate]:
    reg = rl.regions(X)
    out: list[_Candidate] = []
    for i, r in enumerate(rl.rules):
        if r.label == UNDETERMINED:
            continue
        rest = _rest(rl, i, X)
        ok_rule = y == r.label
        ok_rest = rest == y
        undetermined = rest == UNDETERMINED
        reach = reg >= i
        for j, t in enumerate(r.tests):
            moved = reach & _others(r, j, X) & ~t.mask(X)
            # readings the list now leaves undetermined may take r's label unless they are
            # significantly less than tau-pure for it (the GA's rule for undetermined, module ga)
            und = moved & undetermined
            n_und = int(np.count_nonzero(und))
            cand = _candidate(moved & ~undetermined, ok_rest, ok_rule, i, j)
            if n_und:  # p-value of "they are tau-pure", kept by the smaller p of the two
                p_und = binomial_cdf(int(np.count_nonzero(und & ok_rule)), n_und, tau)
                cand = _Candidate(min(cand.p, p_und), cand.n + n_und, i, j)
            out.append(cand)
        if rules and not np.any((reg == i) & undetermined):  # never into undetermined
            out.append(_candidate(reg == i, ok_rule, ok_rest, i, -1))
    return out


def _candidate(moved: np.ndarray, ok_now: np.ndarray, ok_then: np.ndarray,
               i: int, j: int) -> _Candidate:
    """McNemar's exact p-value of a change that relabels the ``moved`` samples."""
    a = int(np.count_nonzero(moved & ok_now & ~ok_then))
    b = int(np.count_nonzero(moved & ok_then & ~ok_now))
    return _Candidate(binomial_tail(a, a + b), a + b, i, j)


def prune_chance_tests(rl: RuleList, X: np.ndarray, y: np.ndarray, alpha: float,
                       rules: bool = False, tau: float = 0.9) -> RuleList:
    """Remove tests (and with ``rules`` whole rules) that do not significantly improve ``rl``
    on ``(X, y)``.

    ``alpha``: family-wise level (Bonferroni over the current candidates); 0 returns ``rl``."""
    if alpha <= 0:
        return rl
    X = np.asarray(X, dtype=np.float64)
    y = np.asarray(y).astype(object)
    while True:
        cands = _candidates(rl, X, y, rules, tau)
        if not cands:
            return rl
        # the least significant first; ties: fewest discordant samples, then the last rule/test
        worst = max(cands, key=lambda c: (c.p, -c.n, c.rule, c.test))
        if worst.p <= alpha / len(cands):
            return rl
        rules = list(rl.rules)
        if worst.test < 0:
            del rules[worst.rule]
        else:
            r = rules[worst.rule]
            rules[worst.rule] = Rule(tuple(t for k, t in enumerate(r.tests) if k != worst.test),
                                     r.label)
        rl = RuleList(tuple(rules), rl.default, rl.space)


def isotonic(c: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Weighted non-decreasing least-squares fit of ``c`` (pool-adjacent-violators, scipy's)."""
    from scipy.optimize import isotonic_regression  # imported by the band fit only

    return isotonic_regression(c, weights=w, increasing=True).x


Band = tuple[float, float, float]  # (lo, hi, centre) in the oriented readings u


def _holds_errors(u: np.ndarray, c: np.ndarray, v: float, lo: float, hi: float,
                  min_samples: int) -> bool:
    """Whether ``(lo, hi]`` holds ``min_samples`` readings the threshold ``v`` misclassifies."""
    wrong = (u > v) != c.astype(bool)
    return int(np.count_nonzero(wrong & (u > lo) & (u <= hi))) >= min_samples


def band_of(u: np.ndarray, c: np.ndarray, v: float, band_tau: float, min_samples: int
            ) -> Band | None:
    """The interval of ``u`` where the monotone estimate of ``P(c = 1 | u)`` is in
    ``(1 - band_tau, band_tau)``, its ends halfway to the nearest reliable readings, and the
    estimate's 0.5 crossing; None unless it holds ``min_samples`` readings ``v`` misclassifies."""
    if u.size == 0:
        return None
    order = np.argsort(u, kind="stable")
    us, cs = u[order], c[order].astype(np.float64)
    vals, first, counts = np.unique(us, return_index=True, return_counts=True)
    p = isotonic(np.add.reduceat(cs, first) / counts, counts.astype(np.float64))
    idx = np.flatnonzero((p > 1 - band_tau) & (p < band_tau))
    if idx.size == 0:
        return None
    i0, i1 = int(idx[0]), int(idx[-1])
    # ends halfway to the nearest reliable reading, or just beyond the last reading
    lo = (vals[i0 - 1] + vals[i0]) / 2 if i0 > 0 else np.nextafter(vals[i0], -np.inf)
    hi = (vals[i1] + vals[i1 + 1]) / 2 if i1 + 1 < vals.size else np.nextafter(vals[i1], np.inf)
    if not _holds_errors(u, c, v, lo, hi, min_samples):
        return None
    k = int(np.searchsorted(p, 0.5))  # first reading with estimate >= 0.5
    centre = (vals[k - 1] + vals[k]) / 2 if 0 < k < vals.size else (lo + hi) / 2
    return float(lo), float(hi), float(min(max(centre, lo), hi))


#: A band is a boundary, not the bulk: one holding more than this share of the informative
#: readings is not added (errors spread over the whole range are not threshold noise).
BAND_MAX_SHARE = 0.5
#: Lapse rate of the logistic band model: the share of outcomes that follow no threshold (a
#: stray failure far from the boundary costs log(LAPSE), it does not widen the band).
LAPSE = 0.01


#: Elements per block of the logistic grid's work arrays (2 MiB of float64 each): the grid has
#: 81 x 48 cells per reading, so whole-grid arrays cost ~31 KB per reading (3 GB at 100k
#: experiences, issue 20); blocks over the grid keep the memory flat and every cell's value
#: bit for bit what the whole-grid arrays gave (same element operations, each cell's sum over
#: the readings is the same contiguous reduction). 8 MiB blocks (1 << 20) made a ~33 MB spike
#: of learn-conditions' peak (four live work arrays) at every log size.
LL_BLOCK = 1 << 18


def _log_likelihoods(u: np.ndarray, cf: np.ndarray, centres: np.ndarray, scales: np.ndarray
                     ) -> np.ndarray:
    """``ll[i, j]``: the log-likelihood of the lapse-logistic model with centre ``centres[i]``
    and scale ``scales[j]`` over the readings ``u`` with outcomes ``cf``, computed in blocks of
    at most :data:`LL_BLOCK` elements (or one row of the readings)."""
    ll = np.empty((centres.size, scales.size))
    rows = max(1, LL_BLOCK // max(u.size, 1))  # (centre, scale) cells per block
    per = max(1, rows // scales.size)  # centres per block when whole scale rows fit
    if rows >= scales.size:
        for i0 in range(0, centres.size, per):
            c = centres[i0:i0 + per]
            z = (u[None, None, :] - c[:, None, None]) / scales[None, :, None]
            p = LAPSE + (1 - 2 * LAPSE) / (1 + np.exp(-np.clip(z, -50, 50)))
            ll[i0:i0 + per] = (cf * np.log(p) + (1 - cf) * np.log1p(-p)).sum(axis=2)
        return ll
    for i, c0 in enumerate(centres):
        d = u - c0
        for j0 in range(0, scales.size, rows):
            z = d[None, :] / scales[j0:j0 + rows, None]
            p = LAPSE + (1 - 2 * LAPSE) / (1 + np.exp(-np.clip(z, -50, 50)))
            ll[i, j0:j0 + rows] = (cf * np.log(p) + (1 - cf) * np.log1p(-p)).sum(axis=1)
    return ll


def logistic_band(u: np.ndarray, c: np.ndarray, v: float, band_tau: float, min_samples: int
                  ) -> Band | None:
    """The band ``centre +- s * logit(band_tau)`` of the maximum-likelihood logistic model
    ``P(c = 1 | u) = LAPSE + (1 - 2 LAPSE) / (1 + exp(-(u - centre) / s))``, fitted on a grid
    (centre near the threshold ``v``: first within its 20 nearest readings, ``s`` log-spaced
    up to half the readings' span); None
    unless it holds ``min_samples`` readings the threshold ``v`` misclassifies."""
    if u.size < 2:
        return None
    r = float(np.sort(np.abs(u - v))[min(20, u.size - 1)])
    span = float(u.max() - u.min())
    if not (r > 0 and span > 0):  # one distinct reading: no transition to fit
        return None
    cf = c.astype(np.float64)
    scales = np.geomspace(span / 1e5, span / 2, 48)
    for _ in range(4):  # widen the centre grid while the best centre is on its edge
        centres = v + np.linspace(-r, r, 81)
        ll = _log_likelihoods(u, cf, centres, scales)
        ic, js = np.unravel_index(int(np.argmax(ll)), ll.shape)
        if 0 < ic < centres.size - 1:
            break
        r *= 2
    half = scales[js] * math.log(band_tau / (1 - band_tau)) if band_tau < 1 else span
    lo, hi = centres[ic] - half, centres[ic] + half
    if not _holds_errors(u, c, v, lo, hi, min_samples):
        return None
    return float(lo), float(hi), float(centres[ic])


def add_bands(rl: RuleList, X: np.ndarray, y: np.ndarray, band_tau: float,
              min_samples: int = 2, method: str = "logistic") -> RuleList:
    """Insert an undetermined band before every definite rule at each noisy numeric threshold.

    ``band_tau`` in (0.5, 1]: purity below which a reading is undetermined; <= 0.5 returns
    ``rl``."""
    if band_tau <= 0.5:
        return rl
    X = np.asarray(X, dtype=np.float64)
    y = np.asarray(y).astype(object)
    reg = rl.regions(X)
    out: list[Rule] = []
    for i, r in enumerate(rl.rules):
        if r.label == UNDETERMINED:
            out.append(r)
            continue
        rest = _rest(rl, i, X)
        definite = rest != UNDETERMINED
        ok_in = y == r.label
        ok_out = (rest == y) & definite
        moved = list(r.tests)
        for j, t in enumerate(r.tests):
            if rl.space[t.f].kind != "num":
                continue
            col = X[:, t.f]
            others = _others(r, j, X)
            info = (reg >= i) & others & definite & (ok_in != ok_out) & ~np.isnan(col)
            sign = 1.0 if t.op == ">" else -1.0  # inside (the rule's side) is high
            u, cu, vu = sign * col[info], ok_in[info], sign * t.value
            found = []
            if method in ("logistic", "both"):  # first: its centre is the one shown
                found.append(logistic_band(u, cu, vu, band_tau, min_samples))
            if method in ("isotonic", "both"):
                found.append(band_of(u, cu, vu, band_tau, min_samples))
            ends = [b for b in found if b is not None
                    and np.count_nonzero((u > b[0]) & (u <= b[1])) <= BAND_MAX_SHARE * u.size]
            if not ends:
                continue
            # the centre shown: the logistic fit's; the monotone estimate's only on its own
            centre = found[0][2] if found[0] is not None else None
            band = (min(b[0] for b in ends), max(b[1] for b in ends))
            lo, hi = sorted((sign * band[0], sign * band[1]))  # no reading on an end
            tests = (Test(t.f, ">", float(lo)), Test(t.f, "<=", float(hi)))
            out.append(Rule(tests + tuple(x for k, x in enumerate(r.tests) if k != j),
                            UNDETERMINED))
            if centre is not None and lo <= t.value <= hi:  # inside its band the threshold
                moved[j] = Test(t.f, t.op, sign * centre)  # decides nothing: show the centre
        out.append(Rule(tuple(moved), r.label))
    return RuleList(tuple(out), rl.default, rl.space)
