"""Config validation: every user mistake is a one-line error naming file, key and expectation.

Covers the bounded YAML loader (duplicate keys, depth, size, aliases), the finite range of
every numeric key (documented in its Field description), the cross-key checks, and — with the
arena's real placement code — that worlds the crowding check accepts place every object while
the crowded worlds it rejects would drop some.
"""

from __future__ import annotations

import copy
import math
import re
import typing
from pathlib import Path
from typing import Any

import annotated_types as at
import numpy as np
import pytest
import yaml
from pydantic import BaseModel

from afford.conditions.gaconfig import GAConfig
from afford.conditions.learn import ConditionsConfig
from afford.config import MAX_BYTES, MAX_DEPTH, load_config, load_yaml, validate
from afford.errors import ConfigError
from afford.experiment import ExperimentConfig, load_experiment
from afford.tasks import TaskConfig, load_task
from afford.worlds.foraging.config import MAX_CROWDING, ForagingConfig, load_world

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"


def _write(tmp_path: Path, text: str | bytes, name: str = "w.yaml") -> Path:
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text)
    return p


def _one_line(e: pytest.ExceptionInfo[ConfigError]) -> str:
    msg = str(e.value)
    assert "\n" not in msg and "Traceback" not in msg
    return msg


# ---------------------------------------------------------------------------------------------
# The shipped configs
# ---------------------------------------------------------------------------------------------
def test_shipped_worlds_load() -> None:
    for name in ("foraging", "sparse"):
        cfg = load_world(CONFIGS / "world" / f"{name}.yaml")
        assert cfg.name == name


def test_shipped_world_mirrors_model_defaults() -> None:
    # every key of the model appears in the commented YAML file
    data = yaml.safe_load((CONFIGS / "world" / "foraging.yaml").read_text())
    model = ForagingConfig().model_dump()
    for section, keys in model.items():
        if isinstance(keys, dict):
            assert set(data[section]) == set(keys), section


def test_the_one_learner_is_the_code_default_and_tasks_only_set_their_budget() -> None:
    """configs/learner.yaml is LearningConfig's defaults, key for key (the one default of how a
    task is learned); a shipped task (not an ablation) sets nothing under ``learning`` but its
    budget."""
    from afford.config import dump_config
    from afford.policy.config import LearningConfig

    assert load_config(LearningConfig, CONFIGS / "learner.yaml") == LearningConfig()
    data = yaml.safe_load((CONFIGS / "learner.yaml").read_text())
    assert data == dump_config(LearningConfig())  # every key written out
    for p in sorted((CONFIGS / "tasks").glob("*.yaml")):
        learning = yaml.safe_load(p.read_text()).get("learning") or {}
        assert set(learning) <= {"experiences"}, (p.name, sorted(learning))


def test_every_key_commented() -> None:
    for p in CONFIGS.rglob("*.yaml"):
        for i, line in enumerate(p.read_text().splitlines(), 1):
            s = line.strip()
            if not s or s.startswith("#") or s.startswith("- ") and "#" in s:
                continue
            if ":" in s and not s.endswith(":") and "#" not in s:
                pytest.fail(f"{p.name}:{i} key without a comment: {s}")


def test_shipped_configs_and_defaults_are_valid() -> None:
    """The bounds keep every shipped config and every code default valid."""
    ForagingConfig(), TaskConfig(), ConditionsConfig(), GAConfig(), ExperimentConfig()
    for p in sorted((CONFIGS / "tasks").rglob("*.yaml")):  # ablations/ included
        load_task(p)
    load_config(ConditionsConfig, CONFIGS / "conditions.yaml")
    for name in ("paper.yaml", "explorer-choice.yaml"):
        load_experiment(CONFIGS / "experiments" / name)  # loads every config it names
    # the YAML loader reads the shipped files exactly as yaml.safe_load does
    for p in sorted(CONFIGS.rglob("*.yaml")):
        assert load_yaml(p) == yaml.safe_load(p.read_text()), p


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="config file not found"):
        load_world(tmp_path / "none.yaml")


# ---------------------------------------------------------------------------------------------
# One-line messages
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("camera:\n  fvo: 1.0\n", r"w\.yaml: unknown key 'camera\.fvo'$"),
        ("gripper:\n  max_size: big\n",
         r"w\.yaml: key 'gripper\.max_size': expected a number in \[1, 100000\], got 'big'$"),
        ("gripper:\n  reach: -5\n",
         r"w\.yaml: key 'gripper\.reach': expected a number in \[1, 100000\], got -5$"),
        ("physics:\n  dt: 1.0e-9\n",
         r"w\.yaml: key 'physics\.dt': expected a number in \[0\.0001, 0\.1\], got 1e-09$"),
        ("physics:\n  dt: 1e-9\n",  # PyYAML reads 1e-9 (no dot) as a string; same message
         r"key 'physics\.dt': expected a number in \[0\.0001, 0\.1\], got 1e-9$"),
        ("actions:\n  pick_duration: 1.0e+9\n",
         r"key 'actions\.pick_duration': expected a number in \[0\.01, 60\], got 1000000000\.0$"),
        ("arena:\n  width: .inf\n", r"key 'arena\.width': expected a number in \[100, 100000\], got inf$"),
        ("arena:\n  width: 1.0e+300\n", r"key 'arena\.width': expected a number in .*got 1e\+300$"),
        ("camera:\n  range: .nan\n", r"key 'camera\.range': expected a number in .*got nan$"),
        ("camera:\n  fov: 0\n", r"key 'camera\.fov': expected a number in \[0\.01, 6\.2832\], got 0$"),
        ("objects:\n  count: 2.5\n", r"key 'objects\.count': expected an integer in \[0, 200\], got 2\.5$"),
        ("objects:\n  count: true\n", r"key 'objects\.count': expected an integer in \[0, 200\], got true$"),
        ("objects:\n  count: [1]\n", r"key 'objects\.count': expected an integer in \[0, 200\], got a list$"),
        ("objects:\n  count: null\n", r"key 'objects\.count': expected an integer in \[0, 200\], got null$"),
        ("physics: 5\n", r"key 'physics': expected a mapping of keys, got 5$"),
        ("episode:\n  start_holding_prob: 0.5\n", r"key 'episode': episode rules are the task's"),
        ("objects:\n  colors: [red, mauve]\n", r"key 'objects\.colors': expected one of .*got 'mauve'$"),
        ("objects:\n  size_min: 300\n  size_max: 200\n",
         r"key 'objects\.size_max': size_max must be >= size_min \(300\), got 200$"),
        ("physics:\n  dt: 0.05\n  control_rate: 40\n",
         r"key 'physics\.control_rate': .*at least one physics step per control tick"),
        ("- just\n- a list\n", r"expected a mapping of keys at the top level, got list"),
        ("camera: [unclosed\n", r"w\.yaml: not valid YAML at line"),
    ],
)
def test_config_errors(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match) as ei:
        load_world(_write(tmp_path, text))
    assert _one_line(ei).startswith(str(tmp_path / "w.yaml"))


# ---------------------------------------------------------------------------------------------
# The YAML loader: safe_load semantics, bounded
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("physics:\n  dt: 0.02\n  control_rate: 10\n  dt: 0.03\n",
         r"w\.yaml: duplicate key 'dt' at line 4 \(first given at line 2\)$"),
        ("name: a\nname: b\n", r"duplicate key 'name' at line 2 \(first given at line 1\)$"),
        ("objects: {count: 3, count: 4}\n", r"duplicate key 'count' at line 1"),
        ("x: " + "[" * 60 + "]" * 60 + "\n", rf"w\.yaml: nested deeper than {MAX_DEPTH} levels at line 1$"),
        ("".join("  " * i + f"k{i}:\n" for i in range(60)),
         rf"nested deeper than {MAX_DEPTH} levels at line"),
        ("x: " + "[" * 100_000 + "]" * 100_000 + "\n", r"nested deeper than"),
        ("a: &a [*a]\n", r"w\.yaml: an alias refers to the node that contains it"),
        ("a: &a [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]\n"
         + "".join(f"{c}: &{c} [{', '.join([f'*{p}'] * 10)}]\n"
                   for p, c in zip("abcdefg", "bcdefgh", strict=True)),
         r"expands to more than 1000000 values through aliases"),
        ("x: !!python/object/apply:os.system ['true']\n", r"not valid YAML at line 1: could not "
                                                           r"determine a constructor"),
        ("\x00\x01\x02", r"w\.yaml: not valid YAML: unacceptable character #x0000"),
    ],
)
def test_yaml_limits(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match) as ei:
        load_world(_write(tmp_path, text))
    _one_line(ei)


def test_binary_and_large_files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(ConfigError, match=r"w\.yaml: not a text \(UTF-8\) YAML file$"):
        load_world(_write(tmp_path, bytes(rng.integers(128, 256, 500, dtype=np.uint8))))
    assert MAX_BYTES == 1 << 20
    with pytest.raises(ConfigError, match=r"w\.yaml: larger than 1 MiB; expected a config file "
                                          r"of at most 1048576 bytes$"):
        load_world(_write(tmp_path, "#" * MAX_BYTES + "\n"))
    monkeypatch.setattr("afford.config.MAX_BYTES", 20)  # the boundary, on a small file
    assert load_yaml(_write(tmp_path, "name: x  # 20 bytes\n")) == {"name": "x"}
    with pytest.raises(ConfigError, match="larger than"):
        load_yaml(_write(tmp_path, "name: x  # 21 bytes!\n"))


def test_merge_keys_and_legal_repeats_still_load(tmp_path: Path) -> None:
    text = ("base: &b {width: 2000.0, height: 2500.0}\n"
            "arena:\n  <<: *b\n  width: 2200.0\n"  # an explicit key overrides a merged one
            "objects: {colors: [red, red, blue]}\n")  # a repeated value is not a repeated key
    data = load_yaml(_write(tmp_path, text))
    assert data["arena"] == {"width": 2200.0, "height": 2500.0}
    assert data == yaml.safe_load(text)


# ---------------------------------------------------------------------------------------------
# Every numeric key: a finite, documented range; no NaN / inf / bool
# ---------------------------------------------------------------------------------------------
def _numeric_fields(model: type[BaseModel], prefix: str = "") -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    for name, f in model.model_fields.items():
        typ = f.annotation
        args = [a for a in typing.get_args(typ) if a is not type(None)]
        if typing.get_origin(typ) is list and args:
            typ = args[0]
        elif args and len(args) == 1:
            typ = args[0]
        if isinstance(typ, type) and issubclass(typ, BaseModel):
            out += _numeric_fields(typ, f"{prefix}{name}.")
        elif typ in (int, float):
            out.append((f"{prefix}{name}", f))
    return out


MODELS = (ForagingConfig, TaskConfig, ConditionsConfig, ExperimentConfig)
NUMERIC = [(m.__name__, key, f) for m in MODELS for key, f in _numeric_fields(m)]


@pytest.mark.parametrize(("model", "key", "field"), NUMERIC,
                         ids=[f"{m}.{k}" for m, k, _ in NUMERIC])
def test_every_numeric_key_has_a_finite_documented_range(model: str, key: str, field: Any) -> None:
    lows = [m for m in field.metadata if isinstance(m, at.Ge | at.Gt)]
    highs = [m for m in field.metadata if isinstance(m, at.Le | at.Lt)]
    assert lows and highs, f"{model}.{key}: no lower or upper bound"
    hi = highs[0].le if isinstance(highs[0], at.Le) else highs[0].lt
    assert math.isfinite(hi)
    if field.annotation is float:
        assert any(getattr(m, "allow_inf_nan", True) is False for m in field.metadata), \
            f"{model}.{key}: allow_inf_nan=False missing"
    assert re.search(r"[\[(][^\])]*,[^\])]*[\])]", field.description or ""), \
        f"{model}.{key}: the range is not documented in its description"


def _numeric_leaves(data: Any, prefix: str = "") -> list[str]:
    out: list[str] = []
    items = data.items() if isinstance(data, dict) else enumerate(data) \
        if isinstance(data, list) else []
    for k, v in items:
        key = f"{prefix}{k}"
        if isinstance(v, dict | list):
            out += _numeric_leaves(v, key + ".")
        elif isinstance(v, int | float):  # booleans too
            out.append(key)
    return out


def _set(data: Any, key: str, value: Any) -> None:
    *parents, last = key.split(".")
    for p in parents:
        data = data[int(p)] if isinstance(data, list) else data[p]
    data[int(last) if isinstance(data, list) else last] = value


SHIPPED = {"world/foraging.yaml": ForagingConfig, "world/sparse.yaml": ForagingConfig,
           "tasks/forage.yaml": TaskConfig, "tasks/explore.yaml": TaskConfig,
           "tasks/forage-red.yaml": TaskConfig, "conditions.yaml": ConditionsConfig,
           "experiments/paper.yaml": ExperimentConfig}


@pytest.mark.parametrize("rel", SHIPPED)
def test_nan_inf_huge_and_wrong_types_are_rejected_everywhere(rel: str) -> None:
    """Every number of every shipped config, replaced by nan, inf, -inf, 1e300, a string or a
    list, fails validation with a one-line message naming that key."""
    shipped = yaml.safe_load((CONFIGS / rel).read_text())
    keys = _numeric_leaves(shipped)
    assert keys
    for key in keys:
        for bad in (math.nan, math.inf, -math.inf, 1e300, "abc", [1, 2]):
            d = copy.deepcopy(shipped)
            _set(d, key, bad)
            with pytest.raises(ConfigError) as ei:
                validate(SHIPPED[rel], d, rel)
            msg = _one_line(ei)
            assert msg.startswith(f"{rel}: key '{key}'"), (key, bad, msg)


# ---------------------------------------------------------------------------------------------
# Cross-key checks
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("actions:\n  goto_stop_distance: 600\n",
         r"key 'actions\.goto_stop_distance': expected <= gripper\.reach \(500\).*got 600$"),
        ("robot:\n  radius: 1000\narena:\n  width: 1500\n",
         r"key 'robot\.radius': the robot does not fit the 1500 x 3000 mm arena: .* = 2200 mm"),
        ("arena:\n  width: 600\n  height: 600\nobjects:\n  count: 200\n",
         r"key 'objects\.size_max': an object of size 400 mm does not fit the 600 x 600 mm arena"),
        ("objects:\n  count: 200\n", r"key 'objects\.count': 200 objects .* do not fit the "
                                     r"3000 x 3000 mm arena reliably: crowding \d\.\d+, at most"),
        ("objects:\n  count: 13\n", r"key 'objects\.count': 13 objects"),
        ("objects:\n  size_min: 500\n  size_max: 1000\n  count: 2\n", r"key 'objects\.count'"),
    ],
)
def test_world_cross_checks(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match) as ei:
        load_world(_write(tmp_path, text))
    assert _one_line(ei).startswith(str(tmp_path / "w.yaml"))


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("ga:\n  elite: 60\n", r"key 'ga\.elite': expected < population \(60\), got 60$"),
        ("ga:\n  tournament: 61\n", r"key 'ga\.tournament': expected <= population \(60\), got 61$"),
        ("ga:\n  init_rules: 11\n", r"key 'ga\.init_rules': expected <= max_rules \(10\), got 11$"),
        ("ga:\n  population: 10\n  elite: 2\n  random_share: 0.9\n",
         r"key 'ga\.elite': elite \+ round\(random_share \* population\) must be < population"),
        ("held_out: 0.99\n", r"key 'held_out': expected a number in \[0, 0\.7\], got 0\.99$"),
        ("ga:\n  population: 1000000000000\n", r"key 'ga\.population': expected an integer in "
                                               r"\[4, 5000\], got 1000000000000$"),
        ("ga:\n  generations: 1.0e9\n", r"key 'ga\.generations': expected an integer in \[1, 10000\]"),
        ("ga:\n  rule_penalty: .inf\n", r"key 'ga\.rule_penalty': expected a number in \[0, 1\], got inf"),
    ],
)
def test_ga_and_conditions_cross_checks(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match) as ei:
        load_config(ConditionsConfig, _write(tmp_path, text, "c.yaml"))
    _one_line(ei)


def test_held_out_bound_leaves_training_data() -> None:
    """With held_out <= 0.7 every action with >= 2 experiences keeps training data (the
    held-out count is round(held_out * n), as in afford.conditions.learn)."""
    hi = ConditionsConfig.model_fields["held_out"].metadata
    bound = next(m.le for m in hi if isinstance(m, at.Le))
    for n in range(2, 2000):
        assert n - int(round(bound * n)) >= 1


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("evaluation:\n  episodes: 1000000\n",
         r"key 'evaluation\.episodes': expected an integer in \[1, 1000\], got 1000000$"),
        ("evaluation:\n  episodes: 1000\nmax_actions: 1000\n",
         r"key 'evaluation\.episodes': evaluation\.episodes \* max_actions must be <= 100000"),
        ("max_actions: 100000\n", r"key 'max_actions': expected an integer in \[1, 1000\]"),
        ("gamma: 1\n", r"key 'gamma': expected a number in \[0, 0\.999\], got 1$"),
        ("rewards:\n  - {event: picked, reward: .nan}\n",
         r"key 'rewards\.0\.reward': expected a number in \[-1000000, 1000000\], got nan$"),
        ("rewards:\n  - {event: picked, reward: -1.0e300}\n", r"key 'rewards\.0\.reward'"),
        ("terminate_when: {size_min: .nan}\n",
         r"key 'terminate_when\.size_min': expected a finite number, got nan$"),
        ("start_holding: 2\n",
         r"key 'start_holding': expected true, false or a probability in \[0, 1\], got 2$"),
        ("start_holding: abc\n", r"key 'start_holding': expected true, false or a probability"),
        ("learning:\n  bonus: .inf\n", r"key 'learning\.bonus': expected a number in \[0, 100\]"),
        ("learning:\n  split:\n    ga:\n      population: 1.0e12\n",
         r"key 'learning\.split\.ga\.population': expected an integer in \[4, 5000\]"),
        ("learning:\n  split:\n    ga:\n      max_rules: 1\n",
         r"key 'learning\.split\.ga\.init_rules': expected <= max_rules \(1\), got 3$"),
    ],
)
def test_task_bounds(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match) as ei:
        load_task(_write(tmp_path, text, "t.yaml"))
    _one_line(ei)


def test_task_values_that_stay_valid(tmp_path: Path) -> None:
    t = load_task(_write(tmp_path, "start_holding: 0\ngamma: 0\nrewards:\n"
                                   "  - {event: picked, reward: -1000000}\n", "t.yaml"))
    assert t.start_holding == 0.0 and t.gamma == 0.0 and t.rewards[0].reward == -1e6
    assert load_task(_write(tmp_path, "start_holding: true\n", "t.yaml")).start_holding is True


def test_experiment_bounds(tmp_path: Path) -> None:
    (tmp_path / "experiments").mkdir()
    base = yaml.safe_load((CONFIGS / "experiments" / "paper.yaml").read_text())
    for key, value, match in (
            ("seeds", 10**6, r"key 'seeds': expected an integer in \[1, 1000\], got 1000000$"),
            ("experiences", 1e300, r"key 'experiences': expected an integer in \[1, 100000\]"),
            ("full.exploration_experiences", 10**9, r"key 'full\.exploration_experiences'"),
            ("representations", [f"discretized:{k}" for k in range(1, 101)] + ["expert"],
             r"key 'representations'")):
        d = yaml.safe_load(yaml.safe_dump(base))
        _set(d, key, value)
        p = tmp_path / "experiments" / "e.yaml"
        p.write_text(yaml.safe_dump(d))
        with pytest.raises(ConfigError, match=match) as ei:
            load_experiment(p)
        _one_line(ei)


# ---------------------------------------------------------------------------------------------
# Object placement: measured with the arena's real placement code
# ---------------------------------------------------------------------------------------------
def _world(**sections: dict[str, Any]) -> ForagingConfig:
    d = ForagingConfig().model_dump()
    for sec, values in sections.items():
        d[sec].update(values)
    return ForagingConfig.model_validate(d)


def _dropped(cfg: ForagingConfig, layouts: int) -> int:
    """Layouts (episode seeds 0..layouts-1 of run seed 0) in which the arena skipped an object."""
    from afford.seeds import episode_rng
    from afford.worlds.foraging.arena import Arena

    world = Arena(cfg)
    n = 0
    for k in range(layouts):
        world.reset(episode_rng(0, k))
        n += len(world.objects) < cfg.objects.count
    return n


def test_shipped_worlds_place_every_object() -> None:
    for name in ("foraging", "sparse"):
        cfg = load_world(CONFIGS / "world" / f"{name}.yaml")
        assert cfg.crowding() <= MAX_CROWDING
        assert _dropped(cfg, 300) == 0, name


@pytest.mark.parametrize("sections", [
    {"objects": {"count": 10}},
    {"objects": {"count": 60, "size_min": 50.0, "size_max": 150.0, "min_gap": 50.0}},
    {"objects": {"count": 2, "size_min": 300.0, "size_max": 700.0}},
    {"arena": {"width": 1500.0, "height": 9000.0}, "objects": {"count": 10}},
    {"arena": {"width": 20000.0, "height": 20000.0}, "objects": {"count": 200}},
], ids=["fewer", "many-small", "two-large", "narrow", "large-arena"])
def test_accepted_worlds_place_every_object(sections: dict[str, Any]) -> None:
    cfg = _world(**sections)  # validates: the check accepts it
    assert cfg.crowding() <= 0.9 * MAX_CROWDING  # clear of the threshold
    assert _dropped(cfg, 100 if cfg.objects.count <= 60 else 10) == 0


@pytest.mark.parametrize(("sections", "layouts"), [
    ({"objects": {"count": 20}}, 100),
    ({"objects": {"count": 200, "size_min": 50.0, "size_max": 150.0, "min_gap": 50.0}}, 2),
    ({"objects": {"count": 4, "size_min": 500.0, "size_max": 1000.0}}, 100),
    ({"arena": {"width": 1000.0, "height": 1000.0}, "objects": {"count": 3}}, 100),
    ({"arena": {"width": 600.0, "height": 600.0}, "objects": {"count": 200}}, 3),
], ids=["crowded", "many-small", "large-objects", "small-arena", "issue-600mm"])
def test_rejected_worlds_would_drop_objects(sections: dict[str, Any], layouts: int) -> None:
    """Each world the check rejects really loses objects in the arena's random placement."""
    d = ForagingConfig().model_dump()
    for sec, values in sections.items():
        d[sec].update(values)
    with pytest.raises(ValueError, match=r"objects\.(count|size_max)"):
        ForagingConfig.model_validate(d)
    defaults = ForagingConfig()
    unchecked = ForagingConfig.model_construct(**{  # the same world, without the checks
        k: (type(getattr(defaults, k)).model_construct(**v) if isinstance(v, dict) else v)
        for k, v in d.items()})
    assert _dropped(unchecked, layouts) > 0


def test_robot_too_large_is_a_config_error_not_a_reset_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"w\.yaml: key 'robot\.radius'") as ei:
        load_world(_write(tmp_path, "robot:\n  radius: 1400\n"))
    _one_line(ei)
    ok = load_world(_write(tmp_path, "robot:\n  radius: 1000\nobjects:\n  count: 0\n"))
    assert ok.robot.radius == 1000


def test_crowding_is_deterministic_and_monotone() -> None:
    a = _world(objects={"count": 5}).crowding()
    assert a == _world(objects={"count": 5}).crowding()
    assert _world(objects={"count": 8}).crowding() > a
    assert _world(objects={"count": 5}, arena={"width": 5000.0}).crowding() < a
    assert re.match(r"^0\.\d+$", f"{ForagingConfig().crowding():.3f}")


def test_yaml_text_is_safe_dump() -> None:
    """afford.io writes YAML through libyaml's emitter when PyYAML has it; the text must be the
    pure-Python SafeDumper's, byte for byte (run folders are compared byte for byte)."""
    import yaml

    from afford.io import yaml_text

    data = {"rule": "size(x) <= 250.15 & distance(x) <= 512.174 -> success " * 3,
            "q": {f"11110011:{i}": [0.1 * i, -1e-9, 1e300, float("inf"), None] for i in range(30)},
            "unicode": "Ä → σ", "empty": [], "nested": [{"a": True, "b": "yes"}, "null", "1.0"],
            "multi": "line one\nline two\n"}
    for kw in ({"sort_keys": False}, {"sort_keys": False, "allow_unicode": True, "width": 100}):
        assert yaml_text(data, **kw) == yaml.safe_dump(data, **kw)
    for path in sorted((ROOT / "configs").rglob("*.yaml")):
        loaded = yaml.safe_load(path.read_text(encoding="utf-8"))
        assert yaml_text(loaded, sort_keys=False, width=100) == \
            yaml.safe_dump(loaded, sort_keys=False, width=100), path


def test_the_per_step_drive_is_an_ablation_of_the_paper_world() -> None:
    """The earlier drive lives on only as an ablation an experiment measures (issue 23): its
    world file is the paper's world key for key but the drive, and an experiment runs it."""
    from afford.config import dump_config
    from afford.experiment import load_experiment
    from afford.worlds import load_world_config

    paper = dump_config(load_world_config(CONFIGS / "world" / "foraging.yaml"))
    ablation = dump_config(load_world_config(CONFIGS / "world" / "ablations" /
                                             "foraging-per-step.yaml"))
    assert paper["actions"].pop("drive") == "tick"
    assert ablation["actions"].pop("drive") == "per_step"
    assert {**ablation, "name": paper["name"]} == paper
    exp = load_experiment(CONFIGS / "experiments" / "drive-per-step.yaml")
    assert exp.world.resolve() == (CONFIGS / "world" / "ablations" /
                                   "foraging-per-step.yaml").resolve()
