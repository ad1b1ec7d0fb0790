"""The task model M(S, A, F, R) estimated from experiences (paper, section 3.1, eq. 10-12).

Experiences are added one at a time; every statistic is an incremental count, so adding is O(1)
and queries are O(number of distinct destinations). After a state split the caller recomputes
every experience's source and destination labels, calls :meth:`Model.clear` and adds them again.

Terminal handling: an experience that ended the episode (``terminated``) contributes its reward
to R (eq. 12) and its destination to F (eq. 11) and to the state set, but no future value. The
future term of value iteration therefore uses :meth:`Model.continue_probs`, i.e.
``|{e in E_{a,p} : dest(e) = q, not terminated(e)}| / |E_{a,p}|``, which sums to
``1 - terminal_prob(p, a)``. Truncated (time-limit) experiences are *not* terminal: their
destination keeps its value.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from collections.abc import Set as AbstractSet

Pair = tuple[str, str]  # (source state p, action a)
_EMPTY: dict[Pair, None] = {}


class Model:
    """Counts of experiences per (source state, action), from which F and R are estimated."""

    def __init__(self, actions: tuple[str, ...]) -> None:
        if len(actions) == 0:
            raise ValueError("Model: expected at least one action, got an empty tuple")
        if len(set(actions)) != len(actions):
            raise ValueError(f"Model: expected distinct action names, got {actions!r}")
        self.actions: tuple[str, ...] = tuple(actions)
        self._action_set = frozenset(self.actions)
        self.clear()

    # -- updating ------------------------------------------------------------------------------

    def clear(self) -> None:
        """Forget every experience (the action set is kept)."""
        self._n: dict[Pair, int] = {}  # |E_{a,p}|
        self._n_term: dict[Pair, int] = {}  # terminated experiences in E_{a,p}
        self._r_sum: dict[Pair, float] = {}  # sum of r(e) over E_{a,p}
        self._dest: dict[Pair, dict[str, int]] = {}  # dest label -> count, all experiences
        self._dest_cont: dict[Pair, dict[str, int]] = {}  # dest label -> count, non-terminated
        self._states: set[str] = set()
        self._src_visits: dict[str, int] = {}
        # q -> pairs with a non-terminated move into q, in the order they first appeared: a dict,
        # not a set, so iteration (the planner's backup order) never depends on PYTHONHASHSEED
        self._pred: dict[str, dict[Pair, None]] = {}
        self._actions_of: dict[str, list[str]] = {}  # p -> tried actions, first-try order
        self._n_total = 0
        self._sorted_states: list[str] | None = []
        self.version = 0  # bumped on every change; lets callers cache derived tables
        #: bumped by every clear(): (epoch, len(model)) names the model's contents for a cache
        #: that follows the experiences added since (afford.policy.explore.TableCache)
        self.epoch: int = getattr(self, "epoch", -1) + 1

    def add(self, src: str, action: str, reward: float, dest: str, terminated: bool) -> None:
        """Record one experience e: src(e), act(e), r(e), dest(e) and whether it ended the episode."""
        if action not in self._action_set:
            raise ValueError(
                f"Model.add: expected an action in {list(self.actions)}, got {action!r}"
            )
        if not isinstance(src, str) or not isinstance(dest, str):
            raise ValueError(
                f"Model.add: expected string state labels, got src={src!r}, dest={dest!r}"
            )
        reward = float(reward)
        if not math.isfinite(reward):
            raise ValueError(f"Model.add: expected a finite reward, got {reward!r}")
        key = (src, action)
        if key not in self._n:
            self._actions_of.setdefault(src, []).append(action)
        self._n[key] = self._n.get(key, 0) + 1
        self._r_sum[key] = self._r_sum.get(key, 0.0) + reward
        dests = self._dest.setdefault(key, {})
        dests[dest] = dests.get(dest, 0) + 1
        cont = self._dest_cont.setdefault(key, {})
        if terminated:
            self._n_term[key] = self._n_term.get(key, 0) + 1
        else:
            cont[dest] = cont.get(dest, 0) + 1
            self._pred.setdefault(dest, {})[key] = None
        self._src_visits[src] = self._src_visits.get(src, 0) + 1
        if src not in self._states or dest not in self._states:
            self._states.add(src)
            self._states.add(dest)
            self._sorted_states = None
        self._n_total += 1
        self.version += 1

    # -- queries -------------------------------------------------------------------------------

    def __len__(self) -> int:
        """Number of experiences added since the last :meth:`clear`."""
        return self._n_total

    def states(self) -> list[str]:
        """Every state seen as a source or a destination, sorted lexicographically."""
        if self._sorted_states is None:
            self._sorted_states = sorted(self._states)
        return list(self._sorted_states)

    def sources(self) -> list[str]:
        """States from which at least one action was taken, sorted lexicographically."""
        return sorted(self._src_visits)

    def pairs(self) -> Iterator[Pair]:
        """Every tried (p, a) pair, in insertion order."""
        return iter(self._n)

    def count(self, p: str, a: str) -> int:
        """|E_{a,p}|: the number of experiences of action a from source state p (0 if untried)."""
        return self._n.get((p, a), 0)

    def tried(self, p: str, a: str) -> bool:
        return (p, a) in self._n

    def visits(self, state: str) -> int:
        """Number of experiences whose *source* is ``state`` (sum over a of |E_{a,state}|).

        A state reached only as a destination (e.g. a terminal state) has 0 visits.
        """
        return self._src_visits.get(state, 0)

    def _require(self, p: str, a: str, what: str) -> int:
        n = self._n.get((p, a), 0)
        if n == 0:
            if a not in self._action_set:
                raise ValueError(
                    f"Model.{what}: expected an action in {list(self.actions)}, got {a!r}"
                )
            raise ValueError(
                f"Model.{what}: expected at least one experience of action {a!r} from state "
                f"{p!r}, got none"
            )
        return n

    def F(self, p: str, a: str) -> dict[str, float]:  # noqa: N802 (paper notation)
        """Transition probabilities F_pq(a) for every observed destination q (eq. 11).

        Counts every experience, terminated or not; the values sum to 1.
        """
        n = self._require(p, a, "F")
        return {q: c / n for q, c in self._dest[(p, a)].items()}

    def continue_probs(self, p: str, a: str) -> dict[str, float]:
        """Share of E_{a,p} that reached q *without* ending the episode (the future term of eq. 9).

        Sums to ``1 - terminal_prob(p, a)``; destinations reached only by terminated experiences
        are absent.
        """
        n = self._require(p, a, "continue_probs")
        return {q: c / n for q, c in self._dest_cont[(p, a)].items()}

    def continue_counts(self, p: str, a: str) -> dict[str, int]:
        """Raw non-terminated destination counts of E_{a,p} (empty dict if untried)."""
        return dict(self._dest_cont.get((p, a), {}))

    def backup_terms(self, p: str, a: str) -> tuple[int, float, dict[str, int]]:
        """(|E_{a,p}|, sum of r(e), non-terminated destination counts) of a tried pair, for
        planners; the dict is the model's own (read it, never change it). No copy, no checks."""
        key = (p, a)
        return self._n[key], self._r_sum[key], self._dest_cont[key]

    def predecessors(self, q: str) -> AbstractSet[Pair]:
        """The (p, a) pairs with at least one non-terminated experience into q (the model's own
        keys, in first-seen order: read them, never change them)."""
        return self._pred.get(q, _EMPTY).keys()

    def tried_actions(self, p: str) -> Sequence[str]:
        """The actions tried from p, in the order they were first tried (the model's own list:
        read it, never change it)."""
        return self._actions_of.get(p, ())

    def terminal_prob(self, p: str, a: str) -> float:
        """Share of E_{a,p} whose experience ended the episode."""
        n = self._require(p, a, "terminal_prob")
        return self._n_term.get((p, a), 0) / n

    def R(self, p: str, a: str) -> float:  # noqa: N802 (paper notation)
        """Mean observed reinforcement over E_{a,p} (eq. 12)."""
        n = self._require(p, a, "R")
        return self._r_sum[(p, a)] / n

    def reward_sum(self, p: str, a: str) -> float:
        """Sum of r(e) over E_{a,p} (0.0 if untried)."""
        return self._r_sum.get((p, a), 0.0)
