"""The greedy policy of an evaluation episode and its memory (afford.policy.greedy)."""

from __future__ import annotations

from typing import Any

import numpy as np

from afford.policy.agent import Agent
from afford.policy.greedy import GreedyPolicy, decide
from afford.tasks import TaskConfig
from afford.types import Experience
from afford.worlds.representation import Representation


class _Labels(Representation):
    name = "labels"

    def label(self, snapshot: Any) -> str:
        return str(snapshot)


def _agent(rows: list[tuple[int, int, str, str, str]], skills: tuple[str, ...] = ("a", "b"),
           ) -> Agent:
    """An agent that learned from ``rows`` (episode, step, skill, source, destination); a
    destination ``end`` ends the episode with reward 1."""
    agent = Agent(_Labels(), TaskConfig(), np.random.default_rng(0), skills)
    for ep, st, a, s, d in rows:
        agent.add(Experience(episode=ep, step=st, action=a, outcome="success", degree=1.0,
                             reward=float(d == "end"), src=s, dest=d, t_start=0.0, t_end=0.0,
                             terminated=d == "end", truncated=False, src_state=s, dest_state=d),
                  None, None)
    agent.plan()
    return agent


def test_episode_memory_counts_this_episode_s_unchanged_states_as_experiences() -> None:
    """look ends the episode from s once in its one try (x = 1), grab once in 4
    (x = 0.25 / (1 - 0.9 * 3/4) = 0.769): the memoryless policy looks, and keeps looking in a
    layout where look changes nothing. With the episode's memory, a look that left s as it was
    counts as one more experience of (s, look) that stayed: after one, x = 0.5 / (1 - 0.9 / 2)
    = 0.909, still look; after two, (1/3) / (1 - 0.9 * 2/3) = 0.833; after three, 0.25 / 0.325
    = 0.769, a tie with grab that goes to the earlier skill; after four, 0.2 / 0.28 = 0.714:
    grab."""
    rows = ([(0, 0, "look", "s", "end"), (1, 0, "grab", "s", "end")]
            + [(e, 0, "grab", "s", "s") for e in (2, 3, 4)])
    agent = _agent(rows, ("look", "grab", "wait"))
    assert agent.gamma == 0.9
    assert decide(agent, "none", "s", ()) == decide(agent, "episode", "s", ()) == "look"
    assert decide(agent, "episode", "s", ("look",) * 2) == "look"
    assert decide(agent, "episode", "s", ("look",) * 4) == "grab"
    policy = GreedyPolicy(agent, "episode")
    assert [policy.act("s") for _ in range(5)] == ["look"] * 4 + ["grab"]
    assert policy.choices[4] == ("s", ("look",) * 4, "grab")
    # grab stays too: one more stayed experience for it, x = 0.2 / (1 - 0.9 * 0.8) = 0.714,
    # a tie with look's 0.714 after four: the earlier skill
    assert policy.act("s") == "look" and policy.choices[5][1] == ("grab",) + ("look",) * 4
    assert [GreedyPolicy(agent, "none").act("s") for _ in range(6)] == ["look"] * 6
    # a pair tried often barely moves: 100 looks from s, a third end the episode
    often = ([(e, 0, "look", "s", "end" if e % 3 == 0 else "s") for e in range(100)]
             + [(100, 0, "grab", "s", "end")] + [(e, 0, "grab", "s", "s") for e in range(101, 106)])
    agent = _agent(often, ("look", "grab", "wait"))
    assert decide(agent, "episode", "s", ("look",) * 5) == decide(agent, "none", "s", ()) == "look"


def test_episode_memory_forgets_at_the_end_of_the_episode() -> None:
    """Each evaluation episode has its own GreedyPolicy: what one episode saw never carries
    over, and the agent's model and Q are not changed."""
    rows = [(0, 0, "look", "s", "end"), (1, 0, "grab", "s", "end")] + [
        (e, 0, "grab", "s", "s") for e in (2, 3, 4)]
    agent = _agent(rows, ("look", "grab", "wait"))
    q = {s: row.copy() for s, row in agent.greedy_q().items()}
    n = len(agent.model)
    first = GreedyPolicy(agent, "episode")
    [first.act("s") for _ in range(7)]
    assert GreedyPolicy(agent, "episode").act("s") == "look"
    assert len(agent.model) == n
    assert all(np.array_equal(q[s], row) for s, row in agent.greedy_q().items())
