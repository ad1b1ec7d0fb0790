"""Benchmark of the Minigrid world (afford/worlds/minigrid; needs ``pip install 'afford[minigrid]'``).

Run: python bench/minigrid.py [cost|conditions|learn|all] [--quick] [options]

cost        The cost of a Minigrid experience (one skill execution) under random skills in
            configs/world/minigrid-doorkey.yaml: wall time per skill execution and primitive
            steps per skill (mean / max), against the bare ``env.step`` rate of the same env.

conditions  The outcome conditions learned (shipped configs/conditions.yaml) from a random-skill
            exploration log (configs/tasks/minigrid-explore.yaml; default 10000 experiences,
            seed 0, as configs/experiments/minigrid.yaml), next to Minigrid's real rules written
            in the same feature language, both scored on the same held-out experiences
            (held-out accuracy = correct / definite predictions; undetermined share).

learn       Task learning on configs/tasks/minigrid-doorkey.yaml: the acquired representation
            (over the conditions above, with splitting) and a tabular Q-learning baseline over
            Minigrid's primitive actions (left, right, forward, pickup, drop, toggle) and its
            symbolic observation (the 7x7 ``image`` and ``direction``; the carried object shows
            in the image). Both are scored by the greedy policy's success rate (the episode
            reaches the goal) on the same fixed evaluation layouts (default 100, env seeds drawn
            from the task's evaluation seed like every afford evaluation), at checkpoints in
            skill executions and in primitive steps. The baseline gets the acquired runs'
            primitive-step budget, and --q-scale times it. Q-learning: alpha 0.5, gamma 0.99,
            epsilon 0.1, Q = 0 at the start, ties broken at random; evaluation episodes run to
            Minigrid's max_steps (640 on 8x8). Acquired evaluation episodes run to the task's
            max_actions (30 skills) or max_steps, whichever comes first.
"""

from __future__ import annotations

import argparse
import csv
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

# this file is called minigrid.py: keep its folder off the path so that `import minigrid` finds
# the package, not this script
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
WORLD = ROOT / "configs" / "world" / "minigrid-doorkey.yaml"
EXPLORE = ROOT / "configs" / "tasks" / "minigrid-explore.yaml"
TASK = ROOT / "configs" / "tasks" / "minigrid-doorkey.yaml"
GA = ROOT / "configs" / "conditions.yaml"

#: Minigrid's real rules in the world's feature language (the paper's notation): when each
#: skill succeeds (pre, on the source snapshot) and what its success looks like (ind, on the
#: destination snapshot). find and goto depend on cells out of view; see docs/minigrid.md.
TRUE_RULES: dict[str, dict] = {
    "pick.pre": {"rules": [
        {"tests": [{"feature": "holding", "op": "==", "value": True}], "label": "failure"},
        {"tests": [{"feature": "in_front", "op": "==", "value": True},
                   {"feature": "type", "op": "==", "value": "key"}], "label": "success"},
        {"tests": [{"feature": "in_front", "op": "==", "value": True},
                   {"feature": "type", "op": "==", "value": "ball"}], "label": "success"},
        {"tests": [{"feature": "in_front", "op": "==", "value": True},
                   {"feature": "type", "op": "==", "value": "box"}], "label": "success"}],
        "default": "failure"},
    "drop.pre": {"rules": [
        {"tests": [{"feature": "holding", "op": "==", "value": True},
                   {"feature": "clear_ahead", "op": "==", "value": True}], "label": "success"}],
        "default": "failure"},
    "toggle.pre": {"rules": [
        {"tests": [{"feature": "in_front", "op": "==", "value": True},
                   {"feature": "state", "op": "==", "value": "closed"}], "label": "success"},
        {"tests": [{"feature": "in_front", "op": "==", "value": True},
                   {"feature": "state", "op": "==", "value": "locked"},
                   {"feature": "held_type", "op": "==", "value": "key"},
                   {"feature": "same_color", "op": "==", "value": True}], "label": "success"},
        {"tests": [{"feature": "in_front", "op": "==", "value": True},
                   {"feature": "type", "op": "==", "value": "box"}], "label": "success"}],
        "default": "failure"},
    "toggle.ind": {"rules": [
        {"tests": [{"feature": "in_front", "op": "==", "value": True},
                   {"feature": "state", "op": "==", "value": "open"}], "label": "success"}],
        "default": "failure"},
    "goto.pre": {"rules": [
        {"tests": [{"feature": "visible", "op": "==", "value": True}], "label": "success"}],
        "default": "failure"},
    "goto.ind": {"rules": [
        {"tests": [{"feature": "in_front", "op": "==", "value": True}], "label": "success"}],
        "default": "failure"},
    "pick.ind": {"rules": [
        {"tests": [{"feature": "holding", "op": "==", "value": True},
                   {"feature": "unchanged", "op": "==", "value": False}], "label": "success"}],
        "default": "failure"},
    "drop.ind": {"rules": [
        {"tests": [{"feature": "holding", "op": "==", "value": False},
                   {"feature": "unchanged", "op": "==", "value": False}], "label": "success"}],
        "default": "failure"},
    "find.ind": {"rules": [
        {"tests": [{"feature": "visible", "op": "==", "value": True},
                   {"feature": "unchanged", "op": "==", "value": False}], "label": "success"}],
        "default": "failure"},
    "explore.pre": {"rules": [
        {"tests": [{"feature": "unexplored", "op": "==", "value": True}], "label": "success"}],
        "default": "failure"},
    "explore.ind": {"rules": [
        {"tests": [{"feature": "unchanged", "op": "==", "value": False}], "label": "success"}],
        "default": "failure"},
}
TRUE_NOTES = {
    "goto.pre": "+ a path over seen cells exists",
    "goto.ind": "or: standing on a goal / open doorway",
    "find.pre": "depends on objects out of view",
    "explore.pre": "+ the env does not end the episode first",
    "find.ind": "a find cut short by max_steps also changed the view",
    "explore.ind": "an explore that timed out also moved",
}


ENV_OVERRIDE: list[str] = []  # --env


def _world():
    from afford.worlds import load_world_config

    cfg = load_world_config(WORLD)
    if ENV_OVERRIDE:
        cfg.env = ENV_OVERRIDE[0]
    return cfg


# ---------------------------------------------------------------------------------------------
# cost
# ---------------------------------------------------------------------------------------------
def bench_cost(experiences: int) -> None:
    from afford.worlds import kind_of
    from afford.worlds.minigrid.world import env_seed

    cfg = _world()
    kind = kind_of(cfg)
    world = kind.make(cfg)
    rng = np.random.default_rng(0)
    secs: dict[str, list[float]] = defaultdict(list)
    steps: dict[str, list[float]] = defaultdict(list)
    n, ep = 0, 0
    t_all = time.perf_counter()
    while n < experiences:
        world.reset(np.random.default_rng(ep))
        ep += 1
        for _ in range(40):
            skill = kind.skills[int(rng.integers(len(kind.skills)))]
            t0 = time.perf_counter()
            res = world.run_skill(skill)
            world.snapshot()
            secs[skill].append(time.perf_counter() - t0)
            steps[skill].append(res.t_end - res.t_start)
            n += 1
            if res.world_terminated or n >= experiences:
                break
    total = time.perf_counter() - t_all
    env = world.env
    env.reset(seed=env_seed(np.random.default_rng(0)))
    k = 20_000
    acts = rng.integers(0, 6, size=k)
    t0 = time.perf_counter()
    for a in acts:
        _, _, term, trunc, _ = env.step(int(a))
        if term or trunc:
            env.reset(seed=int(a))
    raw = k / (time.perf_counter() - t0)
    all_steps = sum(sum(v) for v in steps.values())
    print(f"\n## cost of a Minigrid experience ({cfg.env}, {n} random skill executions, "
          f"{ep} episodes)\n")
    print("| skill | executions | ms per execution | primitive steps: mean | max | us per step |")
    print("|---|---|---|---|---|---|")
    for s in kind.skills:
        ms = 1000 * float(np.mean(secs[s]))
        st = float(np.mean(steps[s]))
        per = 1e6 * float(np.sum(secs[s])) / max(float(np.sum(steps[s])), 1)
        print(f"| {s} | {len(secs[s])} | {ms:.3f} | {st:.2f} | {max(steps[s]):.0f} | {per:.0f} |")
    print(f"\nall skills: {1000 * total / n:.3f} ms per experience (incl. reset and snapshot), "
          f"{all_steps / n:.2f} primitive steps per experience, "
          f"{all_steps / total:.0f} primitive steps/s through the skills; "
          f"bare env.step: {raw:.0f} steps/s")


# ---------------------------------------------------------------------------------------------
# conditions
# ---------------------------------------------------------------------------------------------
def make_conditions(d: Path, experiences: int, seed: int) -> tuple[Path, float, float]:
    from afford.learn_conditions import load_ga_config, run_learn_conditions
    from afford.simulate import run_simulate
    from afford.tasks import load_task
    from afford.worlds import kind_of

    cfg = _world()
    t0 = time.perf_counter()
    run_simulate(cfg, load_task(EXPLORE, kind_of(cfg)), d / "sim", experiences=experiences,
                 seed=seed, progress=False)
    t_sim = time.perf_counter() - t0
    out = d / "sim" / "conditions.yaml"
    run_learn_conditions(load_ga_config(GA), [d / "sim"], out, console=None)
    return out, t_sim, time.perf_counter() - t0 - t_sim


def bench_conditions(experiences: int, seed: int) -> Path:
    from afford.conditions.learn import KINDS
    from afford.conditions.rules import UNDETERMINED, RuleList
    from afford.learn_conditions import load_conditions
    from afford.logs import read_log
    from afford.worlds.minigrid import KIND

    d = Path(tempfile.mkdtemp(prefix="bench-minigrid-"))
    path, t_sim, t_learn = make_conditions(d, experiences, seed)
    conds = load_conditions(path)
    cfg = load_ga_config_data()
    exps = read_log(d / "sim").experiences
    lang = KIND.language
    held = held_out_sets(exps, KIND.skills, cfg["held_out"], cfg["seed"])
    print(f"\n## learned conditions vs Minigrid's rules ({_world().env}, {experiences} random "
          f"skill experiences, seed {seed}; simulate {t_sim:.1f} s, learn-conditions "
          f"{t_learn:.1f} s)\n")
    print("| condition | learned (held-out acc, undetermined) | Minigrid's rule (same held-out data) |")
    print("|---|---|---|")
    for skill in KIND.skills:
        for k in KINDS:
            name = f"{skill}.{k}"
            c = conds.conditions[name]
            learned = "; ".join(c.rule_list.lines())
            ho = c.held_out
            acc = "-" if ho.accuracy is None else f"{100 * ho.accuracy:.1f}%"
            truth = ""
            if name in TRUE_RULES:
                rl = RuleList.from_dict(TRUE_RULES[name], lang.space)
                snaps, outcomes = held[name]
                pred = rl.predict(lang.featurize(snaps)) if snaps else np.array([])
                ok = np.asarray([p == o for p, o in zip(pred, outcomes, strict=True)])
                definite = pred != UNDETERMINED if len(pred) else np.array([], bool)
                tacc = 100 * ok[definite].mean() if definite.any() else float("nan")
                truth = "; ".join(rl.lines()) + f" ({tacc:.1f}%)"
            if name in TRUE_NOTES:
                truth = (truth + " " if truth else "") + f"[{TRUE_NOTES[name]}]"
            print(f"| {name} | `{learned}` ({acc}, {100 * ho.undetermined:.1f}% u) | {truth} |")
    return path


def load_ga_config_data() -> dict:
    import yaml

    return yaml.safe_load(GA.read_text())


def held_out_sets(exps: list, skills: tuple[str, ...], share: float, seed: int) -> dict:
    """The held-out (snapshots, outcomes) of each condition, split as learn-conditions does
    (afford.conditions.learn: one generator seeded with the GA seed, a permutation per skill in
    skill order, the first round(share * n) held out)."""
    rng = np.random.default_rng(seed)
    out = {}
    for skill in skills:
        es = [e for e in exps if e.action == skill]
        perm = rng.permutation(len(es))
        test = np.sort(perm[:int(round(share * len(es))) if len(es) >= 2 else 0])
        out[f"{skill}.pre"] = ([es[i].src for i in test], [es[i].outcome for i in test])
        out[f"{skill}.ind"] = ([es[i].dest for i in test], [es[i].outcome for i in test])
    return out


# ---------------------------------------------------------------------------------------------
# learn
# ---------------------------------------------------------------------------------------------
class _Greedy:
    def __init__(self, agent) -> None:
        self.agent = agent

    def act(self, snapshot) -> str:
        state, _ = self.agent.label(snapshot)
        return self.agent.greedy_action(state)


def success_rate(world, task, agent, episodes: int) -> tuple[float, float]:
    """Share of evaluation layouts the greedy policy solves, and its mean undiscounted return
    (the DoorKey task pays Minigrid's own reward, so this is Minigrid's mean episode reward)."""
    from afford.episode import run_episode
    from afford.seeds import episode_rng

    wins, ret = 0, 0.0
    for i in range(episodes):
        end = run_episode(world, task, _Greedy(agent), episode_rng(task.evaluation.seed, i),
                          index=i)
        wins += end.ret > 0
        ret += end.ret
    return wins / episodes, ret / episodes


def train_acquired(conditions: Path, seed: int, experiences: int, every: int,
                   episodes: int) -> list[dict]:
    """One acquired run; success rate at every ``every`` experiences (curve rows)."""
    import afford.train_policy as tp
    from afford.evaluate import Evaluator
    from afford.logs import read_log
    from afford.tasks import load_task
    from afford.worlds import kind_of

    cfg = _world()
    kind = kind_of(cfg)
    task = load_task(TASK, kind)
    task.evaluation.every = every
    task.evaluation.episodes = 2  # afford's own evaluation: not used here, kept cheap
    points: list[tuple[float, float]] = []
    eval_world = kind.make(cfg)

    class Success(Evaluator):
        def evaluate(self, agent):  # noqa: ANN001, ANN202 - the bench's hook
            points.append(success_rate(eval_world, task, agent, episodes))
            return super().evaluate(agent)

    original = tp.Evaluator
    tp.Evaluator = Success
    try:
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            res = tp.run_train_policy(cfg, task, Path(d) / "run", conditions=conditions,
                                      experiences=experiences, seed=seed, progress=False)
            secs = time.perf_counter() - t0
            steps = np.cumsum([e.t_end - e.t_start for e in read_log(Path(d) / "run").experiences])
    finally:
        tp.Evaluator = original
    ns = [p.experiences for p in res.curve]
    rows = []
    for n, (succ, ret) in zip(ns, points, strict=True):
        rows.append({"method": "acquired", "seed": seed, "executions": n,
                     "primitive_steps": int(steps[n - 1]) if n else 0, "success": succ,
                     "minigrid_reward": ret, "states": None, "seconds": secs})
    rows[-1]["states"] = res.curve[-1].states_visited
    return rows


def layout_seeds(eval_seed: int, episodes: int) -> list[int]:
    """The ``env.reset`` seeds of a task's first ``episodes`` fixed evaluation layouts: the seed
    afford's evaluator gives episode i (``world.reset(episode_rng(eval_seed, i))``, which draws
    ``env_seed`` from it). Baselines that step the bare env reset with these."""
    from afford.seeds import episode_rng
    from afford.worlds.minigrid.world import env_seed

    return [env_seed(episode_rng(eval_seed, i)) for i in range(episodes)]


def _obs_key(obs: dict) -> bytes:
    return bytes([int(obs["direction"])]) + np.asarray(obs["image"], dtype=np.uint8).tobytes()


def q_learning(seed: int, checkpoints: list[int], episodes: int, eval_seed: int,
               alpha: float = 0.5, gamma: float = 0.99, epsilon: float = 0.1,
               make_env: Callable[[], Any] | None = None) -> list[dict]:
    """Tabular Q-learning over primitive actions and the symbolic observation (module doc).
    ``make_env``: the env to learn on (default: the DoorKey world config's, Minigrid's reward);
    bench/ppo.py passes the Fetch task's (a ball pays)."""
    from afford.seeds import episode_rng
    from afford.worlds.minigrid.config import import_minigrid
    from afford.worlds.minigrid.world import env_seed

    if make_env is None:
        cfg = _world()
        make = import_minigrid()

        def make_env() -> Any:
            return make(cfg.env, dict(cfg.options))

    env, eval_env = make_env(), make_env()
    n_actions = 6
    Q: dict[bytes, np.ndarray] = defaultdict(lambda: np.zeros(n_actions))
    rng = np.random.default_rng(seed)
    layouts = layout_seeds(eval_seed, episodes)

    def greedy(q: np.ndarray, r: np.random.Generator) -> int:
        best = np.flatnonzero(q == q.max())
        return int(best[0] if len(best) == 1 else best[r.integers(len(best))])

    def evaluate() -> tuple[float, float]:
        r = np.random.default_rng(12345)
        wins, ret = 0, 0.0
        for layout in layouts:
            obs, _ = eval_env.reset(seed=layout)
            done = False
            while not done:
                s = _obs_key(obs)
                a = greedy(Q[s], r) if s in Q else int(r.integers(n_actions))
                obs, rew, term, trunc, _ = eval_env.step(a)
                done = term or trunc
                if rew > 0:
                    wins += 1
                    ret += rew
        return wins / episodes, ret / episodes

    rows = []
    todo = sorted(set(checkpoints))
    steps, episode = 0, 0
    t0 = time.perf_counter()
    if todo and todo[0] == 0:
        succ, ret = evaluate()
        rows.append({"method": "q-learning", "seed": seed, "executions": 0,
                     "primitive_steps": 0, "success": succ, "minigrid_reward": ret,
                     "states": 0, "seconds": 0.0})
        todo.pop(0)
    while todo:
        obs, _ = env.reset(seed=env_seed(episode_rng(seed, episode)))
        episode += 1
        s = _obs_key(obs)
        done = False
        while not done and todo:
            q = Q[s]
            a = int(rng.integers(n_actions)) if rng.random() < epsilon else greedy(q, rng)
            obs, rew, term, trunc, _ = env.step(a)
            s2 = _obs_key(obs)
            target = rew if term else rew + gamma * Q[s2].max()
            q[a] += alpha * (target - q[a])
            s, steps, done = s2, steps + 1, term or trunc
            if steps == todo[0]:
                succ, ret = evaluate()
                rows.append({"method": "q-learning", "seed": seed, "executions": steps,
                             "primitive_steps": steps, "success": succ,
                             "minigrid_reward": ret, "states": len(Q),
                             "seconds": time.perf_counter() - t0})
                todo.pop(0)
    return rows


def bench_learn(conditions: Path | None, seeds: list[int], experiences: int, every: int,
                episodes: int, q_scale: list[int], out: Path | None, q_every: int = 1) -> None:
    from afford.tasks import load_task
    from afford.worlds.minigrid import KIND

    if conditions is None:
        conditions, _, _ = make_conditions(Path(tempfile.mkdtemp(prefix="bench-minigrid-")),
                                           10000, 0)
    task = load_task(TASK, KIND)
    rows: list[dict] = []
    for s in seeds:
        acq = train_acquired(conditions, s, experiences, every, episodes)
        rows += acq
        budget = [r["primitive_steps"] for r in acq][::q_every]
        if budget[-1] != acq[-1]["primitive_steps"]:
            budget.append(acq[-1]["primitive_steps"])
        extra = [budget[-1] * k for k in q_scale]
        rows += q_learning(s, budget + extra, episodes, task.evaluation.seed)
        last = acq[-1]
        print(f"seed {s}: acquired {last['success']:.0%} after {last['executions']} executions "
              f"= {last['primitive_steps']} primitive steps ({last['seconds']:.0f} s)",
              file=sys.stderr, flush=True)
    if out is not None:
        with out.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    print(f"\n## task learning: {TASK.name} ({_world().env}), success rate of the greedy policy "
          f"on {episodes} fixed evaluation layouts, seeds {seeds}\n")
    print("| method | skill executions | primitive steps (mean) | success rate: mean | min | max "
          "| Minigrid reward per episode | states |")
    print("|---|---|---|---|---|---|---|---|")
    acq = [r for r in rows if r["method"] == "acquired"]
    for n in sorted({r["executions"] for r in acq}):
        g = [r for r in acq if r["executions"] == n]
        _row("acquired", str(n), g)
    q = [r for r in rows if r["method"] == "q-learning"]
    per_seed = defaultdict(list)
    for r in q:
        per_seed[r["seed"]].append(r)
    k = max(len(v) for v in per_seed.values())
    for i in range(k):
        g = [v[i] for v in per_seed.values() if i < len(v)]
        label = "same budget" if i < k - len(q_scale) else f"{q_scale[i - k]}x budget"
        _row("q-learning", label, g)


def _row(method: str, label: str, g: list[dict]) -> None:
    succ = [r["success"] for r in g]
    states = [r["states"] for r in g if r["states"] is not None]
    st = f"{np.mean(states):.0f}" if states else ""
    print(f"| {method} | {label} | {np.mean([r['primitive_steps'] for r in g]):.0f} | "
          f"{np.mean(succ):.0%} | {min(succ):.0%} | {max(succ):.0%} | "
          f"{np.mean([r['minigrid_reward'] for r in g]):.3f} | {st} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", nargs="?", default="all", choices=("cost", "conditions", "learn", "all"))
    ap.add_argument("--quick", action="store_true", help="small sizes (a smoke run)")
    ap.add_argument("--experiences", type=int, default=10000, help="exploration log size")
    ap.add_argument("--seed", type=int, default=0, help="exploration seed")
    ap.add_argument("--conditions", type=Path, default=None, help="reuse a conditions.yaml")
    ap.add_argument("--seeds", default="0,1,2,3,4", help="task learning seeds")
    ap.add_argument("--task-experiences", type=int, default=1000)
    ap.add_argument("--every", type=int, default=100, help="checkpoint every N executions")
    ap.add_argument("--episodes", type=int, default=100, help="evaluation layouts")
    ap.add_argument("--q-scale", default="10,100", help="extra Q-learning budgets (x acquired)")
    ap.add_argument("--q-every", type=int, default=1,
                    help="evaluate Q-learning at every k-th acquired checkpoint (and the last); "
                         "each evaluation runs the evaluation layouts to max_steps")
    ap.add_argument("--csv", type=Path, default=None, help="write the learning curves here")
    ap.add_argument("--env", default=None,
                    help="another Minigrid env id for cost / conditions (default: the world's)")
    a = ap.parse_args()
    if a.env:
        ENV_OVERRIDE.append(a.env)
    try:
        import minigrid  # noqa: F401
    except ImportError:
        raise SystemExit("needs the optional extra: pip install 'afford[minigrid]'") from None
    if a.quick:
        a.experiences, a.task_experiences, a.every, a.episodes = 600, 200, 100, 20
        a.seeds, a.q_scale = "0", "2"
    seeds = [int(s) for s in a.seeds.split(",") if s]
    q_scale = [int(s) for s in a.q_scale.split(",") if s]
    if a.what in ("cost", "all"):
        bench_cost(2000 if a.quick else 10_000)
    cond = a.conditions
    if a.what in ("conditions", "all"):
        cond = bench_conditions(a.experiences, a.seed) if cond is None else cond
    if a.what in ("learn", "all"):
        bench_learn(cond, seeds, a.task_experiences, a.every, a.episodes, q_scale, a.csv,
                    a.q_every)


if __name__ == "__main__":
    main()
