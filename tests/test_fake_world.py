"""A world written only in the tests (tests/fake_world.py) goes through the whole pipeline —
simulate -> learn-conditions -> train-policy -> replay — with no foraging code imported."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from afford.conditions.features import Feature, FeatureLanguage, Relation

HERE = Path(__file__).resolve().parent

PIPELINE = textwrap.dedent("""
    import json, sys
    from pathlib import Path
    sys.path.insert(0, sys.argv[1])
    out = Path(sys.argv[2])
    import fake_world
    import afford.worlds as worlds
    worlds.register(fake_world.KIND)
    from afford.conditions.gaconfig import GAConfig
    from afford.conditions.learn import ConditionsConfig
    from afford.learn_conditions import load_conditions, run_learn_conditions
    from afford.simulate import run_simulate
    from afford.tasks import load_task
    from afford.train_policy import run_train_policy

    (out / "world.yaml").write_text("kind: corridor\\ntokens: 5\\n")
    (out / "explore.yaml").write_text(
        "name: explore\\nrewards: [{event: grabbed, reward: 1.0}]\\nterminate_when: null\\n"
        "max_actions: 12\\nstart_holding: 0.2\\n")
    (out / "task.yaml").write_text(
        "name: grab-red\\nrewards: [{event: grabbed, color: red, reward: 1.0},"
        " {event: grabbed, reward: -0.5}]\\nterminate_when: {}\\nmax_actions: 8\\n"
        "evaluation: {every: 20, episodes: 10}\\nlearning: {experiences: 200}\\n")
    world = worlds.load_world_config(out / "world.yaml")
    kind = worlds.kind_of(world)
    sim = run_simulate(world, load_task(out / "explore.yaml", kind), out / "sim",
                       experiences=600, seed=1, progress=False)
    cfg = ConditionsConfig(ga=GAConfig(population=30, generations=40, patience=10))
    run_learn_conditions(cfg, [out / "sim"], out / "sim" / "conditions.yaml", console=None)
    conds = load_conditions(out / "sim" / "conditions.yaml")
    task = load_task(out / "task.yaml", kind)
    acq = run_train_policy(world, task, out / "acq", conditions=out / "sim" / "conditions.yaml",
                           seed=0, progress=False)
    naive = run_train_policy(world, task, out / "naive", representation="naive", seed=0,
                             progress=False)
    from afford.replay import run_replay
    rrd = run_replay(out / "acq", progress=False)
    print(json.dumps({
        "skills": list(sim.skills), "outcomes": {f"{a}/{o}": n for (a, o), n in sim.outcomes.items()},
        "grab_pre": conds.conditions["grab.pre"].rule_list.lines(),
        "grab_pre_acc": conds.conditions["grab.pre"].held_out.accuracy,
        "acq_states": acq.curve[-1].states_visited, "acq_return": acq.curve[-1].eval_return,
        "naive_states": naive.curve[-1].states_visited,
        "rrd": str(rrd.path), "replayed": rrd.experiences,
        "foraging": sorted(m for m in sys.modules if m.startswith("afford.worlds.foraging")),
        "pymunk": "pymunk" in sys.modules,
    }))
""")


@pytest.fixture(scope="module")
def pipeline(tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp("corridor")
    proc = subprocess.run([sys.executable, "-c", PIPELINE, str(HERE), str(out)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    res["out"] = out
    return res


def test_no_foraging_code_is_involved(pipeline: dict) -> None:
    assert pipeline["foraging"] == [] and not pipeline["pymunk"]


def test_simulate_uses_the_worlds_skills(pipeline: dict) -> None:
    assert pipeline["skills"] == ["look", "grab"]
    # grab really fails (too far / too heavy) and really succeeds
    assert pipeline["outcomes"]["grab/success"] > 0 and pipeline["outcomes"]["grab/failure"] > 0


def test_conditions_are_learned_in_the_worlds_language(pipeline: dict) -> None:
    text = " ".join(pipeline["grab_pre"])
    # grab's predictor is about what the world's language says: distance, weight, holding
    assert any(f in text for f in ("distance(x)", "weight(x)", "holding")), text
    assert pipeline["grab_pre_acc"] is not None and pipeline["grab_pre_acc"] > 0.85
    data = (pipeline["out"] / "sim" / "conditions.yaml").read_text()
    assert "world: corridor" in data and "same_color" in data


def test_train_policy_and_replay_run(pipeline: dict) -> None:
    assert pipeline["acq_states"] >= 2 and pipeline["naive_states"] >= 2
    ss = json.loads((pipeline["out"] / "acq" / "state_space.json").read_text())
    assert ss["actions"] == ["look", "grab"]
    assert Path(pipeline["rrd"]).stat().st_size > 0 and pipeline["replayed"] == 200


def test_relational_feature_is_derived() -> None:
    lang = FeatureLanguage("t", (Feature("a", "cat", categories=("r", "b")),
                                 Feature("b", "cat", categories=("r", "b"))),
                           lambda s: s, relations=(Relation("same", "a", "b"),))
    X = lang.featurize([[0.0, 0.0], [0.0, 1.0], [float("nan"), 0.0]])
    assert lang.names == ("a", "b", "same")
    np.testing.assert_array_equal(X[:, 2], [1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="categorical"):
        FeatureLanguage("t", (Feature("a", "num"), Feature("b", "cat", categories=("r",))),
                        lambda s: s, relations=(Relation("same", "a", "b"),))
