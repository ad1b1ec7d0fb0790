"""Task-specific state splitting (paper 3.2, eq. 13-14): the splitter of the acquired representation.

Every ``split.every`` experiences the splitter looks at each (state s, action a) with enough
experiences E_{a,s}; it bipartitions their targets — the value max_b Q(dest, b) for eq. 13,
the reward for eq. 14 — at the best gap larger than epsilon, and trains a small GA rule
classifier over the *source* snapshots to tell the two blocks apart. If the classifier covers
both blocks well (balanced, out-of-fold with whole episodes as folds), s is split into ``s:0`` /
``s:1`` by that rule, the agent relabels every experience and re-plans. As E_{a,s} grows, the
rule of each split is refit on all its experiences. Only the acquired representation splits.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from afford.conditions.ga import evolve
from afford.policy.agent import Agent
from afford.policy.splitting import best_bipartition, reinforcement_targets, value_targets
from afford.policy.states import AcquiredRepresentation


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

    def to_dict(self) -> dict[str, Any]:
        return {"state": self.state, "action": self.action, "kind": self.kind, "rule": self.rule,
                "coverage": round(self.coverage, 4), "experience": self.experience,
                "children": list(self.children), "blocks": list(self.sizes),
                "refits": self.refits,
                "rule_data": self.rule_data}


class Splitter:
    """Searches and refines splits of an acquired :class:`Agent`'s representation."""

    def __init__(self, agent: Agent) -> None:
        if not isinstance(agent.rep, AcquiredRepresentation):
            raise TypeError("Splitter: only the acquired representation is split")
        self.agent = agent
        self.rep: AcquiredRepresentation = agent.rep
        self.space = agent.rep.conditions.language.space
        self.splits: list[SplitRecord] = []
        self._rejected: dict[tuple[str, str, str], int] = {}
        self._fitted: dict[int, int] = {}  # split index -> |E| when its classifier was fitted

    def _coverage(self, X: np.ndarray, y: np.ndarray, groups: np.ndarray,
                  rng: np.random.Generator) -> float:
        """Coverage of a classifier separating the blocks (paper 3.2), measured so that it
        cannot be gamed: out-of-fold (k-fold cross-validation, so a rule memorising a handful
        of experiences does not count; folds are whole episodes) and balanced (the mean over the two blocks of the share
        classified correctly, so predicting the larger block everywhere scores 0.5, not its
        share)."""
        sc = self.agent.task.learning.split
        # Folds are whole episodes: experiences of one layout are not independent (repeated
        # finds in one spot cycle through the same objects), so a rule that only holds within
        # a layout must not be credited.
        eps_ids = np.unique(groups)
        k = min(sc.folds, eps_ids.size)
        if k < 2:
            return 0.0
        rank = {int(g): i for i, g in enumerate(rng.permutation(eps_ids))}
        fold = np.array([rank[int(g)] % k for g in groups], dtype=np.int64)
        pred = np.full(len(y), -1, dtype=np.int64)
        for f in range(k):
            test, train = fold == f, fold != f
            if not test.any() or np.unique(y[train]).size < 2:
                continue  # this fold cannot learn both blocks: counts as misclassified
            rl, _ = self._fit_blocks(X[train], y[train], rng)
            pred[test] = np.asarray(rl.predict(X[test])).astype(np.int64)
        return _balanced(pred, y)

    def _targets(self, kind: str, idx: list[int]) -> np.ndarray:
        """Per experience of E_{a,s}: r(e) (eq. 14) or max_b Q(dest(e), b) (eq. 13)."""
        if kind == "reinforcement":
            return reinforcement_targets([self.agent.exps[i].reward for i in idx])
        return value_targets([self.agent.dest_labels[i] for i in idx], self.agent.Q,
                             [self.agent.exps[i].terminated for i in idx], default=0.0)

    def _fit_blocks(self, X: np.ndarray, y: np.ndarray,
                    rng: np.random.Generator) -> tuple[Any, np.ndarray]:
        """A GA rule classifier over source snapshots separating block 0 from block 1."""
        sc = self.agent.task.learning.split
        res = evolve(X, y, sc.ga, rng, space=self.space, tau=0.5, classes=[0, 1])
        return res.rule_list, np.asarray(res.rule_list.predict(X)).astype(np.int64)

    def refine_splits(self) -> bool:
        """Refit the classifier of every split on all experiences it now covers.

        A split is made as soon as the evidence suffices, often from a few dozen experiences,
        so its threshold is coarse. As E_{a,s} grows (by ``retry_growth``), the bipartition of
        the parent state's experiences is recomputed (eq. 13 / 14) and the symbol's classifier
        is retrained on all of them; the labels are then recomputed. Returns whether any
        split changed.
        """
        sc = self.agent.task.learning.split
        if not self.splits:
            return False
        Xs = self.agent.X_src
        changed = False
        rep = self.rep
        for i, rec in enumerate(self.splits):
            before = rep.labels_of_features(Xs, upto=i)
            idx = [j for j, (lab, e) in enumerate(zip(before, self.agent.exps, strict=True))
                   if lab == rec.state and e.action == rec.action]
            if len(idx) < self._fitted.get(i, 0) * sc.retry_growth:
                continue
            self._fitted[i] = len(idx)
            bp = best_bipartition(self._targets(rec.kind, idx), sc.epsilon, kind=rec.kind)
            if bp is None or min(bp.sizes) < sc.min_block:
                continue
            y = (~bp.mask).astype(np.int64)
            rng = np.random.default_rng(int(self.agent.rng.integers(2**31)))
            rl, pred = self._fit_blocks(Xs[idx], y, rng)
            cov = _balanced(pred, y)
            if cov < sc.coverage or cov <= rec.coverage - 0.02:
                continue  # keep the current symbol unless the refit is at least as good
            rep.replace_split(i, rl)
            rec.rule = "; ".join(rl.lines())
            rec.rule_data = rl.to_dict()
            rec.coverage = cov
            rec.refits += 1
            changed = True
        if changed:
            self.agent.split_version += 1
            self.agent.relabel()
        return changed

    def search_split(self, n: int) -> SplitRecord | None:
        sc = self.agent.task.learning.split
        if not sc.enabled or len(self.splits) >= sc.max_splits:
            return None
        groups: dict[tuple[str, str], list[int]] = {}
        for i, (s, e) in enumerate(zip(self.agent.src_labels, self.agent.exps, strict=True)):
            groups.setdefault((s, e.action), []).append(i)
        Xs = self.agent.X_src
        best: tuple[float, float, SplitRecord, Any] | None = None
        for (s, a), idx in sorted(groups.items()):
            if len(idx) < sc.min_experiences:
                continue
            for kind in ("reinforcement", "value"):
                key = (s, a, kind)
                if key in self._rejected and len(idx) < self._rejected[key] * sc.retry_growth:
                    continue
                bp = best_bipartition(self._targets(kind, idx), sc.epsilon, kind=kind)
                if bp is None or min(bp.sizes) < sc.min_block:
                    self._rejected[key] = len(idx)
                    continue
                # classifier over the source snapshots separating the blocks; 1 = higher block
                y = (~bp.mask).astype(np.int64)
                X = Xs[idx]
                rng = np.random.default_rng(int(self.agent.rng.integers(2**31)))
                # the classifier on all of E_{a,s}; its in-sample coverage bounds the
                # out-of-fold one, so most hopeless candidates stop here (one GA run)
                rl, pred = self._fit_blocks(X, y, rng)
                coverage = _balanced(pred, y)
                if coverage >= sc.coverage:
                    groups_ = np.array([self.agent.exps[i].episode for i in idx])
                    coverage = min(coverage, self._coverage(X, y, groups_, rng))
                n1 = int(np.sum(pred == 1))
                if (coverage < sc.coverage or min(n1, len(idx) - n1) < sc.min_block):
                    self._rejected[key] = len(idx)
                    continue
                rec = SplitRecord(state=s, action=a, kind=kind, rule="; ".join(rl.lines()),
                                  coverage=coverage, experience=n, children=(f"{s}:0", f"{s}:1"),
                                  sizes=(len(idx) - n1, n1), rule_data=rl.to_dict())
                # prefer the better-separated candidate; among equals, reinforcement splits
                # (eq. 14: the immediate outcome differs) before value splits (eq. 13)
                score = (round(coverage, 2) + (0.005 if kind == "reinforcement" else 0.0),
                         -bp.sum_var)
                if best is None or score > best[:2]:
                    best = (score[0], score[1], rec, rl)
        if best is None:
            return None
        rec, rl = best[2], best[3]
        self.rep.add_split(rec.state, rl)
        self.splits.append(rec)
        self._fitted[len(self.splits) - 1] = len(groups[(rec.state, rec.action)])
        self._rejected.clear()
        self.agent.split_version += 1
        self.agent.relabel()
        return rec


def _balanced(pred: np.ndarray, y: np.ndarray) -> float:
    """Mean over the two blocks of the share of the block classified correctly."""
    return float(np.mean([np.mean(pred[y == b] == b) for b in (0, 1)]))
