"""Determinism across processes: the same config and seed give the same conditions and policy
whatever the interpreter's string-hash seed.

The in-process tests (``test_run_is_deterministic`` and friends) cannot catch iteration over a
``set`` or ``dict`` of strings whose order depends on ``PYTHONHASHSEED``; this one runs the whole
chain (simulate -> learn conditions -> acquired train-policy with splitting) in two fresh
interpreters with different hash seeds and compares their outputs byte for byte.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

SCRIPT = r"""
import json, sys
from pathlib import Path
import numpy as np
from afford.conditions.gaconfig import GAConfig
from afford.conditions.learn import ConditionsConfig, learn_conditions
from afford.worlds.foraging.config import load_world
from afford.logs import read_log
from afford.learn_conditions import save_conditions
from afford.tasks import load_task
from afford.train_policy import run_train_policy
from afford.simulate import run_simulate
from afford.worlds.foraging import KIND

root, out = Path(sys.argv[1]), Path(sys.argv[2])
world = load_world(root / "configs" / "world" / "foraging.yaml")
run_simulate(world, load_task(root / "configs" / "tasks" / "forage-explore.yaml"), out / "sim",
             experiences=300, seed=5, progress=False)
conds = learn_conditions(read_log(out / "sim").experiences,
                         ConditionsConfig(ga=GAConfig(population=20, generations=20, patience=6)),
                         np.random.default_rng(0), KIND.skills, KIND.language, world=KIND.name)
path = save_conditions(conds, out / "conditions.yaml")
task = load_task(root / "configs" / "tasks" / "forage.yaml")
task.evaluation.episodes = 3
task.evaluation.every = 20
run_train_policy(world, task, out / "train", representation="acquired", conditions=path,
                 experiences=80, seed=3, progress=False, log_experiences=False)
"""


def _run(tmp: Path, hash_seed: str) -> dict[str, str]:
    root = Path(__file__).resolve().parent.parent
    out = tmp / f"hash{hash_seed}"
    env = dict(os.environ, PYTHONHASHSEED=hash_seed)
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(root), str(out)], env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    ss = json.loads((out / "train" / "state_space.json").read_text())
    ss.pop("timing")
    return {"conditions": (out / "conditions.yaml").read_text(),
            "curve": (out / "train" / "learning_curve.csv").read_text(),
            "policy": (out / "train" / "policy.yaml").read_text(),
            "state_space": json.dumps(ss, sort_keys=True)}


def test_same_results_under_different_hash_seeds(tmp_path: Path) -> None:
    a, b = _run(tmp_path, "1"), _run(tmp_path, "2")
    for key in a:
        assert a[key] == b[key], f"{key} differs between PYTHONHASHSEED=1 and =2"


def test_planning_order_does_not_depend_on_hash_seed(tmp_path: Path) -> None:
    """Prioritized sweeping backs up predecessors in the model's order; with a ``set`` of
    (state, action) pairs that order followed PYTHONHASHSEED and forage-circle's expert seed 2
    learned a different curve under hash seeds 1 and 2 (found by re-running the experiment)."""
    curves = []
    for h in ("1", "2"):
        out = tmp_path / f"h{h}"
        env = dict(os.environ, PYTHONHASHSEED=h)
        r = subprocess.run([sys.executable, "-m", "afford.cli", "train-policy", "--task",
                            "tasks/forage-circle", "--representation", "expert", "--seed", "2",
                            "--out", str(out)], env=env, capture_output=True, text=True,
                           timeout=600)
        assert r.returncode == 0, r.stderr[-2000:]
        curves.append((out / "learning_curve.csv").read_text())
    assert curves[0] == curves[1]
