"""Task-specific state splitting (paper 3.2, eq. 13-14): the splitter of the acquired representation.

Every ``split.every`` experiences the splitter looks at each (state s, action a) whose
experiences E_{a,s} changed enough since it was last examined (grown by ``retry_growth``, by a
fifth of that after a near miss, or for value splits a destination value moved by more than
epsilon). It bipartitions their targets —
the value max_b Q(dest, b) for eq. 13, the reward for eq. 14 — at the best gap larger than
epsilon, and looks for a classifier over the *source* snapshots that tells the two blocks apart.
Two tests decide whether that classifier covers the blocks well enough (``split.test``;
docs/splitting.md compares them):

- ``paper`` — coverage measured as the paper does, in-sample, on the smallest symbol first: the
  best one-rule, one-test classifier, found exhaustively
  (:func:`afford.policy.splitting.best_stumps`), over *units* — one per target object per
  episode, so that an object reached again and again in one episode counts once. It must reach
  ``coverage`` and be significant: a max-statistic permutation test over every feature and
  threshold (:func:`~afford.policy.splitting.permutation_p_value`) must give p <= ``alpha``.
  Only when the one-test symbol is significant but short of ``coverage`` is the GA's larger
  rule list tried (``grow``), and accepted on its in-sample unit coverage.
- ``grouped`` — the GA's rule list, in-sample and then out-of-fold with whole episodes as folds.

If a classifier passes, s is split into ``s:0`` / ``s:1`` by it, the agent relabels every
experience and re-plans. As E_{a,s} grows, the rule of each split is refit on all its
experiences. When no state has a split of its own, ``split.pooled`` tests an action's reward
experiences pooled over the states where it both paid and did not (with, as evidence, those
where it always succeeded and paid the same: ``split.pooled_evidence``), and splits each of the
mixed ones by the one symbol (:meth:`Splitter._pooled_split`). With ``split.provisional_alpha`` a covered
symbol short of significance is split provisionally, tested again as its parent's experiences
grow, and confirmed or merged back (:meth:`Splitter.review_provisional`). With
``split.decisive`` a split no greedy action depends on is merged back
(:meth:`Splitter.review_decisions`). Only the acquired representation splits.

Size: one class, because the two tests, the pooled test, the refits and the provisional reviews
share its targets, units and examination bookkeeping.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from afford.conditions.ga import evolve
from afford.conditions.rules import Rule, RuleList, make_test
from afford.policy.agent import Agent
from afford.policy.mdp import Tables, solve_mean, tables
from afford.policy.model import Model
from afford.policy.splitting import (
    Bipartition,
    Stump,
    best_bipartition,
    best_stumps,
    permutation_p_value,
    reinforcement_targets,
    value_targets,
)
from afford.policy.states import AcquiredRepresentation
from afford.policy.value_iteration import policy
from afford.worlds.base import target_of


@dataclass
class SplitRecord:
    state: str
    action: str
    kind: str
    rule: str
    coverage: float
    experience: int
    children: tuple[str, str]
    sizes: tuple[int, int]
    rule_data: dict[str, Any] = field(default_factory=dict)
    refits: int = 0
    p_value: float | None = None  # the permutation test's p (test: paper)
    units: int | None = None  # target objects x episodes behind the coverage (test: paper)
    pooled: tuple[str, ...] = ()  # the states one pooled test split together (split.pooled)
    provisional: bool = False  # made at alpha < p <= provisional_alpha, not yet confirmed
    confirmed: int | None = None  # experience at which a provisional split reached p <= alpha
    merged: int | None = None  # experience at which the split was merged back
    #: why: "evidence" (a provisional split failed its test again) or "decision" (no greedy
    #: action depended on it, split.decisive)
    merged_by: str | None = None

    def to_dict(self) -> dict[str, Any]:
        d = {"state": self.state, "action": self.action, "kind": self.kind, "rule": self.rule,
             "coverage": round(self.coverage, 4), "experience": self.experience,
             "children": list(self.children), "blocks": list(self.sizes),
             "refits": self.refits, "rule_data": self.rule_data}
        if self.p_value is not None:
            d["p_value"] = round(self.p_value, 4)
            d["units"] = self.units
        if self.pooled:
            d["pooled"] = list(self.pooled)
        if self.provisional or self.confirmed is not None or self.merged is not None:
            d["provisional"] = self.provisional
            d["confirmed"] = self.confirmed
            d["merged"] = self.merged
        if self.merged_by is not None:
            d["merged_by"] = self.merged_by
        return d


@dataclass
class _Candidate:
    rec: SplitRecord
    rule_list: RuleList
    score: tuple[float, ...]


class Splitter:
    """Searches and refines splits of an acquired :class:`Agent`'s representation."""

    def __init__(self, agent: Agent) -> None:
        if not isinstance(agent.rep, AcquiredRepresentation):
            raise TypeError("Splitter: only the acquired representation is split")
        self.agent = agent
        self.rep: AcquiredRepresentation = agent.rep
        self.space = agent.rep.conditions.language.space
        self.kinds = [f.kind for f in self.space.features]
        # the splitter's own stream (spawned: drawing from it never moves the agent's)
        self.rng: np.random.Generator = agent.rng.spawn(1)[0]
        self.splits: list[SplitRecord] = []
        self.merged: list[SplitRecord] = []  # splits merged back (provisional_alpha, decisive)
        # (s, a, kind) -> (|E_{a,s}|, destination values, near miss) when last examined
        self._examined: dict[tuple[str, str, str], tuple[int, dict[str, float], bool]] = {}
        self._near = False  # the last examination failed only on significance
        self._v_now: dict[str, float] = {}  # max_b Q(d, b) per state, at the current search
        self._fitted: dict[int, int] = {}  # split index -> |E| when its classifier was fitted
        self._checked: dict[str, int] = {}  # provisional split's state -> |E| when last tested
        self._decided: dict[str, int] = {}  # split's state -> |E| when its decisions were reviewed
        #: action -> its pooled experiences when a provisional pooled split was merged back
        self._pool_merged: dict[str, int] = {}
        #: (s, a, kind) of splits merged back by decision: split again only if it decides
        self._indecisive: set[tuple[str, str, str]] = set()

    # -- targets, units ---------------------------------------------------------------------
    def _targets(self, kind: str, idx: list[int]) -> np.ndarray:
        """Per experience of E_{a,s}: r(e) (eq. 14) or max_b Q(dest(e), b) (eq. 13)."""
        if kind == "reinforcement":
            return reinforcement_targets([self.agent.exps[i].reward for i in idx])
        return value_targets([self.agent.dest_labels[i] for i in idx], self.agent.Q,
                             [self.agent.exps[i].terminated for i in idx], default=0.0)

    def _blocks(self, kind: str, idx: list[int]) -> tuple[Bipartition, np.ndarray] | None:
        """The bipartition of E_{a,s}'s targets (eq. 13 / 14) and its labels (1 = the higher
        block), or None when no gap exceeds epsilon or a block is below ``min_block``."""
        sc = self.agent.task.learning.split
        bp = best_bipartition(self._targets(kind, idx), sc.epsilon, kind=kind)
        if bp is None or min(bp.sizes) < sc.min_block:
            return None
        return bp, (~bp.mask).astype(np.int64)

    def _units(self, idx: list[int], y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Collapse E_{a,s} to units: one per (episode, target object of the source snapshot).

        The target is the snapshot's optional ``target`` attribute (the id of the object its
        features describe, docs/splitting.md); a snapshot without one is a unit of its own.
        Returns the first experience's feature row per unit, the unit's share of block 1 and
        its number of experiences.
        """
        unit = self._units_of(idx)
        m = int(unit.max()) + 1
        count = np.bincount(unit, minlength=m).astype(float)
        share = np.bincount(unit, weights=y.astype(float), minlength=m) / count
        _, rows = np.unique(unit, return_index=True)  # first experience of each unit
        return self.agent.X_src[np.asarray(idx)[rows]], share, count

    def _stump_rule(self, s: Stump) -> RuleList:
        test = make_test(self.space, s.feature, s.op, s.value)
        return RuleList((Rule((test,), s.label),), 1 - s.label, self.space)

    # -- the two coverage tests -------------------------------------------------------------
    def _paper(self, idx: list[int], y: np.ndarray, provisional: bool = False
               ) -> tuple[RuleList, float, float, int] | None:
        """One-test symbol, in-sample on units, with the permutation test (see the module).
        With ``provisional``, a covered one-test symbol also passes at alpha < p <=
        ``provisional_alpha`` (the caller tells the two apart by p)."""
        sc = self.agent.task.learning.split
        Xu, share, count = self._units(idx, y)
        best, stump = best_stumps(Xu, share[None, :], count, self.kinds, sc.min_block)
        if stump is None:
            return None
        cov = float(best[0])
        halfway = 0.5 + (sc.coverage - 0.5) / 2.0
        if cov < (sc.coverage if not sc.grow else halfway):
            return None  # cheap rejection: no permutations, no GA
        level = max(sc.alpha, sc.provisional_alpha) if provisional else sc.alpha
        p = permutation_p_value(Xu, share, count, self.kinds, sc.min_block, cov,
                                sc.permutations, self.rng, alpha=level)
        if p > sc.alpha:
            self._near = cov >= sc.coverage
            # a provisional split also needs min_block units of each block: the permutation
            # test alone lets one object seen in one episode (a unit of many experiences among
            # units of one) stand for a block at p < 0.05
            mass = min(float(share.sum()), float((1.0 - share).sum()))
            if p <= level and cov >= sc.coverage and mass >= sc.min_block:
                return self._stump_rule(stump), cov, p, len(share)
            return None
        if cov >= sc.coverage:
            return self._stump_rule(stump), cov, p, len(share)
        # significant but short of coverage: grow the symbol (the GA's rule list)
        rl, pred = self._fit_blocks(self.agent.X_src[idx], y)
        cov_g = _unit_coverage(pred, y, self._units_of(idx))
        n1 = int(np.sum(pred == 1))
        if cov_g < sc.coverage or min(n1, len(idx) - n1) < sc.min_block:
            return None  # each child of a grown symbol must hold min_block experiences too
        return rl, cov_g, p, len(share)

    def _units_of(self, idx: list[int]) -> np.ndarray:
        """The unit of each experience of ``idx`` (see :meth:`_units`), numbered from 0."""
        first: dict[Any, int] = {}
        out = np.empty(len(idx), dtype=np.int64)
        for j, i in enumerate(idx):
            e = self.agent.exps[i]
            target = target_of(e.src)
            key = (e.episode, target) if target is not None else ("exp", i)
            out[j] = first.setdefault(key, len(first))
        return out

    def _grouped(self, idx: list[int], y: np.ndarray) -> tuple[RuleList, float] | None:
        """GA rule list; in-sample, then episode-grouped out-of-fold coverage (see the module)."""
        sc = self.agent.task.learning.split
        X = self.agent.X_src[idx]
        # the classifier on all of E_{a,s}; its in-sample coverage bounds the out-of-fold one,
        # so most hopeless candidates stop here (one GA run)
        rl, pred = self._fit_blocks(X, y)
        coverage = _balanced(pred, y)
        if coverage < sc.coverage:
            return None
        groups = np.array([self.agent.exps[i].episode for i in idx])
        coverage = min(coverage, self._cv_coverage(X, y, groups))
        n1 = int(np.sum(pred == 1))
        if coverage < sc.coverage or min(n1, len(idx) - n1) < sc.min_block:
            return None
        return rl, coverage

    def _cv_coverage(self, X: np.ndarray, y: np.ndarray, groups: np.ndarray) -> float:
        """Balanced out-of-fold coverage; folds are whole episodes (experiences of one layout
        are not independent: repeated finds in one spot cycle through the same objects)."""
        sc = self.agent.task.learning.split
        eps_ids = np.unique(groups)
        k = min(sc.folds, eps_ids.size)
        if k < 2:
            return 0.0
        rank = {int(g): i for i, g in enumerate(self.rng.permutation(eps_ids))}
        fold = np.array([rank[int(g)] % k for g in groups], dtype=np.int64)
        pred = np.full(len(y), -1, dtype=np.int64)
        for f in range(k):
            test, train = fold == f, fold != f
            if not test.any() or np.unique(y[train]).size < 2:
                continue  # this fold cannot learn both blocks: counts as misclassified
            rl, _ = self._fit_blocks(X[train], y[train])
            pred[test] = np.asarray(rl.predict(X[test])).astype(np.int64)
        return _balanced(pred, y)

    def _fit_blocks(self, X: np.ndarray, y: np.ndarray) -> tuple[RuleList, np.ndarray]:
        """A GA rule classifier over source snapshots separating block 0 from block 1."""
        sc = self.agent.task.learning.split
        rng = np.random.default_rng(int(self.rng.integers(2**31)))
        res = evolve(X, y, sc.ga, rng, space=self.space, tau=0.5, classes=[0, 1])
        return res.rule_list, np.asarray(res.rule_list.predict(X)).astype(np.int64)

    # -- when to look -----------------------------------------------------------------------
    def _dest_values(self, idx: list[int]) -> dict[str, float]:
        return {d: self._v_now.get(d, 0.0) for d in {self.agent.dest_labels[i] for i in idx}}

    def _due(self, key: tuple[str, str, str], n: int, idx: list[int]) -> bool:
        """Examine (s, a, kind) again only if E_{a,s} grew by ``retry_growth`` since it was
        last examined or (value splits) one of its destinations' values moved by > epsilon."""
        sc = self.agent.task.learning.split
        last = self._examined.get(key)
        # a near miss (covered, not yet significant) is looked at again after 1/5 of the growth
        growth = 1.0 + (sc.retry_growth - 1.0) / (5.0 if last is not None and last[2] else 1.0)
        if last is None or n >= last[0] * growth:
            return True
        if key[2] != "value":
            return False
        v_now = self._v_now
        return any(abs(v_now.get(d, 0.0) - v) > sc.epsilon for d, v in last[1].items())

    def _examine(self, s: str, a: str, kind: str, idx: list[int], n: int,
                 provisional: bool = False) -> _Candidate | None:
        sc = self.agent.task.learning.split
        self._examined[(s, a, kind)] = (len(idx), self._dest_values(idx)
                                        if kind == "value" else {}, False)
        blocks = self._blocks(kind, idx)
        if blocks is None:
            return None
        bp, y = blocks
        p_value: float | None = None
        units: int | None = None
        if sc.test == "paper":
            self._near = False
            got = self._paper(idx, y, provisional)
            if got is None:
                if self._near:
                    self._examined[(s, a, kind)] = (*self._examined[(s, a, kind)][:2], True)
                return None
            rl, coverage, p_value, units = got
        else:
            got_g = self._grouped(idx, y)
            if got_g is None:
                return None
            rl, coverage = got_g
        n1 = int(np.sum(np.asarray(rl.predict(self.agent.X_src[idx])) == 1))
        rec = SplitRecord(state=s, action=a, kind=kind, rule="; ".join(rl.lines()),
                          coverage=coverage, experience=n, children=(f"{s}:0", f"{s}:1"),
                          sizes=(len(idx) - n1, n1), rule_data=rl.to_dict(), p_value=p_value,
                          units=units, provisional=p_value is not None and p_value > sc.alpha)
        return _Candidate(rec, rl, _score(rec, bp))

    # -- search and refits ------------------------------------------------------------------
    def update(self, n: int) -> bool:
        """One look, every ``split.every`` experiences: review the provisional split, search for a
        new split, else refit the earlier ones. Returns whether the labels changed."""
        merged = self.review_provisional(n) or self.review_decisions(n)
        return self.search_split(n) is not None or self.refine_splits() or merged

    def search_split(self, n: int) -> SplitRecord | None:
        sc = self.agent.task.learning.split
        if not sc.enabled or len(self.splits) >= sc.max_splits:
            return None
        best: _Candidate | None = None
        self._v_now = {d: float(np.max(row)) for d, row in self.agent.Q.items()}
        # one provisional split at a time, and its children wait until it is confirmed
        open_ = [r for r in self.splits if r.provisional]
        held = tuple(c for r in open_ for c in r.children)
        provisional = sc.test == "paper" and sc.provisional_alpha > sc.alpha and not open_
        for (s, a), idx in sorted(self.agent.pair_index.items()):
            if len(idx) < sc.min_experiences or (held and s.startswith(held)):
                continue
            for kind in ("reinforcement", "value"):
                if not self._due((s, a, kind), len(idx), idx):
                    continue
                cand = self._examine(s, a, kind, idx, n, provisional)
                if cand is not None and (best is None or cand.score > best.score):
                    best = cand
        if best is None:
            if sc.pooled and sc.test == "paper":
                return self._pooled_split(n, held, provisional)
            return None
        rec = best.rec
        if (rec.state, rec.action, rec.kind) in self._indecisive and \
                not self._split_decides(rec.state, best.rule_list):
            return None  # merged back by decision before, and it still decides nothing
        self.rep.add_split(rec.state, best.rule_list)
        self.splits.append(rec)
        self._fitted[len(self.splits) - 1] = len(self.agent.pair_index[(rec.state, rec.action)])
        self._decided[rec.state] = self._fitted[len(self.splits) - 1]
        if rec.provisional:
            self._checked[rec.state] = self._fitted[len(self.splits) - 1]
        self._examined.clear()
        self.agent.resplit((rec.state,))
        return rec

    def _pool(self, held: tuple[str, ...] = ()
              ) -> tuple[dict[str, list[str]], dict[str, list[str]]]:
        """Per action, the states whose reward experiences :meth:`_pooled_split` pools: those
        where its reward is mixed (split candidates), and those where it always succeeded with
        one reward (evidence only: one block, nothing to split). States below ``held``
        (a provisional split's children) stay out."""
        eps = self.agent.task.learning.split.epsilon
        mixed: dict[str, list[str]] = {}
        succeeded: dict[str, list[str]] = {}
        for (s, a), idx in sorted(self.agent.pair_index.items()):
            if held and s.startswith(held):
                continue
            r = [self.agent.exps[i].reward for i in idx]
            if max(r) - min(r) > eps:
                mixed.setdefault(a, []).append(s)
            elif self.agent.task.learning.split.pooled_evidence and \
                    all(self.agent.exps[i].outcome == "success" for i in idx):
                succeeded.setdefault(a, []).append(s)
        return mixed, succeeded

    def _pooled_split(self, n: int, held: tuple[str, ...] = (), provisional: bool = False
                      ) -> SplitRecord | None:
        """One symbol for every state where an action's reward is mixed (``split.pooled``).

        When no state has a split of its own, the reward experiences (eq. 14) of action a are
        pooled over every state where a has both paid and not paid, and every state where a
        always succeeded (its outcome indicator) with one reward: the same symbol (the object
        in front is a ball, say) often tells the rewards apart in each of the states the
        vocabulary aliases, and each holds too few experiences for the test alone (in Fetch a
        pickup ends the episode, so 300 experiences give each of the four "object in front"
        states 4-6 pickups). A state where a always succeeded and always paid the same is
        evidence for the symbol (every ball picked paid); a state where a failed is left out,
        since the vocabulary already says why it did not pay there. The pooled experiences pass
        the same test as one state's (bipartition, one-test symbol over units, permutation test;
        with ``provisional``, ``split.provisional_alpha`` as for one state's); then every mixed
        state whose own experiences the symbol covers (``coverage``, both blocks present), and
        every evidence state whose experiences it predicts all of (their one block), is split
        by it, one record each: an evidence state's other child starts empty, so what it saw
        (two keys picked in front, say) no longer stands for what it has not (a ball). Returns
        the first record. (Test ``paper`` only: the grouped test's ablations keep the rule before.) The
        states below a provisional split (``held``) stay out until it is confirmed.
        """
        sc = self.agent.task.learning.split
        best: tuple[tuple[float, ...], str, list[str], RuleList, float, float, int] | None = None
        mixed, succeeded = self._pool(held)
        for a, states in sorted(mixed.items()):
            evidence = succeeded.get(a, [])
            if len(states) + len(evidence) < 2:
                continue  # one state: its own test already ran
            idx = sorted(i for s in states + evidence for i in self.agent.pair_index[(s, a)])
            key = ("*" + ",".join(states + evidence), a, "reinforcement")
            if len(idx) < sc.min_experiences or not self._due(key, len(idx), idx) or \
                    len(idx) < self._pool_merged.get(a, 0) * sc.retry_growth:
                continue
            self._examined[key] = (len(idx), {}, False)
            blocks = self._blocks("reinforcement", idx)
            if blocks is None:
                continue
            bp, y = blocks
            got = self._paper(idx, y, provisional)
            if got is None:
                continue
            rl, coverage, p_value, units = got
            pos = {i: j for j, i in enumerate(idx)}
            covered = []
            for s in states + evidence:
                ids = self.agent.pair_index[(s, a)]
                ys = y[[pos[i] for i in ids]]
                pred = np.asarray(rl.predict(self.agent.X_src[ids])).astype(np.int64)
                if s in evidence:  # one block: split where the symbol predicts all of it
                    if not np.array_equal(pred, ys):
                        continue
                elif ys.min() == ys.max() or pred.min() == pred.max():
                    continue
                elif _unit_coverage(pred, ys, self._units_of(ids)) < sc.coverage:
                    continue
                if (s, a, "reinforcement") in self._indecisive and \
                        not self._split_decides(s, rl):
                    continue  # merged back by decision before, and it still decides nothing
                covered.append(s)
            if not covered:
                continue
            score = (round(coverage, 2), -p_value, float(len(covered)), -bp.sum_var)
            if best is None or score > best[0]:
                best = (score, a, covered, rl, coverage, p_value, units)
        if best is None:
            return None
        _, a, covered, rl, coverage, p_value, units = best
        covered = covered[:max(0, sc.max_splits - len(self.splits))]
        if not covered:
            return None
        together = sum(len(self.agent.pair_index[(s, a)]) for s in covered)
        for s in covered:
            ids = self.agent.pair_index[(s, a)]
            n1 = int(np.sum(np.asarray(rl.predict(self.agent.X_src[ids])) == 1))
            self.rep.add_split(s, rl)
            self.splits.append(SplitRecord(
                state=s, action=a, kind="reinforcement", rule="; ".join(rl.lines()),
                coverage=coverage, experience=n, children=(f"{s}:0", f"{s}:1"),
                sizes=(len(ids) - n1, n1), rule_data=rl.to_dict(), p_value=p_value, units=units,
                pooled=tuple(covered), provisional=p_value > sc.alpha))
            self._fitted[len(self.splits) - 1] = together  # refit on all of them (_parent_count)
            self._decided[s] = len(ids)
            if p_value > sc.alpha:
                self._checked[s] = together
        self._examined.clear()
        self.agent.resplit(tuple(covered))
        return self.splits[-len(covered)]

    def review_provisional(self, n: int) -> bool:
        """Test each provisional split again (``split.provisional_alpha``); returns whether the
        labels changed.

        A split made at alpha < p <= ``provisional_alpha`` is acted on at once, and tested again
        on all of its parent's experiences each time they grew by ``retry_growth``: the same
        bipartition (eq. 13 / 14) and one-test search over units as when it was made. At p <=
        ``alpha`` it is confirmed and stays for good; when no covered symbol reaches
        ``provisional_alpha`` any more it is merged back: the split is removed, every
        experience relabelled, and the pair is examined again only after it grew once more.
        Otherwise it stays provisional.
        """
        sc = self.agent.task.learning.split
        for i, rec in enumerate(self.splits):
            if not rec.provisional:
                continue
            count = self._parent_count(rec)
            if count < self._checked[rec.state] * sc.retry_growth:
                continue
            group = [j for j, r in enumerate(self.splits)
                     if r.provisional and (j == i or (rec.pooled and r.pooled == rec.pooled))]
            for j in group:
                self._checked[self.splits[j].state] = count
            idx = self._parent_experiences(rec)
            if rec.pooled:  # the pooled test's evidence states as they are now
                below = tuple(s + ":" for s in rec.pooled)
                idx = sorted(idx + [k for s in self._pool()[1].get(rec.action, [])
                                    if not s.startswith(below)
                                    for k in self.agent.pair_index[(s, rec.action)]])
            blocks = self._blocks(rec.kind, idx)
            got = self._paper(idx, blocks[1], provisional=True) if blocks is not None else None
            if got is not None:
                for j in group:
                    r = self.splits[j]
                    r.p_value, r.units = got[2], got[3]
                    if got[2] <= sc.alpha:
                        r.provisional, r.confirmed = False, n
                continue
            self._merge(group, n, count, "evidence")  # a pooled split: all of it, as it was made
            if rec.pooled:
                self._pool_merged[rec.action] = len(idx)
            return True  # one provisional split at a time (search_split)
        return False

    def _merge(self, group: list[int], n: int, count: int, by: str) -> None:
        """Merge splits ``group`` back (their children are leaves): remove them, relabel every
        experience once; each (s, a, kind) is examined again only after it grew once more."""
        recs = [self.splits[i] for i in group]
        for i in sorted(group, reverse=True):
            self.rep.remove_split(i)
            del self.splits[i]
            self._fitted = {j - (j > i): c for j, c in self._fitted.items() if j != i}
        self._examined.clear()
        for rec in reversed(recs):  # in the order the one-at-a-time merges appended them
            rec.provisional, rec.merged, rec.merged_by = False, n, by
            self.merged.append(rec)
            self._examined[(rec.state, rec.action, rec.kind)] = (count, {}, False)
        self.agent.resplit(tuple(rec.state for rec in recs))

    # -- decisions (split.decisive) ---------------------------------------------------------
    def review_decisions(self, n: int) -> bool:
        """Merge back a split no greedy action depends on (``split.decisive``); returns whether
        the labels changed.

        Each split whose children are not split again is reviewed each time its parent's
        experiences grew by ``retry_growth``: the greedy policy (eq. 8, on the plain Q of eq. 9)
        of the model as it is is compared with that of the model with the split merged back.
        When every state acts the same, and both children act as the merged parent does, the
        split changes nothing the agent does: merging it loses no return, saves a state, and
        undoes a split that significance let through by chance (a value split whose children
        both go on with ``find``, docs/splitting.md). Its (s, a, kind) is then split again only
        when the new split would change a greedy action (:meth:`search_split`).
        """
        sc = self.agent.task.learning.split
        if not sc.decisive:
            return False
        for i, rec in enumerate(self.splits):
            if any(r.state.startswith(c) for r in self.splits for c in rec.children):
                continue  # its children were split again
            # its own state's experiences, pooled or not
            count = sum(len(ids) for ids in self._pairs_below((rec.state + ":",), rec.action))
            if count < self._decided.get(rec.state, 0) * sc.retry_growth:
                continue
            self._decided[rec.state] = count
            merged = {rec.children[0]: rec.state, rec.children[1]: rec.state}
            now = self._greedy_policy(tables(self.agent.model))
            without = self._greedy_policy(tables(self.agent.model, merged))
            if not _same_policy(now, without, merged):
                continue
            self._indecisive.add((rec.state, rec.action, rec.kind))
            self._merge([i], n, count, "decision")
            return True  # one merge per look: the policies change with it
        return False

    def _split_decides(self, state: str, rule_list: RuleList) -> bool:
        """Whether splitting ``state`` by ``rule_list`` would change a greedy action."""
        a = self.agent
        self.rep.add_split(state, rule_list)
        try:
            src, dest = self.rep.labels_of_features(a.X_src), self.rep.labels_of_features(a.X_dest)
        finally:
            self.rep.remove_split(len(self.rep.splits) - 1)
        m = Model(a.skills)
        for e, s, d in zip(a.exps, src, dest, strict=True):
            m.add(s, e.action, e.reward, d, e.terminated)
        merged = {f"{state}:0": state, f"{state}:1": state}
        return not _same_policy(self._greedy_policy(tables(m)),
                                self._greedy_policy(tables(a.model)), merged)

    def _greedy_policy(self, t: Tables) -> dict[str, str]:
        """The greedy action (eq. 8, on the plain Q of eq. 9, solved exactly) of every state
        of the model's tables from which some skill was tried."""
        q = solve_mean(t, self.agent.gamma, tol=self.agent.PLAN_TOL)
        tried = t.n.reshape(len(t.states), t.n_a).sum(axis=1) > 0
        return policy({s: q[i] for i, s in enumerate(t.states) if tried[i]}, self.agent.skills)

    def _parent_pairs(self, rec: SplitRecord) -> list[list[int]]:
        """The experience lists of a split's action in every state now descended from its
        parent (splits only add suffixes); for a pooled split, from every state it was made in
        together."""
        return self._pairs_below(tuple(s + ":" for s in (rec.pooled or (rec.state,))), rec.action)

    def _pairs_below(self, prefixes: tuple[str, ...], action: str) -> list[list[int]]:
        """The experience lists of ``action`` in every state whose label starts with a prefix."""
        return [ids for (s, a), ids in self.agent.pair_index.items()
                if a == action and s.startswith(prefixes)]

    def _parent_experiences(self, rec: SplitRecord) -> list[int]:
        """E_{a,s} of a split's parent state (:meth:`_parent_pairs`), in log order."""
        return sorted(i for ids in self._parent_pairs(rec) for i in ids)

    def _parent_count(self, rec: SplitRecord) -> int:
        return sum(len(ids) for ids in self._parent_pairs(rec))

    def refine_splits(self) -> bool:
        """Refit the classifier of every split on all experiences it now covers.

        A split is made as soon as the evidence suffices, often from a few dozen experiences,
        so its threshold is coarse. As E_{a,s} grows (by ``retry_growth``), the bipartition of
        the parent state's experiences is recomputed (eq. 13 / 14) and the symbol's classifier
        is refit on all of them (test ``paper``: the best one-test symbol again, unless the
        split's symbol was grown; ``grouped``: the GA); the labels are then recomputed. Returns
        whether any split changed.
        """
        sc = self.agent.task.learning.split
        changed: list[str] = []
        for i, rec in enumerate(self.splits):
            if self._parent_count(rec) < self._fitted.get(i, 0) * sc.retry_growth:
                continue
            idx = self._parent_experiences(rec)
            self._fitted[i] = len(idx)
            blocks = self._blocks(rec.kind, idx)
            if blocks is None:
                continue
            y = blocks[1]
            one_test = rec.rule_data.get("rules") is not None and \
                len(rec.rule_data["rules"]) == 1 and len(rec.rule_data["rules"][0]["tests"]) == 1
            if sc.test == "paper" and one_test:
                Xu, share, count = self._units(idx, y)
                best, stump = best_stumps(Xu, share[None, :], count, self.kinds, sc.min_block)
                if stump is None:
                    continue
                rl, cov = self._stump_rule(stump), float(best[0])
            else:
                rl, pred = self._fit_blocks(self.agent.X_src[idx], y)
                cov = (_unit_coverage(pred, y, self._units_of(idx))
                       if sc.test == "paper" else _balanced(pred, y))
            if cov < sc.coverage or cov <= rec.coverage - 0.02:
                continue  # keep the current symbol unless the refit is at least as good
            if rl.to_dict() == rec.rule_data:
                continue
            self.rep.replace_split(i, rl)
            rec.rule = "; ".join(rl.lines())
            rec.rule_data = rl.to_dict()
            rec.coverage = cov
            rec.refits += 1
            changed.append(rec.state)
        if changed:
            self.agent.resplit(tuple(changed))
        return bool(changed)


def _score(rec: SplitRecord, bp: Bipartition) -> tuple[float, ...]:
    """The order of candidates found in one search (documented in docs/splitting.md): a
    significant one (p <= alpha) before a provisional one; then higher coverage rounded to 0.01;
    then the smaller p-value (test paper); then reinforcement
    splits before value splits (eq. 14: the immediate outcome differs); then the smaller sum of
    the blocks' variances (the tighter bipartition)."""
    p = rec.p_value if rec.p_value is not None else 0.0
    return (0.0 if rec.provisional else 1.0, round(rec.coverage, 2), -p,
            1.0 if rec.kind == "reinforcement" else 0.0, -bp.sum_var)


def _same_policy(split: dict[str, str], merged: dict[str, str], parent_of: dict[str, str]
                 ) -> bool:
    """Whether two greedy policies of the same experiences act the same: ``split`` over the
    split model's states, ``merged`` over the model with the children in ``parent_of`` merged
    into their parent (so every state of ``merged`` is, or is the parent of, one of ``split``)."""
    return all(merged.get(parent_of.get(s, s)) == act for s, act in split.items())


def _balanced(pred: np.ndarray, y: np.ndarray) -> float:
    """Mean over the two blocks of the share of the block classified correctly."""
    return float(np.mean([np.mean(pred[y == b] == b) for b in (0, 1)]))


def _unit_coverage(pred: np.ndarray, y: np.ndarray, unit: np.ndarray) -> float:
    """Balanced coverage with each unit weighing 1 in all (its experiences 1 / its size)."""
    w = 1.0 / np.bincount(unit)[unit]
    ok = (pred == y).astype(float)
    return float(np.mean([np.sum(w[y == b] * ok[y == b]) / np.sum(w[y == b]) for b in (0, 1)]))
