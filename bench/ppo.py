"""Stable-Baselines3 PPO on afford's Minigrid tasks (issue 21 item 4; a baseline, bench only).

Needs ``pip install 'afford[minigrid,baselines]'`` (the ``baselines`` extra: stable-baselines3
and torch; afford itself never imports them).

Run: python bench/ppo.py [--task doorkey|fetch] [--budget N] [--every N] [--seeds 0,1]
                         [--episodes N] [--csv out.csv] [--acquired 'runs/x/**/learning_curve.csv']
                         [--q-csv bench-minigrid-learn.csv]

PPO learns on the world config's env id (configs/world/minigrid-doorkey.yaml:
MiniGrid-DoorKey-8x8-v0; minigrid-fetch.yaml: MiniGrid-Fetch-8x8-N3-v0; the config's
``options`` passed to ``gymnasium.make``) over Minigrid's primitive actions, with the reward of
the afford task file (configs/tasks/minigrid-doorkey.yaml: Minigrid's own reward, times the
rule's 1.0; minigrid-fetch.yaml: +1 for picking up a ball, 0 for a key). Minigrid's own Fetch
reward pays only for the object its mission string names; afford's task pays for any ball, so
PPO is trained and scored on the task's rule (:class:`TaskReward`). Episodes end where
Minigrid ends them (the goal, any pickup in Fetch, ``max_steps``).

Observation and hyperparameters: rl-baselines3-zoo's ``hyperparams/ppo.yml`` entry for
MiniGrid-DoorKey-5x5-v0 (itself following lcswillems/rl-starter-files), the only MiniGrid PPO
setting it ships: ``minigrid.wrappers.FlatObsWrapper`` (the 7x7x3 view plus the one-hot mission
string) and an ``MlpPolicy`` (two 64-unit tanh layers, SB3's default), ``VecNormalize``
(observations and rewards), 8 envs, n_steps 128, batch 64, 10 epochs, gamma 0.99, GAE 0.95,
learning rate 2.5e-4, clip 0.2, entropy 0. Torch runs on one CPU thread.

Evaluation (:func:`evaluate`): every ``--every`` primitive steps (and at 0) the deterministic
policy plays the task's fixed evaluation layouts, the env reset with the seeds afford's own
evaluator gives them (``bench/minigrid.py``'s ``layout_seeds``: episode i of the task's
evaluation seed), the first ``--episodes`` of them (default: the task's ``evaluation.episodes``,
30, the layouts behind ``learning_curve.csv``'s ``eval_success``), each to Minigrid's
``max_steps``. Success = the episode's task return > 0 (DoorKey: the goal reached; Fetch: a
ball picked), as ``eval_success`` counts it.

The table: primitive steps at the first checkpoint with success >= 90%, per seed, for PPO, and
for the acquired learner from existing runs' ``learning_curve.csv`` (``primitive_steps`` and
``eval_success`` columns; ``--acquired``, a glob), and for tabular Q-learning, either run here
on the task's reward (``--q``: bench/minigrid.py's ``q_learning``, same seeds, budget,
checkpoints and layouts) or read from a ``bench/minigrid.py learn --csv`` file (``--q-csv``).
"""

from __future__ import annotations

import argparse
import csv
import glob
import importlib.util
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

# bench/minigrid.py sits next to this file: keep the folder off the path so that `import
# minigrid` finds the package
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
TASKS: dict[str, tuple[Path, Path]] = {
    "doorkey": (ROOT / "configs" / "world" / "minigrid-doorkey.yaml",
                ROOT / "configs" / "tasks" / "minigrid-doorkey.yaml"),
    "fetch": (ROOT / "configs" / "world" / "minigrid-fetch.yaml",
              ROOT / "configs" / "tasks" / "minigrid-fetch.yaml"),
}
TARGET = 0.9
BASELINES_HINT = "needs the optional extra: pip install 'afford[minigrid,baselines]'"

#: rl-baselines3-zoo hyperparams/ppo.yml, MiniGrid-DoorKey-5x5-v0 (module doc)
PPO_KWARGS: dict[str, Any] = {"n_steps": 128, "batch_size": 64, "n_epochs": 10, "gamma": 0.99,
                              "gae_lambda": 0.95, "learning_rate": 2.5e-4, "clip_range": 0.2,
                              "ent_coef": 0.0}
N_ENVS = 8


def bench_minigrid() -> ModuleType:
    """bench/minigrid.py as a module (not importable by name: it would shadow ``minigrid``)."""
    name = "afford_bench_minigrid"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, ROOT / "bench" / "minigrid.py")
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
    return sys.modules[name]


def load(task_name: str) -> tuple[Any, Any]:
    """(world config, task config) of a shipped Minigrid task."""
    from afford.tasks import load_task
    from afford.worlds import kind_of, load_world_config

    world_path, task_path = TASKS[task_name]
    cfg = load_world_config(world_path)
    return cfg, load_task(task_path, kind_of(cfg))


class TaskReward(gymnasium.Wrapper):
    """Minigrid's reward replaced by an afford task's reward rules (first match wins, no match
    pays 0), for the two rule kinds the Minigrid tasks use: ``world`` (Minigrid's reward times
    the rule's) and ``picked`` (the gripper went from empty to an object that passes the rule's
    filters on type / colour). Minigrid's episode ends are kept."""

    def __init__(self, env: gymnasium.Env, task: Any) -> None:
        super().__init__(env)
        self.rules: list[tuple[str, dict[str, Any], float]] = []
        for i, r in enumerate(task.rewards):
            tests = dict(r.model_extra or {})
            if r.event not in ("world", "picked") or (r.event == "world" and tests) \
                    or set(tests) - {"type", "color"}:
                raise ValueError(f"rewards[{i}]: bench/ppo.py supports 'world' (no filter) and "
                                 f"'picked' (type / color filters) rules, got {r.event!r} {tests}")
            self.rules.append((r.event, tests, float(r.reward)))

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        base = self.env.unwrapped
        before = base.carrying
        obs, reward, terminated, truncated, info = self.env.step(action)
        after = base.carrying
        picked = after if before is None and after is not None else None
        out = 0.0
        for event, tests, value in self.rules:
            if event == "world" and reward != 0:
                out = float(reward) * value
                break
            if event == "picked" and picked is not None and all(
                    getattr(picked, k) == v for k, v in tests.items()):
                out = value
                break
        return obs, out, terminated, truncated, info


def make_env(cfg: Any, task: Any) -> gymnasium.Env:
    """The world config's Minigrid env, the task's reward, rl-zoo's observation wrapper."""
    from minigrid.wrappers import FlatObsWrapper

    from afford.worlds.minigrid.config import import_minigrid

    return FlatObsWrapper(TaskReward(import_minigrid()(cfg.env, dict(cfg.options)), task))


def evaluate(act: Callable[[np.ndarray], np.ndarray], cfg: Any, task: Any,
             seeds: Sequence[int]) -> tuple[float, float]:
    """(success rate, mean task return) of ``act`` (a batch of observations -> actions) on the
    layouts that ``env.reset(seed=s)`` gives for each s of ``seeds``, all played in lock step,
    each to Minigrid's own end (the goal, a Fetch pickup, ``max_steps``)."""
    envs = [make_env(cfg, task) for _ in seeds]
    obs = np.stack([e.reset(seed=int(s))[0] for e, s in zip(envs, seeds, strict=True)])
    ret = np.zeros(len(envs))
    live = np.ones(len(envs), bool)
    while live.any():
        idx = np.flatnonzero(live)
        actions = act(obs[idx])
        for i, a in zip(idx, actions, strict=True):
            o, r, term, trunc, _ = envs[i].step(int(a))
            obs[i] = o
            ret[i] += r
            live[i] = not (term or trunc)
    for e in envs:
        e.close()
    return float(np.mean(ret > 0)), float(np.mean(ret))


def train_ppo(task_name: str, seed: int, budget: int, every: int, episodes: int | None = None,
              n_envs: int = N_ENVS, log: Callable[[str], None] | None = None) -> list[dict]:
    """One PPO run of ``budget`` primitive steps (summed over the ``n_envs`` training envs);
    curve rows at 0, at the first update at or past each multiple of ``every`` steps (the
    policy after learning from that many steps; PPO updates every n_steps * n_envs = 1024
    steps) and at the end."""
    try:
        import torch
        from stable_baselines3 import PPO
        from stable_baselines3.common.callbacks import BaseCallback
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
    except ImportError:
        raise SystemExit(BASELINES_HINT) from None

    torch.set_num_threads(1)
    cfg, task = load(task_name)
    seeds = bench_minigrid().layout_seeds(task.evaluation.seed, episodes or task.evaluation.episodes)
    venv = VecNormalize(DummyVecEnv([lambda: make_env(cfg, task)] * n_envs), gamma=0.99)
    model = PPO("MlpPolicy", venv, seed=seed, device="cpu", verbose=0, **PPO_KWARGS)
    rows: list[dict] = []
    t0 = time.perf_counter()
    t_eval = 0.0

    def act(obs: np.ndarray) -> np.ndarray:
        return model.predict(venv.normalize_obs(obs), deterministic=True)[0]

    def checkpoint(steps: int) -> None:
        nonlocal t_eval
        t1 = time.perf_counter()
        succ, ret = evaluate(act, cfg, task, seeds)
        t_eval += time.perf_counter() - t1
        rows.append({"method": "ppo", "task": task_name, "env": cfg.env, "seed": seed,
                     "primitive_steps": steps, "success": succ, "task_return": ret,
                     "seconds": round(time.perf_counter() - t0, 1),
                     "train_steps_per_s": round(steps / max(time.perf_counter() - t0 - t_eval,
                                                            1e-9), 1)})
        if log:
            log(f"{task_name} seed {seed}: {steps} steps, success {succ:.0%}, "
                f"return {ret:.3f}, {rows[-1]['seconds']} s")

    class Every(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.next = every

        def _on_rollout_start(self) -> None:  # after each update: the policy learned so far
            if self.num_timesteps >= self.next:
                checkpoint(self.num_timesteps)
                self.next += every * ((self.num_timesteps - self.next) // every + 1)

        def _on_step(self) -> bool:
            return True

    checkpoint(0)
    model.learn(total_timesteps=budget, callback=Every())
    if rows[-1]["primitive_steps"] != model.num_timesteps:
        checkpoint(model.num_timesteps)
    venv.close()
    return rows


def train_q(task_name: str, seed: int, budget: int, every: int,
            episodes: int | None = None) -> list[dict]:
    """bench/minigrid.py's tabular Q-learning on the task's reward (:class:`TaskReward`), scored
    on the same layouts at 0, every ``every`` primitive steps and at ``budget``."""
    from afford.worlds.minigrid.config import import_minigrid

    cfg, task = load(task_name)
    make = import_minigrid()
    n = episodes or task.evaluation.episodes
    checkpoints = list(range(0, budget + 1, every))
    if checkpoints[-1] != budget:
        checkpoints.append(budget)
    t0 = time.perf_counter()
    rows = bench_minigrid().q_learning(
        seed, checkpoints, n, task.evaluation.seed,
        make_env=lambda: TaskReward(make(cfg.env, dict(cfg.options)), task))
    wall = time.perf_counter() - t0
    return [{"method": "q-learning", "task": task_name, "env": cfg.env, "seed": seed,
             "primitive_steps": r["primitive_steps"], "success": r["success"],
             "task_return": r["minigrid_reward"], "seconds": round(wall, 1),
             "train_steps_per_s": ""} for r in rows]


def first_reach(curve: Sequence[tuple[int, float]], target: float = TARGET) -> int | None:
    """Primitive steps at the first (steps, success) point with success >= target."""
    for steps, succ in curve:
        if succ >= target:
            return int(steps)
    return None


def acquired_curves(pattern: str) -> dict[str, list[tuple[int, float]]]:
    """(primitive_steps, eval_success) per learning_curve.csv matching a glob."""
    out = {}
    for path in sorted(glob.glob(pattern, recursive=True)):
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
        if not rows or "primitive_steps" not in rows[0] or "eval_success" not in rows[0]:
            raise SystemExit(f"{path}: expected a learning_curve.csv with primitive_steps and "
                             f"eval_success columns")
        out[path] = [(int(r["primitive_steps"]), float(r["eval_success"])) for r in rows]
    if not out:
        raise SystemExit(f"--acquired: no file matches {pattern!r}")
    return out


def q_curves(path: Path) -> dict[str, list[tuple[int, float]]]:
    """(primitive_steps, success) per seed of the q-learning rows of a bench/minigrid.py csv."""
    out: dict[str, list[tuple[int, float]]] = {}
    with path.open(newline="") as f:
        for r in csv.DictReader(f):
            if r.get("method") == "q-learning":
                out.setdefault(f"seed {r['seed']}", []).append(
                    (int(r["primitive_steps"]), float(r["success"])))
    if not out:
        raise SystemExit(f"{path}: expected q-learning rows (bench/minigrid.py learn --csv)")
    return out


def _cell(curves: dict[str, list[tuple[int, float]]]) -> str:
    reached = [first_reach(c) for c in curves.values()]
    got = sorted(r for r in reached if r is not None)
    budget = max(c[-1][0] for c in curves.values())
    best = max(max(s for _, s in c) for c in curves.values())
    head = (f"{len(got)}/{len(reached)} runs; median {int(np.median(got))} "
            f"(per run: {', '.join('-' if r is None else str(r) for r in reached)})"
            if got else f"not reached within {budget} steps ({len(reached)} runs; best "
                        f"{best:.0%})")
    return head


def read_rows(path: Path) -> list[dict]:
    """Curve rows of an earlier ``--csv``."""
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    need = {"method", "task", "seed", "primitive_steps", "success"}
    if not rows or need - set(rows[0]):
        raise SystemExit(f"{path}: expected a bench/ppo.py --csv file with columns {sorted(need)}")
    for r in rows:
        r["seed"], r["primitive_steps"] = int(r["seed"]), int(r["primitive_steps"])
        r["success"] = float(r["success"])
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", choices=sorted(TASKS), default="doorkey")
    ap.add_argument("--run", default="ppo",
                    help="methods to train here, comma-separated: ppo, q (tabular Q-learning, "
                         "bench/minigrid.py's, on the task's reward, same seeds, budget, "
                         "checkpoints and layouts); '' = none (a table from --from-csv)")
    ap.add_argument("--budget", type=int, default=200_000, help="primitive steps per seed")
    ap.add_argument("--every", type=int, default=10_000, help="evaluate every N primitive steps")
    ap.add_argument("--seeds", default="0", help="seeds, comma-separated")
    ap.add_argument("--episodes", type=int, default=None,
                    help="evaluation layouts (default: the task's evaluation.episodes)")
    ap.add_argument("--csv", type=Path, default=None, help="write the curves trained here")
    ap.add_argument("--from-csv", type=Path, action="append", default=[],
                    help="also table the curves of an earlier --csv (repeatable)")
    ap.add_argument("--acquired", default=None, help="glob of acquired learning_curve.csv files")
    ap.add_argument("--q-csv", type=Path, default=None, help="bench/minigrid.py learn --csv file")
    a = ap.parse_args()
    for name, v in (("--budget", a.budget), ("--every", a.every)):
        if v < 1:
            raise SystemExit(f"{name}: expected a positive integer, got {v}")
    methods = [m.strip() for m in a.run.split(",") if m.strip()]
    if set(methods) - {"ppo", "q"}:
        raise SystemExit(f"--run: expected a comma-separated subset of ppo, q, got {a.run!r}")
    try:
        seeds = [int(s) for s in a.seeds.split(",") if s.strip()]
    except ValueError:
        raise SystemExit(f"--seeds: expected comma-separated integers, got {a.seeds!r}") from None
    try:
        import minigrid  # noqa: F401
        if "ppo" in methods:
            import stable_baselines3  # noqa: F401
    except ImportError:
        raise SystemExit(BASELINES_HINT) from None
    acq = acquired_curves(a.acquired) if a.acquired else None
    q_file = q_curves(a.q_csv) if a.q_csv else None
    old = [r for p in a.from_csv for r in read_rows(p)]
    if [r for r in old if r["task"] != a.task]:
        raise SystemExit(f"--from-csv: rows of another task than --task {a.task}")
    rows: list[dict] = []
    walls: dict[str, float] = {}
    for m in methods:
        t0 = time.perf_counter()
        for s in seeds:
            if m == "ppo":
                rows += train_ppo(a.task, s, a.budget, a.every, a.episodes,
                                  log=lambda msg: print(msg, file=sys.stderr, flush=True))
            else:
                rows += train_q(a.task, s, a.budget, a.every, a.episodes)
                print(f"q-learning seed {s}: {rows[-1]['success']:.0%} at {a.budget} steps, "
                      f"{rows[-1]['seconds']} s", file=sys.stderr, flush=True)
        walls[m] = time.perf_counter() - t0
    if a.csv is not None and rows:
        from afford.io import write_csv

        write_csv(a.csv, list(rows[0]), [list(r.values()) for r in rows])
    rows += old
    cfg, task = load(a.task)
    n_layouts = a.episodes or task.evaluation.episodes
    print(f"\n## primitive steps to {TARGET:.0%} greedy success: {task.name} ({cfg.env}), "
          f"{n_layouts} fixed evaluation layouts (evaluation seed {task.evaluation.seed})\n")
    print("| method | primitive steps to 90% success | final success (mean) |")
    print("|---|---|---|")
    table: list[tuple[str, dict[str, list[tuple[int, float]]] | None]] = []
    for method, label in (("ppo", "PPO (SB3, FlatObs + MLP)"),
                          ("q-learning", "tabular Q (bench/minigrid.py's q_learning)")):
        curves: dict[str, list[tuple[int, float]]] = {}
        for r in sorted((r for r in rows if r["method"] == method),
                        key=lambda r: (r["seed"], r["primitive_steps"])):
            curves.setdefault(f"seed {r['seed']}", []).append((r["primitive_steps"],
                                                               r["success"]))
        if curves:
            budget = max(c[-1][0] for c in curves.values())
            table.append((f"{label}, {budget} steps x {len(curves)} seeds", curves))
    table += [("acquired (learning_curve.csv)", acq), ("tabular Q (--q-csv)", q_file)]
    for label, curves in table:
        if curves:
            fin = np.mean([c[-1][1] for c in curves.values()])
            print(f"| {label} | {_cell(curves)} | {fin:.0%} |")
    for m, wall in walls.items():
        print(f"\n{m}: wall time {wall:.0f} s for {len(seeds)} seed(s)")


if __name__ == "__main__":
    main()
