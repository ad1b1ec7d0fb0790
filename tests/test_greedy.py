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
    _learn(agent, rows)
    return agent


def _learn(agent: Agent, rows: list[tuple[int, int, str, str, str]]) -> None:
    """``agent`` learns from ``rows`` as :func:`_agent`'s do, then plans."""
    for ep, st, a, s, d in rows:
        agent.add(Experience(episode=ep, step=st, action=a, outcome="success", degree=1.0,
                             reward=float(d == "end"), src=s, dest=d, t_start=0.0, t_end=0.0,
                             terminated=d == "end", truncated=False, src_state=s, dest_state=d),
                  None, None)
    agent.plan()


def test_episode_memory_counts_this_episode_s_unchanged_states_as_experiences() -> None:
    """look ends the episode from s once in its one try (x = 1), grab once in 4
    (x = 0.25 / (1 - 0.9 * 3/4) = 0.769): the memoryless policy looks, and keeps looking in a
    layout where look changes nothing. With the episode's memory, a look that left s as it was
    counts as one more experience of (s, look) that stayed: after one, x = 0.5 / (1 - 0.9 / 2)
    = 0.909, still look; after two the episode has seen look come back more often than
    training tried it, so look is worth 0: grab. (``stays``, the rule before, has no such bound:
    after two, (1/3) / (1 - 0.9 * 2/3) = 0.833; after three, 0.25 / 0.325 = 0.769, a tie with
    grab that goes to the earlier skill; after four, 0.2 / 0.28 = 0.714: grab.)"""
    rows = ([(0, 0, "look", "s", "end"), (1, 0, "grab", "s", "end")]
            + [(e, 0, "grab", "s", "s") for e in (2, 3, 4)])
    agent = _agent(rows, ("look", "grab", "wait"))
    assert agent.gamma == 0.9
    for memory in ("none", "stays", "episode"):
        assert decide(agent, memory, "s", ()) == "look"
    assert decide(agent, "episode", "s", (("look", 1),)) == "look"
    assert decide(agent, "episode", "s", (("look", 1),) * 2) == "grab"
    assert decide(agent, "stays", "s", (("look", 1),) * 3) == "look"
    assert decide(agent, "stays", "s", (("look", 1),) * 4) == "grab"
    policy = GreedyPolicy(agent, "episode")
    assert [policy.act("s") for _ in range(3)] == ["look", "look", "grab"]
    assert policy.choices[2] == ("s", (("look", 1),) * 2, "grab")
    # grab comes back too: x = 0.2 / (1 - 0.9 * 0.8) = 0.714 > look's 0 and wait's 0; after
    # grab's fifth (more than its 4 tries), both are worth 0: wait, which came back least
    assert [policy.act("s") for _ in range(5)] == ["grab"] * 4 + ["wait"]
    assert [GreedyPolicy(agent, "none").act("s") for _ in range(6)] == ["look"] * 6
    old = GreedyPolicy(agent, "stays")
    assert [old.act("s") for _ in range(5)] == ["look"] * 4 + ["grab"]
    # a pair tried often barely moves: 100 looks from s, a third end the episode
    often = ([(e, 0, "look", "s", "end" if e % 3 == 0 else "s") for e in range(100)]
             + [(100, 0, "grab", "s", "end")] + [(e, 0, "grab", "s", "s") for e in range(101, 106)])
    agent = _agent(often, ("look", "grab", "wait"))
    assert decide(agent, "episode", "s", (("look", 1),) * 5) == decide(agent, "none", "s", ()) == "look"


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


def test_a_state_the_agent_never_acted_in_is_not_left_to_one_skill() -> None:
    """Every skill is worth 0 in a state the agent never tried anything in: the memoryless
    policy repeats the first skill; with the episode's memory each one that left the state as
    it was gives way to one that came back fewer times (``stays``, the rule before, repeats the
    first skill too)."""
    agent = _agent([(0, 0, "look", "s", "end")], ("look", "grab", "wait"))
    for memory in ("none", "stays"):
        assert [GreedyPolicy(agent, memory).act("new") for _ in range(4)] == ["look"] * 4
    policy = GreedyPolicy(agent, "episode")
    assert [policy.act("new") for _ in range(4)] == ["look", "grab", "wait", "look"]


def test_episode_memory_counts_a_return_with_nothing_gained() -> None:
    """pick from s ends the episode in 2 of 3 tries and reached h in the third; drop from h went
    back to s in its one try; wait from h ends the episode once in 4, else stays. V(s) = 0.913,
    V(h) = 0.9 V(s) = 0.822 > wait's 0.25 + 0.675 V(h) = 0.805: in a layout where pick takes
    the wrong object, the policy picks and drops for ever. Coming back to h with no reward since
    it left h counts as one more experience of (h, drop) that stayed: x_drop = 0.9 * 0.913 / 2
    / (1 - 0.45) = 0.747 < x_wait = 0.25 / 0.325 = 0.769, and the loop ends (``stays`` never
    sees it: no skill left a state as it was at once)."""
    rows = ([(0, 0, "pick", "s", "h"), (0, 1, "drop", "h", "s"), (0, 2, "pick", "s", "end"),
             (1, 0, "pick", "s", "end")]
            + [(2, i, "wait", "h", "h") for i in range(3)] + [(2, 3, "wait", "h", "end")])
    agent = _agent(rows, ("pick", "drop", "wait"))
    for memory, want in (("stays", ["pick", "drop"] * 3), ("episode", ["pick", "drop", "pick", "wait"])):
        policy = GreedyPolicy(agent, memory)
        got = []
        for state in (["s", "h"] * 3)[:len(want)]:
            got.append(policy.act(state))
            policy.observe(0.0)
        assert got == want, memory
    # a reward on the way makes the return progress, not a loop
    policy = GreedyPolicy(agent, "episode")
    for state, reward in (("s", 0.0), ("h", 1.0), ("s", 0.0)):
        policy.act(state)
        policy.observe(reward)
    assert policy.act("h") == "drop" and policy.choices[-1][1] == ()


def test_loops_memory_counts_a_return_as_the_loop_it_was() -> None:
    """As above, but drop from h went back to s in both of its two tries. x_drop with k
    returns is 0.9 * 2 V(s) / (2 + k) / (1 - g), V(s) = 0.913; ``episode`` counts a return two
    skills after drop as one step (g = 0.9 k / (2 + k)): after one return x_drop = 0.782 >
    x_wait = 0.769, so the policy goes round the loop once more. ``loops`` counts it as the
    two steps it took (g = 0.81 k / (2 + k)): x_drop = 0.750 < 0.769 after the first, wait."""
    rows = ([(0, 0, "pick", "s", "h"), (0, 1, "drop", "h", "s"), (0, 2, "pick", "s", "end"),
             (1, 0, "pick", "s", "end"), (3, 0, "drop", "h", "s")]
            + [(2, i, "wait", "h", "h") for i in range(3)] + [(2, 3, "wait", "h", "end")])
    agent = _agent(rows, ("pick", "drop", "wait"))
    want = {"episode": ["pick", "drop", "pick", "drop", "pick", "wait"],
            "loops": ["pick", "drop", "pick", "wait"]}
    for memory, moves in want.items():
        policy = GreedyPolicy(agent, memory, near=0.05)
        got = []
        for state in (["s", "h"] * 3)[:len(moves)]:
            got.append(policy.act(state))
            policy.observe(0.0)
        assert got == moves, memory
        assert policy.choices[2][1] == (("pick", 2),)


def test_loops_memory_takes_a_near_skill_that_came_back_less() -> None:
    """look and grab from s end the episode in 12 and 11 of 20 tries, else stay:
    x_look = 0.9375, x_grab = 0.924. After one return of look, x_look = 0.930 is still the
    larger, and ``episode`` looks again; ``loops`` takes grab, within near (0.05 of the reward
    range 1) of the best and never come back. With near 0 it looks again too."""
    rows = ([(e, 0, "look", "s", "end" if e < 12 else "s") for e in range(20)]
            + [(20 + e, 0, "grab", "s", "end" if e < 11 else "s") for e in range(20)])
    agent = _agent(rows, ("look", "grab"))
    back = (("look", 1),)
    assert decide(agent, "loops", "s", (), 0.05) == "look"
    assert decide(agent, "episode", "s", back) == "look"
    assert decide(agent, "loops", "s", back, 0.0) == "look"
    assert decide(agent, "loops", "s", back, 0.05) == "grab"
    # a skill worth 0 (never tried here) is no candidate, however near
    agent = _agent([(0, 0, "look", "s", "end"), (1, 0, "look", "s", "s")], ("look", "grab"))
    assert decide(agent, "loops", "s", back, 1.0) == "look"


def test_loops_memory_never_turns_to_a_skill_worth_less_than_the_best() -> None:
    """When no skill is worth more than 0 (look came back, wait never tried: both 0) the policy
    takes a skill at the best value, never pick, whose one try cost -1, though pick alone has
    not come back: in forage-red, before the colour split, that would pick every wrong object."""
    agent = _agent([(0, 0, "look", "s", "s")], ("look", "pick", "wait"))
    agent.add(Experience(episode=1, step=0, action="pick", outcome="success", degree=1.0,
                         reward=-1.0, src="s", dest="h", t_start=0.0, t_end=0.0,
                         terminated=False, truncated=False, src_state="s", dest_state="h"),
              None, None)
    agent.plan()
    back = (("look", 1), ("wait", 2))
    assert decide(agent, "loops", "s", back, 0.05) in ("look", "wait")
    assert decide(agent, "loops", "s", back, 1.0) in ("look", "wait")


def test_a_skill_that_came_back_to_the_same_observation_is_worth_0_there() -> None:
    """goto from v ends the episode in 1 of 4 tries, else stays; find always stays (it shows
    another object: a new feature row, the same state). x_goto = 0.25 / (1 - 0.9 * 3/4) =
    0.769; after one return, 0.2 / (1 - 0.9 * 4/5) = 0.714, still goto, and find, which never
    leaves v, is worth 0. ``greedy.unchanged``: a goto that came back to the row it left is worth
    0 in that row, so the policy takes find (the fewest returns among skills at 0), and goto
    again once find shows a new row. Without it, or without a feature row, goto again."""
    rows = ([(0, 0, "goto", "v", "end")] + [(e, 0, "goto", "v", "v") for e in (1, 2, 3)]
            + [(e, 0, "find", "v", "v") for e in (4, 5, 6, 7)])
    agent = _agent(rows, ("find", "goto"))
    assert decide(agent, "loops", "v", (), 0.05) == "goto"
    assert decide(agent, "loops", "v", (("goto", 1),), 0.05) == "goto"
    assert decide(agent, "loops", "v", (("goto", 0), ("goto", 1)), 0.05) == "find"
    rows_seen = [np.array([1.0, np.nan]), np.array([1.0, np.nan]), np.array([2.0, np.nan]),
                 np.array([2.0, np.nan])]
    for unchanged, with_rows, want in ((True, True, ["goto", "find", "goto", "find"]),
                                       (False, True, ["goto", "goto", "goto", "goto"]),
                                       (True, False, ["goto", "goto", "goto", "goto"])):
        seen = iter(rows_seen)
        agent.label = lambda snap, seen=seen, rows=with_rows: (  # type: ignore[method-assign]
            snap, next(seen) if rows else None)
        policy = GreedyPolicy(agent, "loops", near=0.05, unchanged=unchanged)
        got = []
        for _ in range(4):
            got.append(policy.act("v"))
            policy.observe(0.0)
        assert got == want, (unchanged, with_rows)
        if unchanged and with_rows:  # goto came back unchanged in the second row too
            assert policy.choices[-1][1] == (("find", 1), ("goto", 0), ("goto", 1), ("goto", 1))
    # a return after a longer loop is not blamed on the skill: another state's skill may have
    # undone what it did
    agent.label = lambda snap: (snap, np.array([1.0]))  # type: ignore[method-assign]
    policy = GreedyPolicy(agent, "loops", near=0.05, unchanged=True)
    for state in ("v", "w", "v"):
        policy.act(state)
        policy.observe(0.0)
    assert policy.choices[-1][1:] == ((("goto", 2),), "goto")


def test_the_backup_terms_decide_reads_are_of_the_agent_as_it_is_now() -> None:
    """decide solves eq. 9 again from terms the agent keeps per state (Agent.greedy_backups);
    they are the model's and Q's as they are at the call: after more experiences and a plan,
    the same context gives the choice of the new model, as a fresh agent given them all would."""
    first = [(0, 0, "look", "s", "end"), (1, 0, "grab", "s", "end")]
    more = [(e, 0, "look", "s", "s") for e in (2, 3, 4)]
    agent = _agent(first, ("look", "grab"))
    context = (("grab", 1),)
    assert decide(agent, "loops", "s", context) == "look"
    assert agent.greedy_backups("s") == ((1, 1.0, 0.0, 0), (1, 1.0, 0.0, 0))
    _learn(agent, more)  # look now stays in s 3 times in 4
    fresh = _agent(first + more, ("look", "grab"))
    assert agent.greedy_backups("s") == fresh.greedy_backups("s") == ((4, 1.0, 0.0, 3),
                                                                      (1, 1.0, 0.0, 0))
    # look: 0.25 / (1 - 0.9 * 3/4) = 0.769; grab, back once: 0.5 / (1 - 0.9 / 2) = 0.909
    assert decide(agent, "loops", "s", context) == "grab"
    for ctx in ((), context, (("grab", 1), ("look", 1))):
        assert decide(agent, "loops", "s", ctx) == decide(fresh, "loops", "s", ctx)
