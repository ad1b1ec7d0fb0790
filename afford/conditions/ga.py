"""A genetic algorithm that evolves rule lists (paper 2.1), and a scikit-learn-style estimator.

Genome
    An ordered list of rules, each a conjunction of tests ``(feature, op, value)``. Thresholds
    are drawn from the data: midpoints between sorted distinct values of a feature.

Labels and fitness (how "undetermined" is learned, paper 2.2)
    Rule labels are not evolved blindly: every rule's label (and the default's) is set, at every
    evaluation, to the best label of the region it covers (first match wins). For a region with
    ``n`` samples of which ``n_c`` have class ``c``::

        score(label = c)            = n_c - (n - n_c)        # correct minus wrong
        score(label = undetermined) = n * (2 * tau - 1)

    so a region is labelled undetermined iff its majority share is below the purity threshold
    ``tau`` (``tau = 0.5`` disables undetermined: 2-class split classifiers). The fitness of a
    rule list is::

        fitness = sum(region scores) / N - rule_penalty * n_rules - test_penalty * n_tests

    The penalty is the pressure towards fewer and more general rules: a rule must gain more
    than ``rule_penalty * N / 2`` correctly classified samples to pay for itself. On little data
    every sample is worth a lot, so the classifier over-specialises (Figure 1), and becomes
    general as data grows.

Search
    Tournament selection, one-point crossover of rule lists, mutation (threshold moves, operator
    flips, test replacement / insertion / removal, rule insertion / removal / swap, covering of
    a misclassified sample), elitism, and a share of fresh random individuals every generation.
    Every ``refine_every`` generations and at the end the best rule list is improved by an exact
    local refinement of each numeric threshold (the threshold is moved to the best midpoint of
    the samples that reach its rule, all other tests fixed), then pruned (tests and rules are
    removed while the fitness does not drop). Refinement puts learned thresholds into the gap
    between the nearest samples on either side of the true boundary.

All randomness comes from the ``numpy.random.Generator`` passed in: the same seed gives the same
rules.

Size: this module is over 400 lines on purpose. It is one algorithm read top to bottom (problem,
operators, refinement, the loop, the estimator); the rule-learner issue replaces it as a whole.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import Field, model_validator

from afford.conditions.features import FeatureSpace
from afford.conditions.rules import UNDETERMINED, Rule, RuleList, make_test
from afford.config import StrictModel, key_error

# A test in the GA: (feature column, operator, encoded value); a rule: sorted tuple of tests.
GTest = tuple[int, str, float]
GRule = tuple[GTest, ...]
Genome = tuple[GRule, ...]


class GAConfig(StrictModel):
    """Settings of the genetic algorithm that evolves one rule list.

    Bounds keep one GA run finite (population * generations rule-list evaluations over the
    data, at most 5000 * 10 000); cross-checks: ``elite`` and ``tournament`` <= ``population``,
    elites plus fresh random lists leave room for children, ``init_rules`` <= ``max_rules``.
    """

    population: int = Field(60, ge=4, le=5000,
                            description="rule lists per generation; [4, 5000]")
    generations: int = Field(120, ge=1, le=10_000,
                             description="maximum number of generations; [1, 10000]")
    patience: int = Field(
        30, ge=1, le=10_000,
        description="stop after this many generations without a better best fitness; [1, 10000]"
    )
    tournament: int = Field(3, ge=1, le=5000,
                            description="tournament size of parent selection; [1, population]")
    elite: int = Field(
        2, ge=0, le=5000,
        description="best rule lists copied unchanged to the next generation; [0, population)"
    )
    crossover: float = Field(
        0.6, ge=0, le=1, allow_inf_nan=False,
        description="probability a child is made by crossover; [0, 1]"
    )
    random_share: float = Field(
        0.1, ge=0, le=0.9, allow_inf_nan=False,
        description="share of fresh random rule lists in every generation; [0, 0.9]"
    )
    max_rules: int = Field(10, ge=1, le=100, description="maximum rules per rule list; [1, 100]")
    max_tests: int = Field(4, ge=1, le=50, description="maximum tests per rule; [1, 50]")
    init_rules: int = Field(3, ge=1, le=100, description="maximum rules in a fresh random rule "
                                                         "list; [1, max_rules]")
    rule_penalty: float = Field(0.01, ge=0, le=1, allow_inf_nan=False,
                                description="fitness cost per rule; [0, 1] (the data term of "
                                            "the fitness lies in [-1, 1])")
    test_penalty: float = Field(0.002, ge=0, le=1, allow_inf_nan=False,
                                description="fitness cost per test; [0, 1]")
    refine_every: int = Field(
        10, ge=0, le=10_000,
        description="refine + prune the best rule list every N generations (0: only at the "
                    "end); [0, 10000]",
    )

    @model_validator(mode="after")
    def _cross_checks(self) -> GAConfig:
        pop = self.population
        if self.tournament > pop:
            raise key_error("tournament", f"expected <= population ({pop}), got {self.tournament}")
        if self.elite >= pop:
            raise key_error("elite", f"expected < population ({pop}), got {self.elite}")
        n_random = int(round(self.random_share * pop))
        if self.elite + n_random >= pop:
            raise key_error("elite", f"elite + round(random_share * population) must be < "
                                     f"population ({pop}) to leave room for children, got "
                                     f"{self.elite} + {n_random}")
        if self.init_rules > self.max_rules:
            raise key_error("init_rules", f"expected <= max_rules ({self.max_rules}), got "
                                          f"{self.init_rules}")
        return self


def _scores(counts: np.ndarray, tau: float) -> np.ndarray:
    """Vectorised region scores over the last axis (class counts); see the module docstring."""
    n = counts.sum(axis=-1)
    best = (2.0 * counts - n[..., None]).max(axis=-1) if counts.shape[-1] else np.zeros_like(n)
    if tau > 0.5:
        best = np.maximum(best, n * (2.0 * tau - 1.0))
    return best


class _Problem:
    """The training data, candidate thresholds, caches and fitness of one GA run."""

    def __init__(self, X: np.ndarray, y: np.ndarray, n_classes: int, space: FeatureSpace,
                 cfg: GAConfig, tau: float, rng: np.random.Generator) -> None:
        self.X = X
        self.y = y
        self.n = X.shape[0]
        self.K = n_classes
        self.U = n_classes  # label index of "undetermined"
        self.space = space
        self.cfg = cfg
        self.tau = tau
        self.rng = rng
        self.ones = np.ones(self.n, dtype=bool)
        self.ymask = [y == k for k in range(n_classes)]
        counts = np.bincount(y, minlength=n_classes) if self.n else np.zeros(n_classes)
        self.fallback = int(np.argmax(counts)) if n_classes else 0
        self.kinds = [f.kind for f in space.features]
        self.mids: dict[int, np.ndarray] = {}
        self.values: dict[int, np.ndarray] = {}
        self.usable: list[int] = []
        for f in range(space.dim):
            col = X[:, f]
            distinct = np.unique(col[~np.isnan(col)])
            if self.kinds[f] == "num":
                if distinct.size >= 2:
                    self.mids[f] = (distinct[:-1] + distinct[1:]) / 2.0
                    self.usable.append(f)
            else:
                self.values[f] = distinct
                if distinct.size >= 1 and not (distinct.size == 1 and not np.isnan(col).any()):
                    self.usable.append(f)
        self._tmask: dict[GTest, np.ndarray] = {}
        self._rmask: dict[GRule, np.ndarray] = {}
        self._fit: dict[Genome, tuple[float, tuple[int, ...]]] = {}

    # -- masks and fitness --------------------------------------------------------------------
    def test_mask(self, t: GTest) -> np.ndarray:
        m = self._tmask.get(t)
        if m is None:
            # a pure cache: bounded by entries and by bytes (n booleans per mask), so that a
            # 1M-sample problem keeps it near 32 MiB instead of ~1 GB
            if len(self._tmask) > 50_000 or len(self._tmask) * max(self.n, 1) > (32 << 20):
                self._tmask.clear()
            col = self.X[:, t[0]]
            op, v = t[1], t[2]
            if op == "<=":
                m = col <= v
            elif op == ">":
                m = col > v
            elif op == "==":
                m = col == v
            else:
                m = (col != v) & ~np.isnan(col)
            self._tmask[t] = m
        return m

    def rule_mask(self, r: GRule) -> np.ndarray:
        m = self._rmask.get(r)
        if m is None:
            if len(self._rmask) > 50_000 or len(self._rmask) * max(self.n, 1) > (32 << 20):
                self._rmask.clear()
            m = self.ones
            for t in r:
                m = m & self.test_mask(t)
            self._rmask[r] = m
        return m

    def _region(self, cover: np.ndarray) -> tuple[float, int]:
        nr = int(np.count_nonzero(cover))
        if nr == 0:
            return 0.0, self.fallback
        if self.K == 2:
            c1 = int(np.count_nonzero(cover & self.ymask[1]))
            counts = [nr - c1, c1]
        else:
            counts = [int(np.count_nonzero(cover & ym)) for ym in self.ymask]
        best = int(np.argmax(counts))
        sc = 2.0 * counts[best] - nr
        if self.tau > 0.5 and nr * (2.0 * self.tau - 1.0) > sc:
            return nr * (2.0 * self.tau - 1.0), self.U
        return sc, best

    def penalty(self, g: Genome) -> float:
        return (self.cfg.rule_penalty * len(g)
                + self.cfg.test_penalty * sum(len(r) for r in g))

    def evaluate(self, g: Genome) -> tuple[float, tuple[int, ...]]:
        """(fitness, label index per region incl. the default) — memoised."""
        hit = self._fit.get(g)
        if hit is not None:
            return hit
        if len(self._fit) > 100_000:
            self._fit.clear()
        remaining = self.ones
        total = 0.0
        labels: list[int] = []
        for r in g:
            m = self.rule_mask(r)
            cover = m & remaining
            remaining = remaining & ~m
            s, lab = self._region(cover)
            total += s
            labels.append(lab)
        s, lab = self._region(remaining)
        total += s
        labels.append(lab)
        fit = total / max(self.n, 1) - self.penalty(g)
        out = (fit, tuple(labels))
        self._fit[g] = out
        return out

    def assignment(self, g: Sequence[GRule], skip: int = -1) -> np.ndarray:
        """Region index per sample (len(g) = default); rule ``skip`` is left out."""
        out = np.full(self.n, len(g), dtype=np.int64)
        free = self.ones.copy()
        for j, r in enumerate(g):
            if j == skip:
                continue
            m = self.rule_mask(r) & free
            out[m] = j
            free &= ~m
        return out

    # -- random material -----------------------------------------------------------------------
    def random_test(self) -> GTest | None:
        if not self.usable:
            return None
        rng = self.rng
        f = self.usable[int(rng.integers(len(self.usable)))]
        kind = self.kinds[f]
        if kind == "num":
            mids = self.mids[f]
            return (f, "<=" if rng.random() < 0.5 else ">", float(mids[rng.integers(mids.size)]))
        vals = self.values[f]
        if kind == "bool":
            return (f, "==", 1.0 if rng.random() < 0.5 else 0.0)
        op = "==" if rng.random() < 0.7 else "!="
        return (f, op, float(vals[rng.integers(vals.size)]))

    def covering_test(self, s: int, f: int) -> GTest | None:
        """A random test over feature ``f`` that sample ``s`` passes (None if impossible)."""
        rng = self.rng
        v = self.X[s, f]
        kind = self.kinds[f]
        if np.isnan(v):
            return None
        if kind == "bool":
            return (f, "==", float(v))
        if kind == "cat":
            vals = self.values[f]
            others = vals[vals != v]
            if others.size and rng.random() < 0.3:
                return (f, "!=", float(others[rng.integers(others.size)]))
            return (f, "==", float(v))
        mids = self.mids.get(f)
        if mids is None:
            return None
        i = int(np.searchsorted(mids, v))  # mids[:i] < v <= mids[i:]
        if rng.random() < 0.5 and i < mids.size:
            return (f, "<=", float(mids[rng.integers(i, mids.size)]))
        if i > 0:
            return (f, ">", float(mids[rng.integers(0, i)]))
        if i < mids.size:
            return (f, "<=", float(mids[rng.integers(i, mids.size)]))
        return None

    def covering_rule(self, s: int) -> GRule:
        rng = self.rng
        feats = [f for f in self.usable if not np.isnan(self.X[s, f])]
        if not feats:
            return ()
        k = int(rng.integers(1, min(self.cfg.max_tests, len(feats)) + 1))
        chosen = rng.choice(len(feats), size=k, replace=False)
        tests = [self.covering_test(s, feats[int(c)]) for c in chosen]
        return canon_rule(t for t in tests if t is not None)

    def grow_rule(self, s: int, free: np.ndarray) -> GRule:
        """Greedy sequential covering (FOIL gain) of sample ``s`` among the ``free`` samples:
        add tests that ``s`` passes while they make the rule purer for ``s``'s class."""
        rng = self.rng
        pos_mask = self.ymask[int(self.y[s])]
        cover = free
        tests: list[GTest] = []
        for _ in range(self.cfg.max_tests):
            tot = int(np.count_nonzero(cover))
            pos = int(np.count_nonzero(cover & pos_mask))
            if tot == 0 or pos == tot:
                break
            base = np.log2(pos / tot)
            best: tuple[float, GTest] | None = None
            for f in self.usable:
                # distinct candidates in draw order (a set's order would follow string
                # hashing, which changes between processes, and so would the rules)
                cands = dict.fromkeys(self.covering_test(s, f) for _ in range(3))
                for t in cands:
                    if t is None or t in tests:
                        continue
                    m = cover & self.test_mask(t)
                    n1 = int(np.count_nonzero(m))
                    p1 = int(np.count_nonzero(m & pos_mask))
                    if p1 == 0:
                        continue
                    gain = p1 * (np.log2(p1 / n1) - base) + 1e-6 * rng.random()
                    if best is None or gain > best[0]:
                        best = (gain, t)
            if best is None or best[0] <= 1e-5:
                break
            tests.append(best[1])
            cover = cover & self.test_mask(best[1])
        return canon_rule(tests)

    def random_rule(self) -> GRule:
        if self.n and self.rng.random() < 0.6:
            return self.covering_rule(int(self.rng.integers(self.n)))
        k = int(self.rng.integers(1, self.cfg.max_tests + 1))
        return canon_rule(t for t in (self.random_test() for _ in range(k)) if t is not None)

    def random_genome(self) -> Genome:
        k = int(self.rng.integers(0, self.cfg.init_rules + 1))
        return tuple(r for r in (self.random_rule() for _ in range(k)) if r)


def canon_rule(tests: Any) -> GRule:
    return tuple(sorted(set(tests)))


# -- variation operators ------------------------------------------------------------------------

def _tournament(fits: np.ndarray, k: int, rng: np.random.Generator) -> int:
    idx = rng.integers(fits.size, size=k)
    return int(idx[np.argmax(fits[idx])])


def _crossover(a: Genome, b: Genome, max_rules: int, rng: np.random.Generator) -> Genome:
    i = int(rng.integers(len(a) + 1))
    j = int(rng.integers(len(b) + 1))
    return (a[:i] + b[j:])[:max_rules]


def _mutate(p: _Problem, g: Genome) -> Genome:
    rng = p.rng
    cfg = p.cfg
    rules = [list(r) for r in g]
    op = int(rng.integers(10))
    n_tests = sum(len(r) for r in rules)
    if not rules or op == 0:  # insert a random rule
        if len(rules) < cfg.max_rules:
            r = p.random_rule()
            if r:
                rules.insert(int(rng.integers(len(rules) + 1)), list(r))
    elif op == 1 and p.n:  # cover a misclassified sample with a new rule in front of its region
        fit, labels = p.evaluate(g)
        reg = p.assignment(g)
        lab = np.asarray(labels)[reg]
        wrong = np.flatnonzero((lab != p.y) & (lab != p.U))
        if wrong.size and len(rules) < cfg.max_rules:
            s = int(wrong[rng.integers(wrong.size)])
            pos = int(rng.integers(int(reg[s]) + 1))
            if rng.random() < 0.5:
                r = p.covering_rule(s)
            else:
                free = p.ones
                for q in g[:pos]:
                    free = free & ~p.rule_mask(q)
                r = p.grow_rule(s, free)
            if r:
                rules.insert(pos, list(r))
    elif op == 2:  # remove a rule
        del rules[int(rng.integers(len(rules)))]
    elif op == 3 and len(rules) >= 2:  # swap two rules
        i, j = rng.choice(len(rules), size=2, replace=False)
        rules[i], rules[j] = rules[j], rules[i]
    elif op == 4:  # add a test to a rule
        r = rules[int(rng.integers(len(rules)))]
        if len(r) < cfg.max_tests:
            t = p.random_test()
            if t is not None:
                r.append(t)
    elif op == 5 and n_tests:  # remove a test
        r = rules[int(rng.integers(len(rules)))]
        if r:
            del r[int(rng.integers(len(r)))]
    elif op == 6 and n_tests:  # replace a test
        r = rules[int(rng.integers(len(rules)))]
        t = p.random_test()
        if r and t is not None:
            r[int(rng.integers(len(r)))] = t
    elif n_tests:  # ops 7-9: move a threshold / flip an operator / change a category
        r = rules[int(rng.integers(len(rules)))]
        if r:
            k = int(rng.integers(len(r)))
            f, o, v = r[k]
            kind = p.kinds[f]
            if kind == "num":
                mids = p.mids[f]
                if op == 8:
                    o = ">" if o == "<=" else "<="
                else:
                    i = int(np.searchsorted(mids, v))
                    step = int(rng.geometric(0.15)) * (1 if rng.random() < 0.5 else -1)
                    v = float(mids[int(np.clip(i + step, 0, mids.size - 1))])
            elif kind == "bool":
                v = 1.0 - v
            else:
                if op == 8:
                    o = "!=" if o == "==" else "=="
                else:
                    vals = p.values[f]
                    v = float(vals[rng.integers(vals.size)])
            r[k] = (f, o, v)
    out = tuple(canon_rule(r) for r in rules)
    return tuple(r for r in out if r)


# -- local search -------------------------------------------------------------------------------

def _refine_threshold(p: _Problem, g: list[GRule], i: int, k: int) -> bool:
    """Move numeric threshold k of rule i to its best position (exact, all else fixed)."""
    rule = g[i]
    f, op, v = rule[k]
    L = len(g)
    K = p.K
    free = p.ones  # not covered by an earlier rule
    for r in g[:i]:
        free = free & ~p.rule_mask(r)
    others = p.ones  # passes the other tests of rule i
    for j, t in enumerate(rule):
        if j != k:
            others = others & p.test_mask(t)
    C = free & others
    assign = p.assignment(g, skip=i)  # region of each sample when rule i does not cover it
    col = p.X[:, f]
    inC = C & ~np.isnan(col)
    idx = np.flatnonzero(inC)
    if idx.size < 2:
        return False
    base = np.zeros((L + 1) * K)
    rest = ~inC
    np.add.at(base, assign[rest] * K + p.y[rest], 1.0)
    order = idx[np.argsort(col[idx], kind="stable")]
    vals = col[order]
    m = vals.size
    onehot = np.zeros((m, (L + 1) * K))
    onehot[np.arange(m), assign[order] * K + p.y[order]] = 1.0
    cum = np.zeros((m + 1, (L + 1) * K))
    np.cumsum(onehot, axis=0, out=cum[1:])
    tot = cum[m]
    cum_cls = cum.reshape(m + 1, L + 1, K).sum(axis=1)  # class counts of the first p samples
    if op == "<=":  # the first p sorted samples are covered by rule i
        covered = cum_cls
        others = base + tot - cum
    else:  # the last m - p are covered
        covered = cum_cls[m] - cum_cls
        others = base + cum
    total = _scores(covered, p.tau) + _scores(others.reshape(m + 1, L + 1, K), p.tau).sum(axis=1)
    # candidate cut positions: between two distinct sorted values
    ps = np.flatnonzero(vals[1:] > vals[:-1]) + 1
    if ps.size == 0:
        return False
    cand = total[ps]
    cur_p = int(np.searchsorted(vals, v, side="right"))
    best = cand.max()
    if total[cur_p] >= best - 1e-9 and (cur_p == 0 or cur_p == m):
        return False  # the test is empty / redundant on its rule; pruning decides
    # Runs of equally good consecutive cuts: any threshold between the sample before the run's
    # first cut and the sample after its last cut scores the same. Take the centre of that
    # range (largest margin to the samples that matter), for the run nearest the current value.
    good = np.flatnonzero(cand >= best - 1e-9)
    breaks = np.flatnonzero(np.diff(good) > 1)
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [good.size - 1]])
    lo = vals[ps[good[starts]] - 1]
    hi = vals[ps[good[ends]]]
    dist = np.where(v < lo, lo - v, np.where(v > hi, v - hi, 0.0))
    j = int(np.argmin(dist))
    new_v = float((lo[j] + hi[j]) / 2.0)
    if new_v == v:
        return False
    new_rule = list(rule)
    new_rule[k] = (f, op, new_v)
    g[i] = canon_rule(new_rule)
    return True


def _refine(p: _Problem, g: Genome, passes: int = 3) -> Genome:
    gl = list(g)
    for _ in range(passes):
        changed = False
        for i in range(len(gl)):
            for k in range(len(gl[i])):
                if k < len(gl[i]) and p.kinds[gl[i][k][0]] == "num":
                    before = p.evaluate(tuple(gl))[0]
                    old = gl[i]
                    if _refine_threshold(p, gl, i, k):
                        if p.evaluate(tuple(gl))[0] < before - 1e-12:
                            gl[i] = old  # never worse (guards against tie handling)
                        else:
                            changed = True
        if not changed:
            break
    return tuple(gl)


def _prune(p: _Problem, g: Genome) -> Genome:
    """Remove rules and tests while the fitness does not drop (fewer, more general rules)."""
    cur = g
    fit = p.evaluate(cur)[0]
    improved = True
    while improved:
        improved = False
        for i in range(len(cur)):
            cand = cur[:i] + cur[i + 1:]
            f = p.evaluate(cand)[0]
            if f >= fit - 1e-12:
                cur, fit, improved = cand, f, True
                break
        if improved:
            continue
        for i in range(len(cur)):
            for k in range(len(cur[i])):
                r = cur[i][:k] + cur[i][k + 1:]
                cand = cur[:i] + ((r,) if r else ()) + cur[i + 1:]
                f = p.evaluate(cand)[0]
                if f >= fit - 1e-12:
                    cur, fit, improved = cand, f, True
                    break
            if improved:
                break
    return cur


def _prefer_boolean(p: _Problem, g: Genome) -> Genome:
    """Replace a test by a boolean test with the same mask on the data (``n_visible > 0.5`` ->
    ``visible(x)``): same fitness, simpler reading."""
    bools = [f for f in p.usable if p.kinds[f] == "bool"]
    out = []
    for r in g:
        tests = []
        for t in r:
            if p.kinds[t[0]] != "bool":
                m = p.test_mask(t)
                for f in bools:
                    for v in (1.0, 0.0):
                        if np.array_equal(p.test_mask((f, "==", v)), m):
                            t = (f, "==", v)
                            break
                    if p.kinds[t[0]] == "bool":
                        break
            tests.append(t)
        out.append(canon_rule(tests))
    return tuple(out)


def _specialise(p: _Problem, g: Genome) -> Genome:
    """Greedy hill-climbing: add to one rule the single test (with its exactly refined
    threshold) that raises the fitness most; repeat while it helps."""
    cur = g
    fit = p.evaluate(cur)[0]
    for _ in range(p.cfg.max_tests):
        best: tuple[float, Genome] | None = None
        for i, rule in enumerate(cur):
            if len(rule) >= p.cfg.max_tests:
                continue
            for f in p.usable:
                kind = p.kinds[f]
                cands: list[Genome] = []
                if kind == "num":
                    mids = p.mids[f]
                    for op in ("<=", ">"):
                        t = (f, op, float(mids[mids.size // 2]))
                        if t in rule:
                            continue
                        r = rule + (t,)
                        gl = list(cur[:i]) + [r] + list(cur[i + 1:])
                        _refine_threshold(p, gl, i, len(r) - 1)
                        cands.append(tuple(gl))
                else:
                    vals = p.values[f]
                    cands = [cur[:i] + (canon_rule(rule + ((f, op, float(v)),)),) + cur[i + 1:]
                             for v in vals for op in (("==",) if kind == "bool" else ("==", "!="))]
                for c in cands:
                    fc = p.evaluate(c)[0]
                    if fc > fit + 1e-12 and (best is None or fc > best[0]):
                        best = (fc, c)
        if best is None:
            break
        fit, cur = best
    return cur


def _polish(p: _Problem, g: Genome) -> Genome:
    for _ in range(3):
        new = _prefer_boolean(p, _prune(p, _refine(p, _specialise(p, g))))
        if new == g:
            break
        g = new
    return g


# -- the GA -------------------------------------------------------------------------------------

@dataclass
class GAResult:
    """The evolved rule list with its training fitness and the search's progress."""

    rule_list: RuleList
    fitness: float
    generations: int
    history: list[float]  # best fitness after each generation


def evolve(X: np.ndarray, y: Sequence[Any] | np.ndarray, config: GAConfig,
           rng: np.random.Generator, *, space: FeatureSpace | None = None, tau: float = 0.5,
           classes: Sequence[Any] | None = None,
           undetermined_label: Any = UNDETERMINED) -> GAResult:
    """Evolve a rule list predicting ``y`` from the feature matrix ``X`` (paper 2.1-2.2).

    ``classes`` fixes the class labels and their order (default: sorted distinct ``y``);
    regions whose majority share is below ``tau`` get ``undetermined_label``.
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng: expected a numpy.random.Generator, got {type(rng).__name__}")
    if not 0.5 <= tau <= 1.0:
        raise ValueError(f"tau: expected a purity threshold in [0.5, 1], got {tau}")
    X = np.asarray(X, dtype=np.float64)
    if X.ndim != 2:
        raise ValueError(f"X: expected a 2-D matrix, got shape {X.shape}")
    space = space or FeatureSpace.generic(X.shape[1])
    if space.dim != X.shape[1]:
        raise ValueError(f"X: expected {space.dim} columns, got {X.shape[1]}")
    y_list = list(y.tolist() if isinstance(y, np.ndarray) else y)
    if len(y_list) != X.shape[0]:
        raise ValueError(f"y: expected {X.shape[0]} labels (one per row), got {len(y_list)}")
    if classes is None:
        classes = sorted(set(y_list), key=lambda v: (str(type(v)), v))
    classes = list(classes)
    index = {c: i for i, c in enumerate(classes)}
    try:
        yi = np.array([index[v] for v in y_list], dtype=np.int64)
    except KeyError as e:
        raise ValueError(f"y: label {e.args[0]!r} not in classes {classes}") from None

    def to_rule_list(g: Genome, labels: tuple[int, ...]) -> RuleList:
        def lab(i: int) -> Any:
            return undetermined_label if i == len(classes) else classes[i]

        rules = tuple(
            Rule(tuple(make_test(space, f, o, v) for f, o, v in r), lab(labels[j]))
            for j, r in enumerate(g)
        )
        return RuleList(rules, lab(labels[-1]), space)

    if X.shape[0] == 0 or not classes:
        default = undetermined_label if tau > 0.5 or not classes else classes[0]
        return GAResult(RuleList((), default, space), 0.0, 0, [])

    p = _Problem(X, yi, len(classes), space, config, tau, rng)
    cfg = config
    pop: list[Genome] = [()] + [p.random_genome() for _ in range(cfg.population - 1)]
    fits = np.array([p.evaluate(g)[0] for g in pop])
    best_i = int(np.argmax(fits))
    best, best_fit = pop[best_i], float(fits[best_i])
    history: list[float] = []
    stale = 0
    gen = 0
    n_random = int(round(cfg.random_share * cfg.population))
    for gen in range(1, cfg.generations + 1):
        order = np.argsort(-fits, kind="stable")
        new: list[Genome] = [pop[int(i)] for i in order[: cfg.elite]]
        if cfg.refine_every and gen % cfg.refine_every == 0:
            new.append(_polish(p, best))
        new.extend(p.random_genome() for _ in range(n_random))
        while len(new) < cfg.population:
            a = pop[_tournament(fits, cfg.tournament, rng)]
            if rng.random() < cfg.crossover:
                b = pop[_tournament(fits, cfg.tournament, rng)]
                child = _crossover(a, b, cfg.max_rules, rng)
                if rng.random() < 0.5:
                    child = _mutate(p, child)
            else:
                child = _mutate(p, a)
            new.append(child)
        pop = new[: cfg.population]
        fits = np.array([p.evaluate(g)[0] for g in pop])
        i = int(np.argmax(fits))
        if fits[i] > best_fit + 1e-12:
            best, best_fit, stale = pop[i], float(fits[i]), 0
        else:
            stale += 1
        history.append(best_fit)
        if stale >= cfg.patience:
            break
    final = _polish(p, best)
    fit, labels = p.evaluate(final)
    if final and len(final[-1]) == 1 and p.kinds[final[-1][0][0]] == "bool" \
            and final[-1][0][2] == 0.0:
        # "...; !b -> l1; otherwise -> l2" reads better as "...; b -> l2; otherwise -> l1"
        f = final[-1][0][0]
        final = final[:-1] + (((f, "==", 1.0),),)
        fit, labels = p.evaluate(final)
    return GAResult(to_rule_list(final, labels), fit, gen, history)


# -- scikit-learn-style estimator ----------------------------------------------------------------

class RuleListClassifier:
    """A scikit-learn-style estimator over a plain numeric matrix (sklearn not required).

    Parameters are the :class:`GAConfig` fields plus ``tau`` (purity threshold; 0.5 = no
    undetermined) and ``random_state`` (int seed or numpy Generator). After ``fit``:
    ``rule_list_`` (a :class:`RuleList`), ``classes_``, ``fitness_``, ``n_generations_``.
    """

    _extra = ("tau", "random_state")

    def __init__(self, **params: Any) -> None:
        defaults = GAConfig().model_dump()
        defaults.update(tau=0.5, random_state=0)
        self._param_names = tuple(defaults)
        for k, v in defaults.items():
            setattr(self, k, v)
        self.set_params(**params)

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self._param_names}

    def set_params(self, **params: Any) -> RuleListClassifier:
        for k, v in params.items():
            if k not in self._param_names:
                raise ValueError(f"unknown parameter {k!r} for RuleListClassifier, expected one "
                                 f"of {', '.join(self._param_names)}")
            setattr(self, k, v)
        return self

    def _config(self) -> GAConfig:
        return GAConfig(**{k: getattr(self, k) for k in self._param_names if k not in self._extra})

    def fit(self, X: Any, y: Any, feature_names: Sequence[str] | None = None,
            categorical: Sequence[int | str] | None = None) -> RuleListClassifier:
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2:
            raise ValueError(f"X: expected a 2-D matrix, got shape {X.shape}")
        space = FeatureSpace.generic(X.shape[1], feature_names, categorical)
        y_arr = np.asarray(y)
        classes = sorted(np.unique(y_arr).tolist(), key=lambda v: (str(type(v)), v))
        rs = self.random_state
        rng = rs if isinstance(rs, np.random.Generator) else np.random.default_rng(rs)
        res = evolve(X, y_arr.tolist(), self._config(), rng, space=space, tau=float(self.tau),
                     classes=classes)
        self.rule_list_ = res.rule_list
        self.classes_ = np.asarray(classes)
        self.fitness_ = res.fitness
        self.n_generations_ = res.generations
        return self

    def predict(self, X: Any) -> np.ndarray:
        if not hasattr(self, "rule_list_"):
            raise RuntimeError("RuleListClassifier: call fit() before predict()")
        return self.rule_list_.predict(np.asarray(X, dtype=np.float64))

    def score(self, X: Any, y: Any) -> float:
        pred = self.predict(X)
        y_arr = np.asarray(y)
        return float(np.mean(pred.astype(object) == y_arr.astype(object))) if y_arr.size else 0.0

    def __repr__(self) -> str:
        return f"RuleListClassifier(tau={self.tau}, random_state={self.random_state!r})"
