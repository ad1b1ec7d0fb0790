"""The data side of one rule-list search (paper 2.1-2.2): tests, masks, fitness, random material.

Genome
    An ordered list of rules, each a conjunction of tests. A test is a tuple
    ``(feature column, operator, value)``: ``<=`` / ``>`` on a numeric feature with a threshold
    drawn from the data (a midpoint between sorted distinct values), ``==`` / ``!=`` on a boolean
    or categorical code. A *relational* test (features.py ``FeatureSpace.pairs``) compares two
    columns: operator ``r<=`` / ``r>`` / ``r==`` / ``r!=`` and the value is the other column.

Labels and fitness (how "undetermined" is learned, paper 2.2)
    Every rule's label (and the default's) is set, at every evaluation, to the best label of the
    region it covers (first match wins). For a region with ``n`` samples of which ``n_c`` have
    class ``c``::

        score(label = c)            = n_c - (n - n_c)        # correct minus wrong
        score(label = undetermined) = n * (2 * tau - 1)

    so a region is labelled undetermined iff its majority share is below the purity threshold
    ``tau`` (``tau = 0.5`` disables undetermined). The fitness of a rule list is::

        fitness = sum(region scores) / N - rule_penalty * n_rules - test_penalty * n_tests

    The penalty is the pressure towards fewer and more general rules (Figure 1).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from afford.conditions.features import FeatureSpace
from afford.conditions.rules import Test, compare, make_test

if TYPE_CHECKING:
    from afford.conditions.gaconfig import GAConfig

GTest = tuple[int, str, float]
GRule = tuple[GTest, ...]
Genome = tuple[GRule, ...]


def canon_rule(tests: Iterable[GTest]) -> GRule:
    return tuple(sorted(set(tests)))


def is_relational(t: GTest) -> bool:
    return t[1][0] == "r"


def to_test(space: FeatureSpace, t: GTest) -> Test:
    f, op, v = t
    if is_relational(t):
        return make_test(space, f, op[1:], 0.0, int(v))
    return make_test(space, f, op, v)


def scores(counts: np.ndarray, tau: float) -> np.ndarray:
    """Vectorised region scores over the last axis (class counts); see the module docstring."""
    n = counts.sum(axis=-1)
    best = (2.0 * counts - n[..., None]).max(axis=-1) if counts.shape[-1] else np.zeros_like(n)
    if tau > 0.5:
        best = np.maximum(best, n * (2.0 * tau - 1.0))
    return best


class Problem:
    """The training data, candidate thresholds, caches and fitness of one search."""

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
        # declared relational tests that are not constant on the data; the pre-issue-14 search
        # (beam 0) had none and keeps its exact random stream, so it proposes none
        self.pairs: list[tuple[int, int]] = []
        for i, j in (space.pairs if cfg.beam else ()):
            ops = ("<=", ">") if self.kinds[i] == "num" else ("==", "!=")
            m = compare(X[:, i], ops[0], X[:, j])
            if 0 < int(np.count_nonzero(m)) < self.n or \
                    0 < int(np.count_nonzero(compare(X[:, i], ops[1], X[:, j]))) < self.n:
                self.pairs.append((i, j))
        self._tmask: dict[GTest, np.ndarray] = {}
        self._rmask: dict[GRule, np.ndarray] = {}
        self._fit: dict[Genome, tuple[float, tuple[int, ...]]] = {}
        #: the fittest rule list evaluated so far (first of equals) and its fitness: what
        #: :func:`afford.conditions.ga.evolve` compares its result with (issue 21)
        self.best_seen: Genome = ()
        self.best_seen_fit = -np.inf

    # -- masks and fitness --------------------------------------------------------------------
    def test_mask(self, t: GTest) -> np.ndarray:
        m = self._tmask.get(t)
        if m is None:
            # a pure cache: bounded by entries and by bytes (n booleans per mask), so that a
            # 1M-sample problem keeps it near 32 MiB instead of ~1 GB
            if len(self._tmask) > 50_000 or len(self._tmask) * max(self.n, 1) > (32 << 20):
                self._tmask.clear()
            f, op, v = t
            if is_relational(t):
                m = compare(self.X[:, f], op[1:], self.X[:, int(v)])
            else:
                m = compare(self.X[:, f], op, v)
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

    def counts(self, cover: np.ndarray) -> list[int]:
        nr = int(np.count_nonzero(cover))
        if self.K == 2:
            c1 = int(np.count_nonzero(cover & self.ymask[1]))
            return [nr - c1, c1]
        return [int(np.count_nonzero(cover & ym)) for ym in self.ymask]

    def region(self, cover: np.ndarray) -> tuple[float, int]:
        counts = self.counts(cover)
        nr = sum(counts)
        if nr == 0:
            return 0.0, self.fallback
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
            s, lab = self.region(cover)
            total += s
            labels.append(lab)
        s, lab = self.region(remaining)
        total += s
        labels.append(lab)
        fit = total / max(self.n, 1) - self.penalty(g)
        out = (fit, tuple(labels))
        if fit > self.best_seen_fit:
            self.best_seen, self.best_seen_fit = g, fit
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

    def wrong(self, g: Genome) -> np.ndarray:
        """Indices of the samples ``g`` classifies wrongly (a definite, wrong label)."""
        _, labels = self.evaluate(g)
        lab = np.asarray(labels)[self.assignment(g)]
        return np.flatnonzero((lab != self.y) & (lab != self.U))

    # -- random material -----------------------------------------------------------------------
    def random_test(self) -> GTest | None:
        if not self.usable:
            return None
        rng = self.rng
        n_pairs = len(self.pairs)
        if n_pairs and rng.random() < n_pairs / (n_pairs + len(self.usable)):
            i, j = self.pairs[int(rng.integers(n_pairs))]
            ops = ("r<=", "r>") if self.kinds[i] == "num" else ("r==", "r!=")
            return (i, ops[int(rng.integers(2))], float(j))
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

    def relational_tests(self, s: int) -> list[GTest]:
        """The declared relational tests sample ``s`` passes."""
        out: list[GTest] = []
        for i, j in self.pairs:
            ops = ("r<=", "r>") if self.kinds[i] == "num" else ("r==", "r!=")
            for op in ops:
                t = (i, op, float(j))
                if self.test_mask(t)[s]:
                    out.append(t)
        return out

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
        rel = self.relational_tests(s) if self.pairs else []
        if rel and rng.random() < 0.3:
            tests[int(rng.integers(len(tests)))] = rel[int(rng.integers(len(rel)))]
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
