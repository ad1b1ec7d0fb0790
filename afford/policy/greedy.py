"""The greedy policy of an evaluation episode (eq. 8), with the memory ``greedy.memory`` sets.

Evaluation (:mod:`afford.evaluate`) runs it on fixed layouts; it reads the agent's greedy Q
(:meth:`afford.policy.agent.Agent.greedy_q`) and model (eq. 10-12), never changing them.

Over a vocabulary that aliases states, a memoryless policy can repeat a skill that leaves the
internal state as it was until the episode's action limit: the model's estimate for the pair
averages the situations the state aliases, where the skill works and where it never does
(docs/exploration.md, *The greedy policy*), or a pair of skills that undo each other (pick, then
drop, in an aliased state where pick takes the wrong object). With ``memory: episode`` the policy
counts what it saw in this episode: every time the episode came back to a state with nothing
gained since it last left it (no positive reward) is one more experience of the skill it left
with that stayed, and the state's value is solved again with it. ``memory: stays`` counts only a
skill that left the state as it was at once (the rule before; an ablation).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from afford.policy.agent import Agent
from afford.types import GreedyChoice


def decide(agent: Agent, memory: str, state: str, context: tuple[str, ...]) -> str:
    """The greedy action in ``state`` given what the episode saw there (``context``).

    - ``none``: argmax Q (eq. 8); ``context`` is empty.
    - ``episode``: ``context`` = one entry per time the episode came back to ``state`` with
      nothing gained since it left it with skill b (:class:`GreedyPolicy`). Each counts as one
      more experience of (state, b) that stayed (reward 0), and eq. 9 is solved again for
      this one state, every other state's value as the agent has it: with n_b experiences of
      (state, b), mean reward r_b, p_b = P(state | state, b) and
      M_b = sum_{d != state} P(d | state, b) V(d) (eq. 11-12), k_b entries of b make them
      n_b + k_b, n_b r_b / (n_b + k_b), (n_b p_b + k_b) / (n_b + k_b) and
      n_b M_b / (n_b + k_b). Skill b taken until it leaves is worth
      x_b = (r_b + gamma M_b) / (1 - gamma p_b), and the policy takes argmax_b x_b (the fixed
      point of V = max_b [r_b + gamma (p_b V + M_b)] is max_b x_b, so with an empty context
      this is eq. 8's own choice). A pair tried often barely moves (a find from "large object
      visible" tried 100 times, whose next object is often large too); a pair tried once that
      has now come back twice gives way to the next-best skill. Once the episode has seen b
      come back more often than training tried it (k_b > n_b), this layout's evidence
      outweighs the training estimate and b is worth 0, as a skill never tried in ``state``
      is (the plain Q's 0). Equal x_b (every skill of a state the agent never tried anything
      in, say) go to the skill with the fewest entries, then the earlier skill, so the policy
      goes through them instead of repeating one. (With ``greedy.pessimism`` > 0 the other
      states' values are the lower-confidence ones and this state's x_b use the plain mean
      reward.)
    - ``stays`` (the rule before; an ablation): an entry only when b left ``state`` as it was
      at once, no k_b > n_b bound, and equal x_b go to the earlier skill.
    """
    if memory == "none" or not context:
        return agent.greedy_action(state)
    q = agent.greedy_q()
    gamma, model = agent.gamma, agent.model
    stays = memory == "stays"
    best, choice = (-np.inf, 0), agent.skills[0]
    for b in agent.skills:
        x = 0.0
        k = context.count(b)
        n = 0
        if model.tried(state, b):
            n, r_sum, cont = model.backup_terms(state, b)
        if n > 0 and (stays or k <= n):
            leave = sum(c * float(np.max(q[d])) for d, c in cont.items()
                        if d != state and d in q)
            p_stay = (cont.get(state, 0) + k) / (n + k)
            x = (r_sum + gamma * leave) / (n + k) / (1.0 - gamma * p_stay)
        tie = -k if not stays else 0
        if x > best[0] + 1e-12 or (x > best[0] - 1e-12 and tie > best[1]):
            best, choice = (max(x, best[0]), tie), b
    return choice


@dataclass
class GreedyPolicy:
    """The agent's greedy policy over one episode (:func:`decide`), remembering each choice.

    With ``memory: episode`` it needs the rewards: whoever runs the episode calls
    :meth:`observe` after each step (evaluation does, :mod:`afford.evaluate`); a step it is not
    told of counts as no reward.
    """

    agent: Agent
    memory: str = "none"  # greedy.memory
    choices: list[GreedyChoice] = field(default_factory=list)
    _stayed: dict[str, tuple[str, ...]] = field(default_factory=dict)  # state -> skills that
    # left it and came back to it with nothing gained in this episode (one entry per time)
    _last: dict[str, int] = field(default_factory=dict)  # state -> its latest choice's index
    _gain: list[float] = field(default_factory=lambda: [0.0])  # reward summed before choice i

    def observe(self, reward: float) -> None:
        """The reward of the step the latest choice took."""
        self._gain.append(self._gain[-1] + reward)

    def act(self, snapshot: Any) -> str:
        state, _ = self.agent.label(snapshot)
        context: tuple[str, ...] = ()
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
                self._stayed[state] = self._stayed.get(state, ()) + (self.choices[last][2],)
            self._last[state] = now
            context = tuple(sorted(self._stayed.get(state, ())))
        action = decide(self.agent, self.memory, state, context)
        self.choices.append((state, context, action))
        return action
