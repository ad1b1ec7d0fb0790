"""``afford experiment``: a tiny sweep end to end, resume, figures, summary, config errors."""

from __future__ import annotations

import csv
import json
import re
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from afford.backends import BACKENDS, LocalProcessBackend, SerialBackend, make_backend
from afford.cli import app
from afford.errors import AffordError, ConfigError
from afford.experiment import ExperimentResult, load_experiment, plan_experiment, run_experiment
from afford.jobs import DONE, is_done
from afford.metrics import first_crossing, stays_above
from afford.resources import config_dir
from afford.summary import Curve, experiences_to_reach, mean_ci, read_curve

J = TypeVar("J")
R = TypeVar("R")

CONFIG_DIR = config_dir()


class CountingBackend(SerialBackend):
    """Serial backend that counts the jobs it was asked to run."""

    def __init__(self) -> None:
        self.count = 0

    def map(self, fn: Callable[[J], R], jobs: Sequence[J]) -> Iterator[R]:
        self.count += len(jobs)
        return super().map(fn, jobs)


def _tiny_config(tmp: Path, labellings: bool = False) -> Path:
    task = yaml.safe_load((CONFIG_DIR / "tasks" / "forage.yaml").read_text())
    task["evaluation"] = {"every": 5, "episodes": 3, "seed": 1000000}
    task["learning"]["experiences"] = 15
    (tmp / "tiny-task.yaml").write_text(yaml.safe_dump(task))
    cfg = {
        "name": "tiny",
        "world": str(CONFIG_DIR / "world" / "foraging.yaml"),
        "conditions": str(CONFIG_DIR / "conditions.yaml"),
        "exploration": {"experiences": 250, "seed": 0},
        "figure1": {"enabled": True, "world": str(CONFIG_DIR / "world" / "sparse.yaml"),
                    "experiences": 150, "seed": 0},
        "tasks": ["tiny-task.yaml"],  # relative to the config file
        "reference": {"forage": "expert"},
        "expected_splits": {"forage": {"action": "goto", "feature": "size"}},
        "targets": {"forage": {"first_crossing": 50}},  # summary.md checks it, per acquired row
        "representations": ["acquired", "expert"],
        "seeds": 2,
        "experiences": None,
    }
    if labellings:
        cfg["labellings"] = [{"experiences": 300, "tasks": ["forage"]}]  # row acquired@300
    p = tmp / "tiny.yaml"
    p.write_text(yaml.safe_dump(cfg))
    return p


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, ExperimentResult]:
    tmp = tmp_path_factory.mktemp("exp")
    cfg_path = _tiny_config(tmp, labellings=True)
    out = tmp / "out"
    backend = LocalProcessBackend(2)
    try:
        res = run_experiment(load_experiment(cfg_path), out, backend=backend, progress=False)
    finally:
        backend.close()
    return cfg_path, out, res


def test_pipeline_end_to_end(tiny_run: tuple[Path, Path, ExperimentResult]) -> None:
    _, out, res = tiny_run
    # 3 simulate + 3 conditions + 3 rows (acquired, expert, acquired@300) x 2 seeds train jobs
    assert res.ran == 12 and res.skipped == 0
    assert all(r.ok for r in res.results)
    for job in res.plan.jobs:
        assert is_done(job), job.name
    run = out / "jobs" / "train" / "forage" / "acquired" / "seed-1"
    for f in ("learning_curve.csv", "state_space.json", "policy.yaml", "config.yaml",
              "experiences.mcap", DONE):
        assert (run / f).stat().st_size > 0, f
    assert (out / "jobs" / "conditions" / "conditions.yaml").is_file()
    assert (out / "experiment.yaml").is_file()


def test_figures_are_written(tiny_run: tuple[Path, Path, ExperimentResult]) -> None:
    _, out, _ = tiny_run
    figs = out / "figures"
    for name in ("fig1_convergence", "fig3_states_forage", "fig4_return_forage",
                 "state_graph_forage"):
        for ext in ("png", "csv"):
            p = figs / f"{name}.{ext}"
            assert p.is_file() and p.stat().st_size > 0, p
        assert (figs / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "summary.md").read_text().startswith("# afford experiment `tiny`")


def test_summary_matches_csvs(tiny_run: tuple[Path, Path, ExperimentResult]) -> None:
    _, out, res = tiny_run
    with (out / "summary.csv").open() as f:
        rows = {r["representation"]: r for r in csv.DictReader(f)}
    assert set(rows) == {"acquired", "expert", "acquired@300"}
    curves = {rep: [read_curve(out / "jobs" / "train" / "forage" / rep / f"seed-{s}"
                               / "learning_curve.csv") for s in res.plan.seeds]
              for rep in rows}
    ref = float(np.mean([c.returns[-1] for c in curves["expert"]]))
    for rep, row in rows.items():
        finals = [float(c.returns[-1]) for c in curves[rep]]
        m, lo, hi = mean_ci(finals)
        assert float(row["final_return"]) == pytest.approx(m, abs=1e-6)
        assert float(row["final_ci_low"]) == pytest.approx(lo, abs=1e-6)
        assert float(row["final_ci_high"]) == pytest.approx(hi, abs=1e-6)
        assert float(row["reference_return"]) == pytest.approx(ref, abs=1e-6)
        states = np.mean([c.states[-1] for c in curves[rep]])
        assert float(row["states_final"]) == pytest.approx(states, abs=1e-6)
        reach = [experiences_to_reach(c, 0.95 * ref) for c in curves[rep]] if ref > 0 else []
        got = [r for r in reach if r is not None]
        assert int(row["seeds_reached_95"]) == len(got)
        if got:
            assert float(row["experiences_to_95"]) == pytest.approx(np.mean(got))
        else:
            assert row["experiences_to_95"] == ""
        splits = [json.loads((out / "jobs" / "train" / "forage" / rep / f"seed-{s}"
                              / "state_space.json").read_text())["splits"]
                  for s in res.plan.seeds]
        assert float(row["split_share"]) == pytest.approx(np.mean([len(s) > 0 for s in splits]))
        expected = [any(x["action"] == "goto" and re.search(r"\bsize\b", x["rule"])
                        for x in s) for s in splits]
        assert float(row["expected_split_share"]) == pytest.approx(np.mean(expected))
    # reach.csv: both metrics per seed, from afford.metrics
    with (out / "reach.csv").open() as f:
        per_seed = list(csv.DictReader(f))
    assert len(per_seed) == 3 * len(res.plan.seeds)
    for r in per_seed:
        c = curves[r["representation"]][res.plan.seeds.index(int(r["seed"]))]
        first = first_crossing(c.experiences, c.returns, 0.95 * ref)
        stays = stays_above(c.experiences, c.returns, 0.95 * ref)
        if ref <= 0:  # no positive reference: no target, both empty
            first = stays = None
        assert r["first_crossing_95"] == ("" if first is None else str(first))
        assert r["stays_above_95"] == ("" if stays is None else str(stays))
    # the figure CSV's last mean equals the mean of the final returns
    with (out / "figures" / "fig4_return_forage.csv").open() as f:
        fig = [r for r in csv.DictReader(f) if r["representation"] == "expert"]
    assert float(fig[-1]["mean"]) == pytest.approx(ref, abs=1e-6)
    md = (out / "summary.md").read_text()
    assert f"{float(rows['expert']['final_return']):.3f}" in md


def test_labelling_row_learns_over_its_own_conditions(
        tiny_run: tuple[Path, Path, ExperimentResult]) -> None:
    """acquired@300 is acquired over conditions learned from a 300-experience exploration log
    of the same world, task, policy and seed; the acquired row keeps the main conditions."""
    _, out, res = tiny_run
    lab = res.plan.train[("forage", "acquired@300", 0)]
    main = res.plan.train[("forage", "acquired", 0)]
    assert lab.params["representation"] == main.params["representation"] == "acquired"
    assert lab.params["conditions"].endswith("conditions@300/conditions.yaml")
    assert main.params["conditions"].endswith("jobs/conditions/conditions.yaml")
    expl = json.loads((out / "jobs" / "exploration@300" / DONE).read_text())["params"]
    main_expl = json.loads((out / "jobs" / "exploration" / DONE).read_text())["params"]
    assert expl == {**main_expl, "experiences": 300}
    md = (out / "summary.md").read_text()
    assert "| acquired@300 |" in md and "acquired@300 reaches 95%" in md
    index = json.loads((out / "results.json").read_text())
    assert {t["representation"] for t in index["train"]} == {"acquired", "expert", "acquired@300"}


def test_default_labellings() -> None:
    """The default sweep adds acquired@5000 (forage); --full, whose main log is 5000, adds
    acquired@2000 instead."""
    cfg = load_experiment(CONFIG_DIR / "experiments" / "paper.yaml")
    for full, n in ((False, 5000), (True, 2000)):
        plan = plan_experiment(cfg, Path("/nonexistent"), full=full)
        rows = {(t, r) for t, r, _ in plan.train if "@" in r}
        assert rows == {("forage", f"acquired@{n}")}
        assert f"exploration@{n}" in [j.name for j in plan.stages[0]]


def test_resume_skips_finished_jobs(tiny_run: tuple[Path, Path, ExperimentResult]) -> None:
    cfg_path, out, res = tiny_run
    markers = {j.name: (j.path / DONE).stat().st_mtime_ns for j in res.plan.jobs}
    backend = CountingBackend()
    again = run_experiment(load_experiment(cfg_path), out, backend=backend, progress=False)
    assert backend.count == 0 and again.ran == 0 and again.skipped == len(res.plan.jobs)
    assert {j.name: (j.path / DONE).stat().st_mtime_ns for j in res.plan.jobs} == markers
    # an interrupted job (no done marker) is run again, and only that one
    victim = res.plan.train[("forage", "expert", 1)]
    (victim.path / DONE).unlink()
    backend = CountingBackend()
    third = run_experiment(load_experiment(cfg_path), out, backend=backend, progress=False)
    assert backend.count == 1 and third.ran == 1
    assert is_done(victim)


def test_curve_helpers() -> None:
    c = Curve(np.array([0, 10, 20, 30]), np.array([1, 2, 3, 3]), np.array([0.0, 0.9, 0.5, 0.9]),
              np.zeros(4, dtype=int))
    assert experiences_to_reach(c, 0.8) == 30  # the dip at 20 does not count as reached at 10
    assert experiences_to_reach(c, 0.95) is None
    assert experiences_to_reach(c, 0.0) == 0
    m, lo, hi = mean_ci([1.0, 1.0])
    assert m == lo == hi == 1.0


def _bad(tmp_path: Path, data: dict[str, Any]) -> Path:
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


@pytest.mark.parametrize(("data", "match"), [
    ({"seeds": 0}, r"bad\.yaml: key 'seeds'"),
    ({"representations": ["acquired", "discretized:x"]}, r"key 'representations'"),
    ({"representations": ["acquired", "sonar"]}, r"key 'representations'"),
    ({"representations": ["acquired", "expert", "expert "]}, r"key 'representations'"),
    ({"reference": {"forage": "discretized:7"}}, r"key 'reference\.forage': expected 'best'"),
    ({"sedes": 3}, r"unknown key 'sedes'"),
    ({"tasks": ["no-such-task.yaml"]}, r"no-such-task\.yaml: config file not found"),
    ({"reference": {"nope": "expert"}}, r"reference\.nope"),
    ({"expected_splits": {"nope": {"action": "goto"}}}, r"expected_splits\.nope"),
    ({"expected_splits": {"forage": {"feature": "weight"}}}, r"expected_splits\.forage\.feature"),
    ({"expected_splits": {"forage": {"action": "jump"}}}, r"expected_splits\.forage\.action"),
    ({"labellings": [{"experiences": 100, "tasks": ["nope"]}]}, r"key 'labellings\[0\]\.tasks'"),
    ({"labellings": [{"experiences": 0}]}, r"key 'labellings\.0\.experiences'"),
    ({"full": {"labellings": [{"experiences": 10, "tasks": ["x"]}]}},
     r"key 'full\.labellings\[0\]\.tasks'"),
])
def test_bad_config_one_line_error(tmp_path: Path, data: dict[str, Any], match: str) -> None:
    with pytest.raises(ConfigError, match=match) as e:
        load_experiment(_bad(tmp_path, data))
    assert "\n" not in str(e.value)


def test_cli_bad_config_exits_2(tmp_path: Path) -> None:
    p = _bad(tmp_path, {"seeds": "many"})
    result = CliRunner().invoke(app, ["experiment", str(p), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert "key 'seeds'" in result.output


def test_default_config_loads() -> None:
    cfg = load_experiment(CONFIG_DIR / "experiments" / "paper.yaml")
    assert {"acquired", "expert"} <= set(cfg.representations)
    assert cfg.full.seeds is not None and cfg.full.seeds >= 10
    assert all(t.is_file() for t in cfg.tasks)


def test_full_experiences_is_a_minimum(tmp_path: Path) -> None:
    """--full raises short tasks to full.experiences; a task asking for more keeps its own."""
    cfg = load_experiment(CONFIG_DIR / "experiments" / "paper.yaml")
    assert cfg.full.experiences == 500
    default = plan_experiment(cfg, tmp_path, full=False).experiences
    full = plan_experiment(cfg, tmp_path, full=True).experiences
    assert default == {"forage": 300, "forage-red": 1000, "forage-circle": 300}
    assert full == {"forage": 500, "forage-red": 1000, "forage-circle": 500}


def test_moved_experiment_folder_still_resumes(tiny_run: tuple[Path, Path, ExperimentResult],
                                               tmp_path: Path) -> None:
    """done.json stores paths inside the experiment relative to it: a renamed folder resumes."""
    import shutil

    cfg_path, out, _ = tiny_run
    moved = tmp_path / "renamed"
    shutil.copytree(out, moved)
    backend = CountingBackend()
    again = run_experiment(load_experiment(cfg_path), moved, backend=backend, progress=False)
    assert backend.count == 0 and again.ran == 0
    marker = json.loads((moved / "jobs" / "train" / "forage" / "acquired" / "seed-0" / DONE)
                        .read_text())
    assert marker["params"]["conditions"] == "{experiment}/jobs/conditions/conditions.yaml"


def test_make_backend_names() -> None:
    assert BACKENDS == ("local", "serial", "ray")  # ray: tests/test_backends.py
    local = make_backend("local", 2)
    assert isinstance(local, LocalProcessBackend) and local.workers == 2
    local.close()
    assert isinstance(make_backend("serial", None), SerialBackend)
    assert list(make_backend("serial", 4).map(lambda x: x * 2, [1, 2])) == [2, 4]


@pytest.mark.parametrize(("name", "workers", "match"), [
    ("cluster", None, r"--backend: expected one of local, serial, ray, got 'cluster'"),
    ("Local", 2, r"expected one of local, serial, ray"),
    ("local", 0, r"--workers: expected >= 1, got 0"),
])
def test_make_backend_errors(name: str, workers: int | None, match: str) -> None:
    with pytest.raises(AffordError, match=match) as e:
        make_backend(name, workers)
    assert "\n" not in str(e.value)


def test_unknown_backend_fails_before_any_job(tmp_path: Path) -> None:
    cfg = load_experiment(_tiny_config(tmp_path))
    with pytest.raises(AffordError, match="--backend"):
        run_experiment(cfg, tmp_path / "out", backend="cluster", progress=False)
    assert not (tmp_path / "out").exists()


def _copy_run(tiny_run: tuple[Path, Path, ExperimentResult], to: Path) -> Path:
    import shutil

    shutil.copytree(tiny_run[1], to)
    return to


def test_an_interrupted_sweep_keeps_its_index(tiny_run: tuple[Path, Path, ExperimentResult],
                                              tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """Ctrl-C during a job: the index lists every finished job and what is pending, the job's
    folder is gone (no empty jobs/conditions), and report says what is missing; a re-run
    finishes the sweep with a live table of the jobs it ran and the same summary."""
    import io

    from rich.console import Console

    import afford.learn_conditions

    cfg_path, out, res = tiny_run
    part = _copy_run(tiny_run, tmp_path / "part")
    moved = {"jobs/conditions", "jobs/train/forage/expert/seed-1"}
    for d in moved:
        (part / d / DONE).unlink()

    def interrupted(*args: Any, **kwargs: Any) -> Any:
        raise KeyboardInterrupt

    monkeypatch.setattr(afford.learn_conditions, "run_learn_conditions", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_experiment(load_experiment(cfg_path), part, backend=SerialBackend(), progress=False)
    assert not (part / "jobs" / "conditions").exists()
    assert not [p.name for p in (part / "jobs").iterdir() if p.name.startswith(".")]
    index = json.loads((part / "results.json").read_text())
    assert set(index["pending"]) == moved
    assert len(index["train"]) == len(res.plan.train) - 1
    with open(part / "results.csv", newline="") as f:
        assert len(list(csv.DictReader(f))) == len(res.plan.train) - 1
    r = CliRunner().invoke(app, ["report", str(part)])
    assert r.exit_code == 2, r.output
    assert "the experiment is not finished: 2 job(s) missing (jobs/conditions, " \
           "jobs/train/forage/expert/seed-1); run afford experiment --out" in " ".join(
               r.output.split())
    monkeypatch.undo()
    screen = io.StringIO()
    backend = CountingBackend()
    again = run_experiment(load_experiment(cfg_path), part, backend=backend,
                           console=Console(file=screen, force_terminal=True, width=160))
    assert backend.count == 2 and again.ran == 2
    shown = screen.getvalue()
    assert "finished jobs: 2 run of 2" in shown
    assert re.search(r"forage/expert/seed-1 +│ ok +│ +[\d.]+ │ +[\d.]+ │", shown), shown
    assert json.loads((part / "results.json").read_text()) == \
        json.loads((out / "results.json").read_text())  # no 'pending' once finished
    assert (part / "summary.csv").read_bytes() == (out / "summary.csv").read_bytes()


def test_a_finished_sweep_starts_no_backend(tiny_run: tuple[Path, Path, ExperimentResult],
                                            tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    import afford.backends

    def no_backend(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("a backend was made for a finished sweep")

    done = _copy_run(tiny_run, tmp_path / "done")
    monkeypatch.setattr(afford.backends, "make_backend", no_backend)
    r = CliRunner().invoke(app, ["experiment", str(tiny_run[0]), "--out", str(done),
                                 "--backend", "ray"])
    assert r.exit_code == 0, r.output
    assert "0 job(s) run" in r.output


def test_the_wall_time_includes_the_backend_start(tiny_run: tuple[Path, Path, ExperimentResult],
                                                  tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    import time

    import afford.backends

    def slow_start(*args: Any, **kwargs: Any) -> SerialBackend:
        time.sleep(3.0)  # as Ray's start takes seconds
        return SerialBackend()

    part = _copy_run(tiny_run, tmp_path / "part")
    (part / "jobs" / "train" / "forage" / "expert" / "seed-0" / DONE).unlink()
    monkeypatch.setattr(afford.backends, "make_backend", slow_start)
    t0 = time.perf_counter()
    r = CliRunner().invoke(app, ["experiment", str(tiny_run[0]), "--out", str(part),
                                 "--backend", "ray"])
    elapsed = time.perf_counter() - t0
    assert r.exit_code == 0, r.output
    m = re.search(r"1 job\(s\) run, \d+ skipped \(finished earlier\); ([\d.]+) s wall",
                  " ".join(r.output.split()))
    assert m is not None, r.output
    assert 3.0 <= float(m.group(1)) and float(m.group(1)) >= elapsed - 1.0, (m.group(1), elapsed)
