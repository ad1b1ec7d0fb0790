"""Fuzz the config files: every damaged config is a clear error or a normal run, never a crash.

Each case is a shipped config (``configs/**/*.yaml``) with one damage: one key's value replaced
by a negative number, zero, a huge (1e300) or tiny (1e-9) number, inf, nan, a mapping (wrong
type), a string, a list, null or a list nested 200 deep; or one key given twice, an unknown key
beside one, the file cut short, or binary garbage. The value is replaced in the file's text, so
everything else (comments included) stays as shipped. Each case runs the real command line in
a subprocess with a timeout, beside the shipped config it belongs with (:func:`partner`: a
task's world, a world's exploration task):

- world configs: ``afford simulate --world BAD --task EXPLORE --experiences 5 --out OUT``
- exploration tasks: ``afford simulate --task BAD --world WORLD --experiences 5 --out OUT``
- the other tasks: ``afford train-policy --task BAD --world WORLD --representation R
  --experiences 5 --out OUT`` (R: the world's arg-less baseline, foraging ``expert``)
- conditions.yaml: ``afford learn-conditions LOG --ga BAD --out OUT/conditions.yaml``
- experiment configs: ``afford experiment BAD --out OUT``, only when loading the config
  in-process fails; a damaged experiment config that loads is planned in-process instead
  (a valid one would run the whole sweep).

Outcome classes (:func:`classify`): ``clear error`` (exit status 2, one line ``error: ...``, no
traceback); ``valid run`` (exit status 0 and the run's output written); ``accepted nonsense``
(a valid run of a damage that can never be meaningful: inf, nan, 1e300, a value of the wrong
kind, a duplicate or unknown key, garbage); ``traceback``; ``hang`` (past the timeout);
``unclear error`` (any other exit status or output).

The default test runs a seeded sample (every damage kind and every command, ~25 runs, two at a
time); ``pytest -m slow`` runs a larger sample, and ``python tests/test_config_fuzz.py [N]
[SEED]`` prints the table of N cases (all of them without N).
"""

from __future__ import annotations

import random
import subprocess
import sys
import tempfile
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml
from conftest import afford_command, cli_env

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"
SEED = 20240612
TIMEOUT = 60.0  # seconds per run; a bad config is refused in about one
CLASSES = ("clear error", "valid run", "accepted nonsense", "traceback", "hang", "unclear error")
#: Value damages: name -> YAML text replacing the value.
VALUES = {
    "negative": None,  # computed from the shipped value
    "zero": "0",
    "huge": "1.0e+300",
    "tiny": "1.0e-09",
    "inf": ".inf",
    "nan": ".nan",
    "wrong type": "{fuzz: 1}",
    "string": "fuzz-string",
    "list": "[1, 2]",
    "null": "null",
    "deeply nested": "[" * 200 + "]" * 200,
    "quoted boolean": '"false"',  # a string that reads as false: not a boolean (nor a number)
}
KEY_DAMAGES = ("duplicate key", "unknown key")
FILE_DAMAGES = ("truncated file", "binary garbage", "empty file")
#: Damages found by hand (issue 20), each a whole edited file (:func:`known_cases`).
KNOWN = "known bad"
DAMAGES = (*VALUES, *KEY_DAMAGES, *FILE_DAMAGES, KNOWN)
#: Damages that no key may accept (accepting them is nonsense), whatever the key.
NEVER_VALID = {"huge", "inf", "nan", "list", "deeply nested", *KEY_DAMAGES, "binary garbage",
               "empty file", KNOWN}
#: ... and those no numeric or boolean key may accept.
NEVER_VALID_FOR_NUMBERS = {"wrong type", "string", "quoted boolean"}


#: The representation a task's train-policy run uses, by world kind (an arg-less baseline).
BASELINE = {"foraging": "expert", "minigrid": "view"}


def _common(a: str, b: str) -> int:
    n = 0
    while n < min(len(a), len(b)) and a[n] == b[n]:
        n += 1
    return n


def partner(config: str) -> str:
    """The shipped config a damaged one runs with: a task's world, a world's exploration task
    (the one whose name shares the longest prefix; ties: the first by name)."""
    name = Path(config).stem
    if config.startswith("world/"):
        pool = sorted(p for p in (CONFIGS / "tasks").glob("*.yaml") if p.stem.endswith("explore"))
    else:
        pool = sorted((CONFIGS / "world").glob("*.yaml"))
    best = max(pool, key=lambda p: (_common(name, p.stem), p.stem == "foraging", -pool.index(p)))
    return best.relative_to(CONFIGS).as_posix()


_afford = afford_command
_env = cli_env


# ---------------------------------------------------------------------------------------------
# The cases
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Case:
    config: str  # relative to configs/, e.g. "world/foraging.yaml"
    key: str  # dotted key ("" for a whole-file damage)
    damage: str
    data: bytes  # the damaged file
    numeric: bool  # the shipped value is a number or a boolean

    @property
    def target(self) -> str:
        c = self.config
        if c.startswith("world/"):
            return "simulate --world"
        if c.startswith("tasks/") and Path(c).stem.endswith("explore"):
            return "simulate --task"
        if c.startswith("tasks/"):
            return "train-policy --task"
        if c.startswith("experiments/"):
            return "experiment"
        if c == "learner.yaml":
            return "train-policy --learner"
        return "learn-conditions --ga"

    def must_fail(self) -> bool:
        return self.damage in NEVER_VALID or (self.numeric and self.damage in
                                              NEVER_VALID_FOR_NUMBERS)


@dataclass(frozen=True)
class Leaf:
    key: str
    key_node: yaml.Node
    value: yaml.Node


def leaves(text: str) -> list[Leaf]:
    """Every scalar or list-of-scalars value of a YAML text, with its dotted key."""
    out: list[Leaf] = []

    def walk_map(node: yaml.Node, prefix: str) -> None:
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                key = f"{prefix}{k.value}"
                if isinstance(v, yaml.MappingNode) and v.value:
                    walk_map(v, key + ".")
                elif isinstance(v, yaml.SequenceNode) and v.value and not _scalar_list(v):
                    for i, item in enumerate(v.value):
                        if isinstance(item, yaml.MappingNode):
                            walk_map(item, f"{key}.{i}.")
                        else:
                            out.append(Leaf(f"{key}.{i}", k, item))
                else:
                    out.append(Leaf(key, k, v))

    walk_map(yaml.compose(text, Loader=yaml.SafeLoader), "")
    return out


def _scalar_list(node: yaml.Node) -> bool:
    return isinstance(node, yaml.SequenceNode) and all(isinstance(n, yaml.ScalarNode)
                                                       for n in node.value)


def _is_number(node: yaml.Node) -> bool:
    if not isinstance(node, yaml.ScalarNode):
        return False
    v = yaml.safe_load(node.value) if node.style is None else node.value
    return isinstance(v, int | float)  # bool is an int


def _negative(node: yaml.Node) -> str:
    if isinstance(node, yaml.ScalarNode) and node.style is None:
        v = yaml.safe_load(node.value)
        if isinstance(v, int | float) and not isinstance(v, bool) and v != 0:
            return repr(-abs(v))
    return "-1"


def _replace(text: str, node: yaml.Node, new: str) -> str:
    return text[:node.start_mark.index] + new + text[node.end_mark.index:]


def _insert_line(text: str, key_node: yaml.Node, make: str) -> str:
    """A copy of the key's line (``make='copy'``) or an unknown key, right after the line, at
    the key's own indentation (a key inside a flow mapping: its line's key)."""
    lines = text.splitlines(keepends=True)
    i = key_node.start_mark.line
    line = lines[i].rstrip("\n")
    lead = len(line) - len(line.lstrip(" "))
    body = line[lead:]
    if body.startswith("- ") and key_node.start_mark.column == lead + 2:  # a list item's key
        indent, body = " " * (lead + 2), body[2:]
    else:
        indent = " " * lead
    new = indent + (body if make == "copy" else "fuzz_unknown_key: 1") + "\n"
    return "".join(lines[:i]) + line + "\n" + new + "".join(lines[i + 1:])


def cases(rng: random.Random) -> list[Case]:
    """Every case: each damage of each key of each shipped config, and the file damages."""
    out: list[Case] = []
    for path in sorted(CONFIGS.rglob("*.yaml")):
        rel = path.relative_to(CONFIGS).as_posix()
        text = path.read_text(encoding="utf-8")
        for leaf in leaves(text):
            num = _is_number(leaf.value)
            for damage, new in VALUES.items():
                new = _negative(leaf.value) if new is None else new
                out.append(Case(rel, leaf.key, damage,
                                _replace(text, leaf.value, new).encode(), num))
            for damage, make in zip(KEY_DAMAGES, ("copy", "unknown"), strict=True):
                out.append(Case(rel, leaf.key, damage,
                                _insert_line(text, leaf.key_node, make).encode(), num))
        raw = text.encode()
        for _ in range(3):
            cut = rng.randrange(0, len(raw))
            out.append(Case(rel, f"@{cut}", "truncated file", raw[:cut], False))
        out.append(Case(rel, "", "binary garbage",
                        bytes(rng.randrange(256) for _ in range(300)), False))
        out.append(Case(rel, "control", "binary garbage",
                        bytes(rng.randrange(32) for _ in range(100)), False))
        out.append(Case(rel, "", "empty file", b"", False))  # ran on every default unseen
        out.append(Case(rel, "comments", "empty file", b"# only a comment\n", False))
    return out + known_cases()


def _edited(config: str, edit: dict[str, object]) -> bytes:
    """A shipped config with dotted keys set (comments dropped: the file is re-dumped)."""
    data = yaml.safe_load((CONFIGS / config).read_text(encoding="utf-8"))
    for dotted, value in edit.items():
        *parents, last = dotted.split(".")
        node = data
        for k in parents:
            node = node.setdefault(k, {})
        node[last] = value
    return yaml.safe_dump(data, sort_keys=False).encode()


def known_cases() -> list[Case]:
    """The damaged configs that got through before (issue 20, section 3): quoted booleans,
    a filter that can never match, a negative Minigrid option, task names that are not one
    folder name. Each must be a one-line error."""
    task_names = ("../../../../X", "/tmp/afford-abs-task", "a/b", "", ".", "..")
    edits: list[tuple[str, str, dict[str, object]]] = [
        ("tasks/forage-explore.yaml", "start_holding", {"start_holding": "false"}),
        ("tasks/forage.yaml", "learning.split.enabled", {"learning.split.enabled": "false"}),
        ("tasks/forage-red.yaml", "learning.split.grow", {"learning.split.grow": "no"}),
        ("conditions.yaml", "prune_rules", {"prune_rules": "false"}),
        ("experiments/paper.yaml", "figure1.enabled", {"figure1.enabled": "false"}),
        ("tasks/forage.yaml", "terminate_when", {"terminate_when": {"size_min": 300,
                                                                     "size_max": 200}}),
        ("tasks/forage-red.yaml", "rewards.0",
         {"rewards": [{"event": "picked", "size_min": 50, "size_max": 10, "reward": 1.0}]}),
        ("world/minigrid-doorkey.yaml", "options.max_steps", {"options": {"max_steps": -5}}),
        *[("tasks/forage.yaml", f"name={n!r}", {"name": n}) for n in task_names],
    ]
    return [Case(config, key, KNOWN, _edited(config, edit), False)
            for config, key, edit in edits]


def sample(all_cases: list[Case], rng: random.Random, per_damage: int = 1,
           per_target: int = 2) -> list[Case]:
    """``per_damage`` cases of every damage kind and ``per_target`` more of every command (the
    known bad cases are tested by their own test)."""
    picked: list[Case] = []
    all_cases = [c for c in all_cases if c.damage != KNOWN]
    for damage in DAMAGES[:-1]:
        group = [c for c in all_cases if c.damage == damage]
        picked += rng.sample(group, min(per_damage, len(group)))
    for target in sorted({c.target for c in all_cases}):
        group = [c for c in all_cases if c.target == target and c not in picked]
        picked += rng.sample(group, min(per_target, len(group)))
    return picked


# ---------------------------------------------------------------------------------------------
# Running and classifying
# ---------------------------------------------------------------------------------------------
@dataclass
class Outcome:
    case: Case
    outcome: str
    detail: str


def classify(rc: int | None, output: str, wrote: bool, must_fail: bool) -> str:
    if rc is None:
        return "hang"
    if "Traceback" in output:
        return "traceback"
    if rc == 0 and wrote:
        return "accepted nonsense" if must_fail else "valid run"
    lines = [ln for ln in output.splitlines() if ln.strip()]
    if rc == 2 and len(lines) == 1 and lines[0].startswith("error: "):
        return "clear error"
    return "unclear error"


def make_log(root: Path) -> Path:
    """A small exploration run that learn-conditions reads."""
    from afford.simulate import run_simulate
    from afford.tasks import load_task
    from afford.worlds import load_world_config

    run = root / "log"
    run_simulate(load_world_config(CONFIGS / "world" / "foraging.yaml"),
                 load_task(CONFIGS / "tasks" / "forage-explore.yaml"), run, experiences=40, seed=1,
                 progress=False)
    return run


def _experiment_in_process(bad: Path, out: Path) -> str | None:
    """Load and plan a damaged experiment config; None if loading it fails."""
    from afford.experiment import load_experiment, plan_experiment
    from afford.suite import is_suite, load_suite

    try:
        if is_suite(bad):  # a suite: each of its experiments loaded and planned
            suite, experiments = load_suite(bad)
            jobs = sum(len(plan_experiment(e, out / e.name, seeds=suite.seeds).jobs)
                       for e in experiments)
            return f"suite loaded and planned ({jobs} jobs; the sweeps are not run)"
        cfg = load_experiment(bad)
    except BaseException:  # noqa: BLE001 - the CLI run then shows what happens
        return None
    plan = plan_experiment(cfg, out)
    return f"loaded and planned ({len(plan.jobs)} jobs; the sweep itself is not run)"


def run_case(case: Case, log: Path, timeout: float = TIMEOUT) -> Outcome:
    with tempfile.TemporaryDirectory(prefix="afford-cfgfuzz-") as d:
        work = Path(d)
        bad = work / Path(case.config).name  # same name: relative paths stay meaningful
        if case.config.startswith("experiments/"):  # its relative references: ../world/...
            (work / "experiments").mkdir()
            bad = work / "experiments" / Path(case.config).name
        bad.write_bytes(case.data)
        out = work / "out"
        if case.target == "experiment":
            planned = _experiment_in_process(bad, out)
            if planned is not None:
                kind = "accepted nonsense" if case.must_fail() else "valid run"
                return Outcome(case, kind, planned)
        other = str(CONFIGS / partner(case.config))
        rep = "expert"
        if case.target == "train-policy --task":
            kind = yaml.safe_load((CONFIGS / partner(case.config)).read_text()).get("kind")
            rep = BASELINE.get(kind or "foraging", "expert")
        args = {
            "simulate --world": ["simulate", "--world", str(bad), "--task", other,
                                 "--experiences", "5", "--out", str(out)],
            "simulate --task": ["simulate", "--task", str(bad), "--world", other,
                                "--experiences", "5", "--out", str(out)],
            "train-policy --task": ["train-policy", "--task", str(bad), "--world", other,
                                    "--representation", rep, "--experiences", "5",
                                    "--out", str(out)],
            "train-policy --learner": ["train-policy", "--learner", str(bad), "--representation",
                                       "expert", "--experiences", "5", "--out", str(out)],
            "learn-conditions --ga": ["learn-conditions", str(log), "--ga", str(bad), "--out",
                                      str(out / "conditions.yaml")],
            "experiment": ["experiment", str(bad), "--out", str(out), "--backend", "serial"],
        }[case.target]
        if case.target == "learn-conditions --ga":
            out.mkdir()
        try:
            r = subprocess.run([*_afford(), *args], cwd=work, env=_env(), capture_output=True,
                               text=True, timeout=timeout, stdin=subprocess.DEVNULL)
            rc: int | None = r.returncode
            output = (r.stdout + r.stderr).strip() if rc != 0 else r.stderr.strip()
        except subprocess.TimeoutExpired:
            rc, output = None, f"still running after {timeout:.0f} s"
        wrote = out.exists() and any(out.iterdir())
    kind = classify(rc, output, wrote, case.must_fail())
    detail = output.splitlines()[-1] if output else ""
    return Outcome(case, kind, f"rc={rc}: {detail}"[:300])


def run_all(todo: list[Case], log: Path, workers: int = 2) -> list[Outcome]:
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(lambda c: run_case(c, log), todo))


def table(outcomes: list[Outcome]) -> str:
    counts = Counter(o.outcome for o in outcomes)
    by_damage: dict[str, Counter[str]] = {}
    for o in outcomes:
        by_damage.setdefault(o.case.damage, Counter())[o.outcome] += 1
    width = max(len(d) for d in DAMAGES)
    head = f"{'damage':<{width}}  " + "  ".join(f"{c:>{len(c)}}" for c in CLASSES)
    rows = [head, "-" * len(head)]
    for d in DAMAGES:
        if d in by_damage:
            rows.append(f"{d:<{width}}  " + "  ".join(f"{by_damage[d][c]:>{len(c)}}"
                                                     for c in CLASSES))
    rows.append("-" * len(head))
    rows.append(f"{'total':<{width}}  " + "  ".join(f"{counts[c]:>{len(c)}}" for c in CLASSES))
    rows.append(f"({len(outcomes)} damaged configs)")
    bad = [o for o in outcomes if o.outcome not in ("clear error", "valid run")]
    for o in bad[:40]:
        rows.append(f"  {o.outcome}: {o.case.config} {o.case.key!r} {o.case.damage}: {o.detail}")
    return "\n".join(rows)


def _check(outcomes: list[Outcome]) -> None:
    print("\n" + table(outcomes))
    bad = [o for o in outcomes if o.outcome not in ("clear error", "valid run")]
    assert not bad, "\n".join(f"{o.outcome}: {o.case.config} {o.case.key!r} {o.case.damage}: "
                              f"{o.detail}" for o in bad)


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_log(tmp_path_factory.mktemp("cfgfuzz"))


def test_every_damage_and_command_is_generated() -> None:
    everything = cases(random.Random(SEED))
    assert {c.damage for c in everything} == set(DAMAGES)
    assert {c.target for c in everything} == {"simulate --world", "simulate --task",
                                              "train-policy --task", "learn-conditions --ga",
                                              "experiment", "train-policy --learner"}
    keys = {(c.config, c.key) for c in everything}
    for key in (("world/foraging.yaml", "physics.dt"), ("tasks/forage.yaml", "rewards.0.reward"),
                ("conditions.yaml", "ga.population"), ("experiments/paper.yaml", "seeds"),
                ("learner.yaml", "split.ga.elite")):
        assert key in keys
    case = next(c for c in everything if c.key == "physics.dt" and c.damage == "tiny")
    assert b"dt: 1.0e-09" in case.data and b"# physics time step" in case.data  # comments kept
    dup = next(c for c in everything if c.key == "rewards.0.reward" and c.damage ==
               "duplicate key" and c.config == "tasks/forage.yaml")
    assert dup.data.count(b"reward: 1.0") == 2


def test_the_classes() -> None:
    assert classify(None, "", False, False) == "hang"
    assert classify(1, "Traceback (most recent call last):", False, False) == "traceback"
    assert classify(0, "", True, False) == "valid run"
    assert classify(0, "", True, True) == "accepted nonsense"
    assert classify(0, "", False, False) == "unclear error"
    assert classify(2, "error: a.yaml: key 'x': expected a number in [0, 1], got nan", False,
                    True) == "clear error"
    assert classify(2, "error: a\nerror: b", False, True) == "unclear error"


def test_damaged_configs_sample(log: Path) -> None:
    todo = sample(cases(random.Random(SEED)), random.Random(SEED))
    assert 15 <= len(todo) <= 30
    _check(run_all(todo, log))


def test_known_bad_configs(log: Path) -> None:
    """The damaged configs that ran silently before (issue 20): each is a one-line error
    naming the file and the key, and nothing is written."""
    todo = known_cases()
    outcomes = run_all(todo, log)
    _check(outcomes)
    for o in outcomes:  # the key is named (a task name: key 'name')
        key = o.case.key.split("=")[0].split(".")[0]
        assert f"key '{key}" in o.detail, o.detail


@pytest.mark.slow
def test_damaged_configs_more(log: Path) -> None:
    everything = cases(random.Random(SEED))
    todo = random.Random(SEED + 1).sample(everything, min(300, len(everything)))
    _check(run_all(todo, log))


if __name__ == "__main__":  # the table of N cases (all without N), for a report
    n = int(sys.argv[1]) if len(sys.argv) > 1 else None
    seed = int(sys.argv[2]) if len(sys.argv) > 2 else SEED
    everything = cases(random.Random(seed))
    todo = everything if n is None else random.Random(seed + 1).sample(everything, n)
    with tempfile.TemporaryDirectory() as d:
        print(table(run_all(todo, make_log(Path(d)))))
