"""``afford report``: the results index, and figures + summary rebuilt from the folder alone."""

from __future__ import annotations

import csv
import io
import json
import re
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import TypeVar, cast

import pytest
import yaml
from rich.console import Console
from test_experiment import _tiny_config

from afford.backends import LocalProcessBackend, SerialBackend
from afford.errors import AffordError
from afford.experiment import ExperimentResult, load_experiment, run_experiment
from afford.jobs import Job, JobResult
from afford.report import RESULTS_CSV, RESULTS_JSON, read_results_index, run_report
from afford.resources import config_dir
from afford.summary import read_curve

J = TypeVar("J")
R = TypeVar("R")

AFFORD = Path(__file__).resolve().parent.parent / "afford"
PNG = b"\x89PNG\r\n\x1a\n"

CONFIG_DIR = config_dir()


def _small_config(tmp: Path, **changes: object) -> Path:
    """The tiny test experiment plus a second task (forage-red, reference 'best') and a
    discretized representation; ``changes`` override top-level keys."""
    path = _tiny_config(tmp)
    task = yaml.safe_load((CONFIG_DIR / "tasks" / "forage-red.yaml").read_text())
    task["evaluation"] = {"every": 5, "episodes": 3, "seed": 1000000}
    task["learning"]["experiences"] = 15
    (tmp / "tiny-red.yaml").write_text(yaml.safe_dump(task))
    cfg = yaml.safe_load(path.read_text())
    cfg["name"] = "small"
    cfg["tasks"] = ["tiny-task.yaml", "tiny-red.yaml"]
    cfg["representations"] = ["acquired", "expert", "discretized:100"]
    cfg["expected_splits"]["forage-red"] = {"action": "pick", "kind": "reinforcement",
                                            "feature": "color"}
    cfg["targets"] = {"forage": {"first_crossing": 40, "states_at_500": 6}}
    cfg.update(changes)
    path.write_text(yaml.safe_dump(cfg))
    return path


def _run(cfg_path: Path, out: Path) -> ExperimentResult:
    backend = LocalProcessBackend(2)
    try:
        return run_experiment(load_experiment(cfg_path), out, backend=backend, progress=False)
    finally:
        backend.close()


@pytest.fixture(scope="module")
def small_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, ExperimentResult]:
    """(config file, experiment folder, result) of the small experiment."""
    tmp = tmp_path_factory.mktemp("report")
    cfg_path, out = _small_config(tmp), tmp / "out"
    return cfg_path, out, _run(cfg_path, out)


def _outputs(exp: Path) -> dict[str, bytes]:
    """summary.md, summary.csv and every figures/* file of an experiment folder."""
    files = [exp / "summary.md", exp / "summary.csv", *sorted((exp / "figures").iterdir())]
    return {p.relative_to(exp).as_posix(): p.read_bytes() for p in files}


def test_report_modules_do_not_import_the_experiment() -> None:
    code = ("import sys, afford.report, afford.figures, afford.summary, afford.backends, "
            "afford.jobs; assert 'afford.experiment' not in sys.modules, 'imported'")
    subprocess.run([sys.executable, "-c", code], check=True)
    pat = re.compile(r"^\s*(from\s+afford\.experiment\b|import\s+afford\.experiment\b)", re.M)
    for name in ("report", "figures", "summary", "backends", "jobs"):
        assert not pat.search((AFFORD / f"{name}.py").read_text()), name


def test_results_index(small_run: tuple[Path, Path, ExperimentResult]) -> None:
    _, out, res = small_run
    index = read_results_index(out)
    assert index.seeds == res.plan.seeds == [0, 1]
    assert index.experiences == {"forage": 15, "forage-red": 15}
    assert index.exploration.run_dir == "jobs/exploration"
    assert index.exploration.params["experiences"] == 250
    assert index.conditions.run_dir == "jobs/conditions"
    assert index.conditions.params["log"] == "{experiment}/jobs/exploration/experiences.mcap"
    assert index.sparse is not None and index.sparse.run_dir == "jobs/sparse"
    assert index.sparse_conditions is not None
    assert index.sparse_conditions.run_dir == "jobs/sparse-conditions"
    assert len(index.train) == 2 * 3 * 2
    assert [(t.task, t.representation, t.seed) for t in index.train] == list(res.plan.train)
    for t in index.train:
        assert not Path(t.run_dir).is_absolute()
        assert (out / t.run_dir).resolve() == res.plan.train[(t.task, t.representation,
                                                              t.seed)].path
        curve = read_curve(out / t.run_dir / "learning_curve.csv")
        assert t.final_return == float(curve.returns[-1])
        assert t.states_visited == int(curve.states[-1])
        ss = json.loads((out / t.run_dir / "state_space.json").read_text())
        assert t.splits == len(ss["splits"]) and t.experiences == 15
    assert t.run_dir == "jobs/train/forage-red/discretized-100/seed-1"
    with (out / RESULTS_CSV).open() as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["task", "representation", "seed", "run_dir", "experiences",
                             "final_return", "states_visited", "splits"]
    assert [r["run_dir"] for r in rows] == [t.run_dir for t in index.train]
    assert [float(r["final_return"]) for r in rows] == [t.final_return for t in index.train]


def test_report_rebuilds_a_renamed_copy_byte_for_byte(
        small_run: tuple[Path, Path, ExperimentResult], tmp_path: Path) -> None:
    _, out, _ = small_run
    before = _outputs(out)
    names = {n for n in before if n.startswith("figures/")}
    stems = {"fig1_convergence", "fig3_states_forage", "fig4_return_forage", "state_graph_forage",
             "fig3_states_forage-red", "fig4_return_forage-red", "state_graph_forage-red"}
    assert names == {f"figures/{s}.{e}" for s in stems for e in ("png", "csv")}
    copy = tmp_path / "a renamed copy"
    shutil.copytree(out, copy)
    shutil.rmtree(copy / "figures")
    (copy / "summary.md").unlink()
    (copy / "summary.csv").unlink()
    assert run_report(copy) == copy / "summary.md"
    after = _outputs(copy)
    assert set(after) == set(before)
    for name, data in before.items():
        if name.endswith(".png"):
            assert after[name][:8] == PNG and len(after[name]) > 1000, name
        assert after[name] == data, name  # the same drawing: PNGs are identical too
    # Figure 1's CSV is the convergence run's, byte for byte
    assert after["figures/fig1_convergence.csv"] == (
        copy / "jobs" / "sparse-conditions" / "convergence.csv").read_bytes()
    # nothing in the copy points back at the original folder
    assert str(out) not in (copy / RESULTS_JSON).read_text()


def test_report_console(small_run: tuple[Path, Path, ExperimentResult], tmp_path: Path) -> None:
    _, out, _ = small_run
    copy = tmp_path / "c"
    shutil.copytree(out, copy)
    buf = io.StringIO()
    run_report(copy, console=Console(file=buf, width=200))
    text = buf.getvalue()
    assert "afford experiment summary" in text and "forage-red" in text
    assert "wrote" in text and "7 figures" in text


def test_summary_md_sections(small_run: tuple[Path, Path, ExperimentResult]) -> None:
    _, out, _ = small_run
    md = (out / "summary.md").read_text()
    assert md.startswith("# afford experiment `small`")
    assert "conditions learned once in `jobs/conditions`" in md
    assert "## Task `forage` (15 experiences per run)" in md
    assert "## Task `forage-red` (15 experiences per run)" in md
    assert ", the best mean final return); 95% of it" in md  # forage-red: reference 'best'
    assert "Expected split (`expected_splits.forage-red`): by pick (reinforcement) on color" in md
    assert "## Figure 1" in md
    # the targets are the config's (targets.forage), checked only where given: no task's name
    # or numbers come from the code (issue 23)
    forage, red = md.split("## Task `forage-red`")
    assert "Targets (forage):" in forage and "Targets" not in red
    assert "within 40 experiences" in forage and "visits <= 6 states" in forage
    assert "stays above from" not in forage and "below 80%" not in forage


@pytest.fixture
def copy_of(small_run: tuple[Path, Path, ExperimentResult], tmp_path: Path) -> Path:
    _, out, _ = small_run
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    return copy


def test_report_without_index_is_a_one_line_error(copy_of: Path) -> None:
    (copy_of / RESULTS_JSON).unlink()
    with pytest.raises(AffordError, match=r"results\.json: not found.*afford experiment") as e:
        run_report(copy_of)
    assert "\n" not in str(e.value)


def test_report_with_stale_index_is_an_error(copy_of: Path) -> None:
    data = yaml.safe_load((copy_of / "experiment.yaml").read_text())
    data["resolved"]["seeds"] = [0, 1, 2]
    (copy_of / "experiment.yaml").write_text(yaml.safe_dump(data))
    with pytest.raises(AffordError, match=r"differ from results\.json"):
        run_report(copy_of)


def test_report_with_missing_run_file_names_it(copy_of: Path) -> None:
    victim = copy_of / "jobs" / "train" / "forage" / "expert" / "seed-1" / "learning_curve.csv"
    victim.unlink()
    with pytest.raises(AffordError, match=re.escape(str(victim))):
        run_report(copy_of)


@pytest.mark.parametrize(("key", "value", "match"), [
    ("seeds", None, r"results\.json: missing key 'seeds'"),
    ("conditions", {"kind": "conditions", "run_dir": "/elsewhere/conditions"},
     r"key 'conditions\.run_dir': value error, expected a folder inside the experiment"),
    ("sparse", {"kind": "simulate", "run_dir": "../other/jobs/sparse"}, r"sparse\.run_dir"),
    ("format", 2, r"expected results index format 1, got 2"),
])
def test_report_with_bad_index_is_a_one_line_error(copy_of: Path, key: str, value: object,
                                                   match: str) -> None:
    data = json.loads((copy_of / RESULTS_JSON).read_text())
    if value is None:
        del data[key]
    else:
        data[key] = value
    (copy_of / RESULTS_JSON).write_text(json.dumps(data))
    with pytest.raises(AffordError, match=match) as e:
        run_report(copy_of)
    assert "\n" not in str(e.value)


class FailingBackend(SerialBackend):
    """Reports every job it is given as failed without running it."""

    def map(self, fn: Callable[[J], R], jobs: Sequence[J]) -> Iterator[R]:
        for j in jobs:
            yield cast(R, JobResult(cast(Job, j), ok=False, seconds=0.0, error="boom"))


def test_resume_rewrites_the_index_and_an_unfinished_run_lists_what_is_pending(
        small_run: tuple[Path, Path, ExperimentResult], copy_of: Path) -> None:
    """While jobs are outstanding the index names them as pending, so no stale report can be
    made: report says what is missing."""
    cfg_path, _, _ = small_run
    index = (copy_of / RESULTS_JSON).read_bytes()
    again = run_experiment(load_experiment(cfg_path), copy_of, backend="serial", progress=False)
    assert again.ran == 0 and (copy_of / RESULTS_JSON).read_bytes() == index
    with pytest.raises(AffordError, match="job.s. failed; first: .*boom"):
        run_experiment(load_experiment(cfg_path), copy_of, seeds=3, backend=FailingBackend(),
                       progress=False)
    pending = read_results_index(copy_of).pending
    assert pending and all(p.startswith("jobs/train/") and p.endswith("/seed-2")
                           for p in pending)
    with pytest.raises(AffordError, match=r"not finished: \d+ job\(s\) missing \(jobs/train/"):
        run_report(copy_of)


def test_experiment_without_figure1_or_acquired(tmp_path: Path) -> None:
    cfg_path = _small_config(tmp_path, figure1={"enabled": False}, representations=["expert"],
                             tasks=["tiny-task.yaml"], seeds=1,
                             expected_splits={"forage": {"action": "goto"}})
    out = tmp_path / "out"
    res = _run(cfg_path, out)
    assert res.ran == 3  # exploration, conditions, one train run
    index = read_results_index(out)
    assert index.sparse is None and index.sparse_conditions is None
    assert sorted(p.name for p in (out / "figures").iterdir()) == [
        "fig3_states_forage.csv", "fig3_states_forage.png", "fig4_return_forage.csv",
        "fig4_return_forage.png"]
    md = (out / "summary.md").read_text()
    assert "## Figure 1" not in md and "State graph" not in md
    before = _outputs(out)
    shutil.rmtree(out / "figures")
    run_report(out)
    assert _outputs(out) == before


def test_report_writes_the_results_page_between_its_markers(copy_of: Path,
                                                            tmp_path: Path) -> None:
    """``afford report EXP --results docs/results.md``: the summary goes between the marker
    lines, the hand-written rest of the page stays; a re-run gives the same bytes; a page
    without markers is refused unchanged (issue 23: measured results regenerated, not retyped)."""
    from afford.report import RESULTS_BEGIN, RESULTS_END

    page = tmp_path / "results.md"
    run_report(copy_of, results=page)
    text = page.read_text()
    assert text.startswith(RESULTS_BEGIN) and text.rstrip().endswith(RESULTS_END)
    assert "## afford experiment `small`" in text and "### Task `forage`" in text
    assert f"`afford report {copy_of.name} --results results.md`" in text
    assert str(tmp_path) not in text  # no machine path
    page.write_text("# Results\n\nmeasured by hand\n\n" + text + "\nafter\n")
    run_report(copy_of, results=page)
    first = page.read_bytes()
    assert first.startswith(b"# Results\n\nmeasured by hand\n\n") and first.endswith(b"\nafter\n")
    assert first.count(RESULTS_BEGIN.encode()) == 1
    run_report(copy_of, results=page)
    assert page.read_bytes() == first
    bare = tmp_path / "bare.md"
    bare.write_text("# no markers\n")
    with pytest.raises(AffordError, match=r"bare.md: --results: expected one .* unchanged$"):
        run_report(copy_of, results=bare)
    assert bare.read_text() == "# no markers\n"
