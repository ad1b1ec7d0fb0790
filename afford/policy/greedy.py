"""The greedy policy of an evaluation episode (eq. 8), with the memory ``greedy.memory`` sets.

Evaluation (:mod:`afford.evaluate`) runs it on fixed layouts; it reads the agent's greedy Q
(:meth:`afford.policy.agent.Agent.greedy_q`) and model (eq. 10-12), never changing them.

Over a vocabulary that aliases states, a memoryless policy can repeat a skill that leaves the
internal state as it was until the episode's action limit: the model's estimate for the pair
averages the situations the state aliases, where the skill works and where it never does
(docs/exploration.md, *The greedy policy*), or a pair of skills that undo each other (pick, then
drop, in an aliased state where pick takes the wrong object). With ``memory: loops`` (the
default) the policy counts what it saw in this episode: every time the episode came back to a
state with nothing gained since it last left it (no positive reward) is one more experience of
the skill it left with that came back, after as many steps as the loop took, the state's value
is solved again with it, and a skill nearly as good that came back less is tried first.
``memory: episode`` (the rule before) counts each return as a stay of one step; ``memory:
stays`` counts only a skill that left the state as it was at once (ablations).

With ``greedy.unchanged`` (the default) a skill that came back at once (the next decision) to
the very observation it left (the same feature row, acquired representation only) changed
nothing the agent can see, so it is worth 0 for as long as the episode sees that observation
(docs/exploration.md, *Unchanged observations*). A longer loop is not blamed so: other skills
on the way may have undone what it did (DoorKey's pick, then drop). In forage, before the size
split, a ``goto`` to a large object comes back at once to the same row, and ``find``, which shows
another object, is taken; the count alone went on with ``goto``, since 20 returns barely move
a pair tried 20 times.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from afford.policy.agent import Agent
from afford.types import Context, GreedyChoice


def decide(agent: Agent, memory: str, state: str, context: Context, near: float = 0.0) -> str:
    """The greedy action in ``state`` given what the episode saw there (``context``).

    - ``none``: argmax Q (eq. 8); ``context`` is empty.
    - ``loops`` (the default) and ``episode``: ``context`` = one entry ``(b, L)`` per time the
      episode came back to ``state`` with nothing gained, L skill executions after it left it
      with skill b (:class:`GreedyPolicy`). Each counts as one more experience of (state, b),
      with reward 0, that came back to ``state``, and eq. 9 is solved again for this one
      state, every other state's value as the agent has it: with n_b experiences of
      (state, b), their reward sum R_b, s_b of them staying in ``state`` and
      M_b = sum_{d != state} c_b(d) V(d) over the others' destinations d (eq. 11-12), skill b
      taken until it leaves is worth x_b = (R_b + gamma M_b) / (n_b + k_b) / (1 - g_b).
      ``episode`` (the rule before) counts each entry as a stay of one step,
      g_b = gamma (s_b + k_b) / (n_b + k_b). ``loops`` counts it as the loop it was:
      g_b = (gamma s_b + sum_entries gamma^L) / (n_b + k_b), so a return after a loop of
      three skills costs b what three steps of discount cost, not one. (The fixed point of
      V = max_b [...] is max_b x_b, so with an empty context this is eq. 8's own choice.)
      A pair tried often barely moves (a find from "large object visible" tried 100 times,
      whose next object is often large too); a pair tried once that has now come back gives
      way to the next-best skill. Once the episode has seen b come back more often than
      training tried it (k_b > n_b), this layout's evidence outweighs the training estimate
      and b is worth 0, as a skill never tried in ``state`` is (the plain Q's 0).
      ``episode`` takes argmax_b x_b; equal x_b (every skill of a state the agent never tried
      anything in, say) go to the skill with the fewest entries, then the earlier skill, so the
      policy goes through them instead of repeating one. ``loops`` takes, among the skills
      within ``near * (R_hi - R_lo)`` (``greedy.near``) of the best x_b and worth more than 0
      (when none is, the skills at the best x_b), the one that came back fewest times, then
      the higher x_b, then the earlier skill: after a return, a skill about as good as the one that
      looped is tried before the loop is gone round again. (With ``greedy.pessimism`` > 0 the
      other states' values are the lower-confidence ones and this state's x_b use the plain
      mean reward.) An entry ``(b, 0)`` (``greedy.unchanged``) says b came back to the
      observation the episode is in now, unchanged: b is worth 0.
    - ``stays`` (an ablation): an entry only when b left ``state`` as it was at once, one step
      of discount, no k_b > n_b bound, and equal x_b go to the earlier skill.
    """
    if memory == "none" or not context:
        return agent.greedy_action(state)
    gamma = agent.gamma
    stays, loops = memory == "stays", memory == "loops"
    xs: list[tuple[float, int]] = []  # (x_b, k_b) per skill
    for b, (n, r_sum, leave, stay) in zip(agent.skills, agent.greedy_backups(state), strict=True):
        x = 0.0
        back = [length for skill, length in context if skill == b and length > 0]
        k = len(back)
        if n > 0 and (stays or k <= n) and (b, 0) not in context:
            if loops:
                g = (gamma * stay + sum(gamma ** length for length in back)) / (n + k)
            else:
                g = gamma * ((stay + k) / (n + k))
            x = (r_sum + gamma * leave) / (n + k) / (1.0 - g)
        xs.append((x, k))
    if loops:
        top = max(x for x, _ in xs)
        lo = top - near * (agent.r_hi - agent.r_lo) - 1e-12
        pool = ([j for j, (x, _) in enumerate(xs) if x >= lo and x > 0]
                or [j for j, (x, _) in enumerate(xs) if x > top - 1e-12])
        return agent.skills[min(pool, key=lambda j: (xs[j][1], -xs[j][0], j))]
    best, choice = (-np.inf, 0), agent.skills[0]
    for b, (x, k) in zip(agent.skills, xs, strict=True):
        tie = -k if not stays else 0
        if x > best[0] + 1e-12 or (x > best[0] - 1e-12 and tie > best[1]):
            best, choice = (max(x, best[0]), tie), b
    return choice


@dataclass
class GreedyPolicy:
    """The agent's greedy policy over one episode (:func:`decide`), remembering each choice.

    With a memory it needs the rewards: whoever runs the episode calls
    :meth:`observe` after each step (evaluation does, :mod:`afford.evaluate`); a step it is not
    told of counts as no reward. With ``unchanged`` (``greedy.unchanged``), a skill that came back
    at once to the feature row it left is marked ``(b, 0)`` in the context of every later
    decision in that state and row.
    """

    agent: Agent
    memory: str = "none"  # greedy.memory
    near: float = 0.0  # greedy.near (memory loops)
    unchanged: bool = False  # greedy.unchanged
    choices: list[GreedyChoice] = field(default_factory=list)
    _stayed: dict[str, Context] = field(default_factory=dict)  # state -> (skill, L) of each
    # time the episode left it with skill and came back to it L skills later, nothing gained
    _last: dict[str, int] = field(default_factory=dict)  # state -> its latest choice's index
    _gain: list[float] = field(default_factory=lambda: [0.0])  # reward summed before choice i
    _seen: list[bytes | None] = field(default_factory=list)  # the feature row of choice i
    _dead: dict[tuple[str, bytes], set[str]] = field(default_factory=dict)  # (state, row) ->
    # the skills that came back to it unchanged

    def observe(self, reward: float) -> None:
        """The reward of the step the latest choice took."""
        self._gain.append(self._gain[-1] + reward)

    def act(self, snapshot: Any) -> str:
        state, x = self.agent.label(snapshot)
        row = None  # the feature row as bytes, so that nan (a feature that does not apply) is nan
        if self.unchanged and x is not None:
            row = np.isnan(x).tobytes() + np.nan_to_num(x, nan=0.0).tobytes()
        context: Context = ()
        if self.memory != "none":
            now = len(self.choices)
            while len(self._gain) <= now:  # steps nobody reported: no reward
                self._gain.append(self._gain[-1])
            if self.memory == "stays":  # only the step before, whatever it paid
                came_back = now > 0 and self.choices[now - 1][0] == state
                last = now - 1
            else:  # the latest visit here, if nothing was gained since
                last = self._last.get(state, -1)
                came_back = last >= 0 and self._gain[now] - self._gain[last] <= 0
            if came_back:
                entry = (self.choices[last][2], now - last)
                self._stayed[state] = self._stayed.get(state, ()) + (entry,)
                if entry[1] == 1 and row is not None and self._seen[last] == row:
                    self._dead.setdefault((state, row), set()).add(entry[0])
            self._last[state] = now
            dead = () if row is None else tuple((b, 0) for b in self._dead.get((state, row), ()))
            context = tuple(sorted(self._stayed.get(state, ()) + dead))
        self._seen.append(row)
        action = decide(self.agent, self.memory, state, context, self.near)
        self.choices.append((state, context, action))
        return action
