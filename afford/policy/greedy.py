"""The greedy policy of an evaluation episode (eq. 8), with the memory ``greedy.memory`` sets.

Evaluation (:mod:`afford.evaluate`) runs it on fixed layouts; it reads the agent's greedy Q
(:meth:`afford.policy.agent.Agent.greedy_q`) and model (eq. 10-12), never changing them.

Over a vocabulary that aliases states, a memoryless policy can repeat a skill that leaves the
internal state as it was until the episode's action limit: the model's estimate for the pair
averages the situations the state aliases, where the skill works and where it never does
(docs/exploration.md, *The greedy policy*). With ``memory: episode`` the policy counts what it
saw in this episode: every time a skill left the state as it was is one more experience of
that pair that stayed, and the state's value is solved again with it.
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
    - ``episode``: ``context`` = one entry per time a skill left ``state`` as it was in this
      episode. Each counts as one more experience of that pair that stayed (reward 0), and
      eq. 9 is solved again for this one state, every other state's value as the agent has
      it: with n_b experiences of (state, b), mean reward r_b, p_b = P(state | state, b) and
      M_b = sum_{d != state} P(d | state, b) V(d) (eq. 11-12), k_b entries of b make them
      n_b + k_b, n_b r_b / (n_b + k_b), (n_b p_b + k_b) / (n_b + k_b) and
      n_b M_b / (n_b + k_b). Skill b taken until it leaves is worth
      x_b = (r_b + gamma M_b) / (1 - gamma p_b), and the policy takes argmax_b x_b (the fixed
      point of V = max_b [r_b + gamma (p_b V + M_b)] is max_b x_b, so with an empty context
      this is eq. 8's own choice). A pair tried often barely moves (a find from "large object
      visible" tried 100 times, whose next object is often large too); a pair tried once that
      has now failed twice here gives way to the next-best skill. A skill never tried in
      ``state`` is worth 0, as in the plain Q. (With ``greedy.pessimism`` > 0 the other states'
      values are the lower-confidence ones and this state's x_b use the plain mean reward.)
    """
    if memory != "episode" or not context:
        return agent.greedy_action(state)
    q = agent.greedy_q()
    gamma, model = agent.gamma, agent.model
    best, choice = -np.inf, agent.skills[0]
    for b in agent.skills:
        x = 0.0
        k = context.count(b)
        if model.tried(state, b):
            n, r_sum, cont = model.backup_terms(state, b)
            leave = sum(c * float(np.max(q[d])) for d, c in cont.items()
                        if d != state and d in q)
            p_stay = (cont.get(state, 0) + k) / (n + k)
            x = (r_sum + gamma * leave) / (n + k) / (1.0 - gamma * p_stay)
        if x > best + 1e-12:
            best, choice = x, b
    return choice


@dataclass
class GreedyPolicy:
    """The agent's greedy policy over one episode (:func:`decide`), remembering each choice."""

    agent: Agent
    memory: str = "none"  # greedy.memory
    choices: list[GreedyChoice] = field(default_factory=list)
    _stayed: dict[str, tuple[str, ...]] = field(default_factory=dict)  # state -> skills that
    # left it as it was in this episode (one entry per time)

    def act(self, snapshot: Any) -> str:
        state, _ = self.agent.label(snapshot)
        context: tuple[str, ...] = ()
        if self.memory == "episode":
            if self.choices and self.choices[-1][0] == state:
                self._stayed[state] = self._stayed.get(state, ()) + (self.choices[-1][2],)
            context = tuple(sorted(self._stayed.get(state, ())))
        action = decide(self.agent, self.memory, state, context)
        self.choices.append((state, context, action))
        return action
