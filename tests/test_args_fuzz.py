"""Fuzz the command line with bad arguments: every one must be a clear error and touch nothing.

Each case runs the real ``afford`` command in a subprocess (with a timeout) inside a fresh copy
of a small work folder: a file ``afile``, an empty folder ``adir`` and a read-only one
``rodir``, a folder ``full`` holding a file but no run, a real simulate run ``run``, copies of
it already holding a ``conditions.yaml`` (``learned``) and a ``replay.rrd`` (``replayed``), a
world config that fails validation (``bad.yaml``) and a file that is not YAML
(``notyaml.yaml``). Unwritable places are paths under the regular file ``afile`` (the tests may
run as root, for whom a read-only folder blocks nothing: ``rodir`` is used only by others).

A case's outcome is one of (:func:`classify`):

- ``clear error``: exit status 2, one line starting with ``error:``, and the work folder's
  listing (names, file sizes and times) unchanged;
- ``traceback``: "Traceback" in the output;
- ``hang``: still running after the timeout;
- ``half-made folder``: the listing changed (a folder or file appeared, vanished or changed);
- ``silent run``: exit status 0 (the bad argument was accepted);
- ``unclear error``: another exit status, or not exactly one ``error:`` line.

The default test runs a seeded sample of the cases that covers every command (about 30
subprocesses, two at a time); ``pytest -m slow`` runs all of them, and
``python tests/test_args_fuzz.py [SEED]`` prints the table of outcomes of every case.
"""

from __future__ import annotations

import os
import random
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from conftest import afford_command, cli_env

SEED = 20240611
#: Task names that are not one folder name (issue 20: '../../../../X' wrote a whole run outside
#: the experiment folder), by the name of their experiment config.
TASK_NAMES = {"dotdot": "../../../../X", "abs": "/tmp/afford-fuzz-outside-X", "slash": "a/b",
              "empty": "", "dot": "."}
#: What the one-line error must name (the argument as given, never a hidden temporary folder).
MUST_NAME = {"out in /proc": "--out /proc/afford-"}
#: Places outside the work folder a case must not create (an absolute task name).
OUTSIDE = (Path("/tmp/afford-fuzz-outside-X"),)
TIMEOUT = 60.0  # seconds; a bad argument is refused in well under one
CLASSES = ("clear error", "traceback", "hang", "half-made folder", "silent run", "unclear error")
HUGE = "1" + "0" * 30


_afford = afford_command
_env = cli_env


# ---------------------------------------------------------------------------------------------
# The cases: (command words, why it is bad); each must be a one-line error, exit status 2
# ---------------------------------------------------------------------------------------------
Case = tuple[list[str], str]


def _numbers(rng: random.Random) -> list[str]:
    """Bad values of an integer option: negative, huge, not integers, empty."""
    return [str(-rng.randint(1, 10**6)), HUGE, rng.choice(["abc", "1.5", "1e3", "0x10", "²"]), ""]


def cases(rng: random.Random) -> list[Case]:
    """Every generated case; the random parts (numbers, names) come from ``rng``."""
    out: list[Case] = []

    def add(why: str, *args: str) -> None:
        out.append((list(args), why))

    word = "".join(rng.choice("abcdefghij") for _ in range(6))
    # simulate
    for v in _numbers(rng):
        add("bad seed", "simulate", "--seed", v, "--out", "new")
        add("bad experiences", "simulate", "--experiences", v, "--out", "new")
    add("experiences 0", "simulate", "--experiences", "0")
    add("unknown policy", "simulate", "--policy", word)
    add("empty policy", "simulate", "--policy", "")
    for w in ("missing.yaml", "adir", "afile", "bad.yaml", "notyaml.yaml", ""):
        add(f"world {w!r}", "simulate", "--world", w, "--out", "new")
    add("missing task", "simulate", "--task", "missing.yaml")
    add("task a folder", "simulate", "--task", "adir")
    add("out a file", "simulate", "--out", "afile")
    add("out under a file", "simulate", "--out", "afile/sub")
    add("out deep under a file", "simulate", "--out", "afile/a/b/c")
    add("out a run, no --force", "simulate", "--out", "run", "--experiences", "3")
    add("out a folder with no run", "simulate", "--out", "full", "--experiences", "3")
    add("out a folder with no run, --force", "simulate", "--out", "full", "--force")
    if hasattr(os, "geteuid") and os.geteuid() != 0:  # root writes into read-only folders
        add("out in a read-only folder", "simulate", "--out", "rodir/run")
        add("out in a read-only folder", "learn-conditions", "run", "--out", "rodir/c.yaml")
    add("out the current folder", "simulate", "--out", ".")
    add("out empty", "simulate", "--out", "")
    add("unknown option", "simulate", f"--{word}")
    # learn-conditions
    add("no logs", "learn-conditions")
    add("missing log", "learn-conditions", "missing.mcap")
    add("log a folder with no run", "learn-conditions", "adir")
    add("log not MCAP", "learn-conditions", "afile")
    add("log empty", "learn-conditions", "")
    add("out a folder", "learn-conditions", "run", "--out", "adir")
    add("out under a file", "learn-conditions", "run", "--out", "afile/c.yaml")
    add("conditions exist, no --force", "learn-conditions", "learned")
    add("out exists, no --force", "learn-conditions", "run", "--out", "learned/conditions.yaml")
    for v in _numbers(rng):
        add("bad seed", "learn-conditions", "run", "--seed", v)
    add("missing GA config", "learn-conditions", "run", "--ga", "missing.yaml")
    add("GA config a folder", "learn-conditions", "run", "--ga", "adir")
    add("GA config not YAML", "learn-conditions", "run", "--ga", "notyaml.yaml")
    add("GA config empty", "learn-conditions", "run", "--ga", "empty.yaml")
    add("same log twice", "learn-conditions", "run", "run")
    add("same log twice, as folder and file", "learn-conditions", "run", "run/experiences.mcap")
    add("same log twice, as copies", "learn-conditions", "run", "learned")
    # train-policy
    rep = ["--representation", "expert"]
    for r in (word, "", "discretized:0", f"discretized:-{rng.randint(1, 99)}", "discretized:abc",
              "discretized:inf", "discretized:nan", "discretized:", "discretized:1e308",
              "discretized:1e-300"):
        add(f"representation {r!r}", "train-policy", "--representation", r, "--out", "new")
    add("acquired, no conditions", "train-policy", "--representation", "acquired")
    for c in ("missing.yaml", "adir", "afile", "notyaml.yaml"):
        add(f"conditions {c!r}", "train-policy", "--conditions", c, "--out", "new")
    for v in _numbers(rng):
        add("bad experiences", "train-policy", *rep, "--experiences", v, "--out", "new")
        add("bad seed", "train-policy", *rep, "--seed", v, "--out", "new")
    add("out a file", "train-policy", *rep, "--out", "afile")
    add("out under a file", "train-policy", *rep, "--out", "afile/sub")
    add("out a run, no --force", "train-policy", *rep, "--out", "run", "--experiences", "3")
    add("out a folder with no run, --force", "train-policy", *rep, "--out", "full", "--force")
    add("missing world", "train-policy", *rep, "--world", "missing.yaml")
    add("bad task", "train-policy", *rep, "--task", "bad.yaml")
    # replay
    for r in ("missing", "afile", "adir", ""):
        add(f"run {r!r}", "replay", r)
    add("out a folder", "replay", "run", "--out", "adir")
    add("out a folder named .rrd", "replay", "run", "--out", "adir.rrd/")
    add("out under a file", "replay", "run", "--out", "afile/x.rrd")
    add("out not .rrd", "replay", "run", "--out", "run/x.txt")
    add("out an existing file", "replay", "run", "--out", "afile")
    add("replay.rrd exists, no --force", "replay", "replayed")
    for spec in ("", "a", "3-1", "-1", "1,,2", "0-1e9", "0-" + HUGE, HUGE,
                 f"{rng.randint(10**6, 10**7)}-200000000", "1," * 5000 + "2"):
        add(f"episodes {spec[:20]!r}", "replay", "run", "--episodes", spec)
    for url in ("", "ftp://example.org", "127.0.0.1:99999", "not a url", "local host:9876"):
        add(f"connect {url!r}", "replay", "run", "--connect", url)
    # experiment
    for v in _numbers(rng):
        add("bad seeds", "experiment", "--seeds", v, "--out", "new")
        add("bad workers", "experiment", "--workers", v, "--out", "new")
    add("seeds 0", "experiment", "--seeds", "0")
    add("unknown backend", "experiment", "--backend", word)
    for c in ("missing.yaml", "adir", "notyaml.yaml", "afile", "bad.yaml"):
        add(f"config {c!r}", "experiment", c, "--out", "new")
    add("out a file", "experiment", "--out", "afile")
    add("out under a file", "experiment", "--out", "afile/sub")
    add("out a run folder", "experiment", "--out", "run", "--seeds", "1")
    add("out a folder with no experiment", "experiment", "--out", "full", "--seeds", "1")
    for name in TASK_NAMES:  # must not write outside --out (nor anywhere)
        add(f"task named {TASK_NAMES[name]!r}", "experiment", f"exp-{name}.yaml", "--out", "new")
    add("tasks named '' and '.' (one job folder)", "experiment", "exp-collide.yaml", "--out",
        "new")
    add("tasks named Forage and forage (one folder on macOS)", "experiment", "exp-case.yaml",
        "--out", "new")
    # an output that cannot be made: the error names the argument, not a hidden temporary
    add("out in /proc", "simulate", "--out", "/proc/afford-x", "--experiences", "3")
    add("out in /proc", "learn-conditions", "run", "--out", "/proc/afford-c.yaml")
    add("out in /proc", "replay", "run", "--out", "/proc/afford-x.rrd")
    add("out in /proc", "train-policy", *rep, "--out", "/proc/afford-x", "--experiences", "3")
    add("empty world config", "simulate", "--world", "empty.yaml", "--out", "new")
    # report
    for d in ("missing", "afile", "adir", "run", ""):
        add(f"report {d!r}", "report", d)
    # config
    for name in (word, "", "../../../etc/passwd", "/etc/passwd"):
        add(f"config show {name!r}", "config", "show", name)
    add("unknown config command", "config", word)
    add("unknown command", word)
    return out


def sample(all_cases: list[Case], rng: random.Random, per_command: int = 4) -> list[Case]:
    """``per_command`` cases of every command (seeded)."""
    by: dict[str, list[Case]] = {}
    for c in all_cases:
        by.setdefault(c[0][0] if c[0] else "", []).append(c)
    picked: list[Case] = []
    for _, group in sorted(by.items()):
        picked += rng.sample(group, min(per_command, len(group)))
    return picked


# ---------------------------------------------------------------------------------------------
# Running and classifying
# ---------------------------------------------------------------------------------------------
def make_base(root: Path) -> Path:
    """The work folder every case starts from (a copy of it)."""
    base = root / "base"
    base.mkdir()
    (base / "afile").write_text("x\n")
    (base / "adir").mkdir()
    (base / "rodir").mkdir(mode=0o555)  # used only when not root (see cases)
    (base / "full").mkdir()
    (base / "full" / "notes.txt").write_text("not a run\n")
    (base / "bad.yaml").write_text("robot:\n  radius: -1\n")
    (base / "notyaml.yaml").write_text("a: [1, 2\n  b: }\n")
    (base / "empty.yaml").write_text("# nothing but a comment\n")
    _experiments(base)
    r = subprocess.run([*_afford(), "simulate", "--experiences", "12", "--seed", "1",
                        "--out", "run"], cwd=base, env=_env(), capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    for name, extra in (("learned", "conditions.yaml"), ("replayed", "replay.rrd")):
        shutil.copytree(base / "run", base / name)
        (base / name / extra).write_text("# made by the test\n")
    return base


def _experiments(base: Path) -> None:
    """Tiny experiment configs over tasks whose names are not folder names (exp-NAME.yaml)."""
    import yaml

    configs = Path(__file__).resolve().parent.parent / "configs"
    task = yaml.safe_load((configs / "tasks" / "forage.yaml").read_text())
    task["learning"]["experiences"] = 5
    task["evaluation"] = {"every": 5, "episodes": 2, "seed": 1000000}

    def write(stem: str, names: list[str]) -> None:
        files = []
        for i, n in enumerate(names):
            (base / f"task-{stem}-{i}.yaml").write_text(yaml.safe_dump({**task, "name": n}))
            files.append(f"task-{stem}-{i}.yaml")
        (base / f"exp-{stem}.yaml").write_text(yaml.safe_dump({
            "name": stem, "world": str(configs / "world" / "foraging.yaml"),
            "conditions": str(configs / "conditions.yaml"),
            "exploration": {"experiences": 60, "seed": 0, "task": str(configs / "tasks" /
                                                                       "forage-explore.yaml")},
            "figure1": {"enabled": False}, "tasks": files, "reference": {},
            "representations": ["expert"], "seeds": 1}))

    for stem, name in TASK_NAMES.items():
        write(stem, [name])
    write("collide", ["", "."])
    write("case", ["Forage", "forage"])
    write("ok", ["tiny"])  # a valid one


def listing(root: Path) -> list[tuple[str, str]]:
    """Every entry under ``root`` (hidden ones too) with its file size and mtime."""
    out = []
    for p in sorted(root.rglob("*")):
        st = p.lstat()
        out.append((p.relative_to(root).as_posix(),
                    "dir" if p.is_dir() else f"{st.st_size}@{st.st_mtime_ns}"))
    return out


@dataclass
class Outcome:
    args: list[str]
    why: str
    outcome: str
    detail: str


def classify(rc: int | None, output: str, same_disk: bool) -> str:
    if rc is None:
        return "hang"
    if "Traceback" in output:
        return "traceback"
    if not same_disk:
        return "half-made folder"
    if rc == 0:
        return "silent run"
    lines = [ln for ln in output.splitlines() if ln.strip()]
    if rc == 2 and len(lines) == 1 and lines[0].startswith("error: "):
        return "clear error"
    return "unclear error"


def run_case(base: Path, case: Case, timeout: float = TIMEOUT) -> Outcome:
    args, why = case
    with tempfile.TemporaryDirectory(prefix="afford-fuzz-") as d:
        work = Path(d) / "work"
        shutil.copytree(base, work, symlinks=True)
        before = listing(Path(d))  # the folder above too: '../X' must not appear there
        try:
            r = subprocess.run([*_afford(), *args], cwd=work, env=_env(), capture_output=True,
                               text=True, timeout=timeout, stdin=subprocess.DEVNULL)
            rc: int | None = r.returncode
            output = (r.stdout + r.stderr).strip()
        except subprocess.TimeoutExpired as e:
            rc, output = None, str(e)
        after = listing(Path(d))
    for q in OUTSIDE:
        if q.exists():
            shutil.rmtree(q, ignore_errors=True)
            after.append((str(q), "outside the work folder"))
    kind = classify(rc, output, before == after)
    must = MUST_NAME.get(why)
    if kind == "clear error" and must is not None and (must not in output or ".tmp-" in output):
        kind = "unclear error"
    detail = output.splitlines()[-1] if output else ""
    if before != after:
        gone, new = set(before) - set(after), set(after) - set(before)
        detail = f"disk changed: -{sorted(gone)[:3]} +{sorted(new)[:3]}; " + detail
    return Outcome(args, why, kind, f"rc={rc}: {detail}"[:300])


def run_all(base: Path, todo: list[Case], workers: int = 2) -> list[Outcome]:
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(lambda c: run_case(base, c), todo))


def table(outcomes: list[Outcome]) -> str:
    n = Counter(o.outcome for o in outcomes)
    rows = [f"{'outcome':<18} {'cases':>5}"] + [f"{c:<18} {n[c]:>5}" for c in CLASSES]
    rows.append(f"{'total':<18} {len(outcomes):>5}")
    return "\n".join(rows)


def report(outcomes: list[Outcome]) -> str:
    bad = [o for o in outcomes if o.outcome != "clear error"]
    lines = [table(outcomes)] + [f"{o.outcome}: afford {' '.join(repr(a) for a in o.args)} "
                                 f"({o.why}) -> {o.detail}" for o in bad]
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# Tests
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def base(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_base(tmp_path_factory.mktemp("fuzz"))


def _check(outcomes: list[Outcome]) -> None:
    print("\n" + report(outcomes))
    assert all(o.outcome == "clear error" for o in outcomes), report(outcomes)


def test_bad_arguments_sample(base: Path) -> None:
    """A seeded sample covering every command: each a one-line error that touches nothing."""
    rng = random.Random(SEED)
    todo = sample(cases(rng), rng)
    assert len({c[0][0] for c in todo if c[0]}) >= 7  # every command
    _check(run_all(base, todo))


#: The cases of issue 20 (section 3) that got through before: run by the default suite.
KNOWN = ("GA config empty", "empty world config", "same log twice", "task named", "tasks named",
         "out in /proc", "representation 'discretized:1e308'",
         "representation 'discretized:1e-300'", "connect 'not a url'", "connect 'local host")


def test_known_bad_arguments(base: Path) -> None:
    """Issue 20's bad inputs: a one-line error naming the argument, nothing written anywhere
    (an experiment whose task is named '../../../../X' wrote a whole run outside --out)."""
    todo = [c for c in cases(random.Random(SEED)) if c[1].startswith(KNOWN)]
    assert len(todo) >= 20
    _check(run_all(base, todo))


@pytest.mark.slow
@pytest.mark.parametrize("seed", [SEED, SEED + 1])
def test_bad_arguments_all(base: Path, seed: int) -> None:
    _check(run_all(base, cases(random.Random(seed))))


def test_the_classes() -> None:
    assert classify(None, "", True) == "hang"
    assert classify(1, "Traceback (most recent call last):", True) == "traceback"
    assert classify(2, "error: x", False) == "half-made folder"
    assert classify(0, "done", True) == "silent run"
    assert classify(2, "Usage: afford\nError: x", True) == "unclear error"
    assert classify(2, "error: --seed: expected an integer >= 0, got -1", True) == "clear error"


if __name__ == "__main__":  # the table of every case, for a report
    with tempfile.TemporaryDirectory() as d:
        b = make_base(Path(d))
        everything = cases(random.Random(int(sys.argv[1]) if len(sys.argv) > 1 else SEED))
        print(report(run_all(b, everything)))


# ---------------------------------------------------------------------------------------------
# A full disk (issue 20: a traceback, or a replay that never exits) and races over one output
# ---------------------------------------------------------------------------------------------
#: Commands that write a growing output, run against a full disk; {out} is the output path.
FULL_DISK = (
    ("simulate", ["simulate", "--experiences", "400", "--out", "{out}"]),
    ("replay", ["replay", "run", "--out", "{out}.rrd"]),
    ("train-policy", ["train-policy", "--representation", "expert", "--experiences", "200",
                      "--out", "{out}"]),
)


def _full_disk_case(base: Path, args: list[str], out: str, limit: Any = None,
                    timeout: float = TIMEOUT) -> tuple[int | None, str, list[tuple[str, str]]]:
    """Run ``args`` in a copy of ``base`` (output ``out``): (exit status, output, what the
    run left in the work folder beside the copy's own files)."""
    with tempfile.TemporaryDirectory(prefix="afford-full-") as d:
        work = Path(d) / "work"
        shutil.copytree(base, work, symlinks=True)
        before = set(listing(work))
        try:
            r = subprocess.run([*_afford(), *[a.format(out=out) for a in args]], cwd=work,
                               env=_env(), capture_output=True, text=True, timeout=timeout,
                               stdin=subprocess.DEVNULL, preexec_fn=limit)
            rc: int | None = r.returncode
            output = (r.stdout + r.stderr).strip()
        except subprocess.TimeoutExpired as e:
            rc, output = None, str(e)
        left = sorted(set(listing(work)) - before)
    return rc, output, left


def _one_line_naming(rc: int | None, output: str, left: list[tuple[str, str]], name: str,
                     why: str) -> None:
    lines = [ln for ln in output.splitlines() if ln.strip()]
    assert rc == 1, (rc, output[-2000:])  # an OSError: exit status 1 (afford.cli)
    assert "Traceback" not in output and len(lines) == 1, output[-2000:]
    assert lines[0].startswith(f"error: {name}") and why in lines[0], lines[0]
    assert ".tmp-" not in lines[0], lines[0]  # the argument, not the hidden temporary folder
    left_files = [p for p, kind in left if kind != "dir" or not p.endswith(("small",))]
    assert not left_files, left_files  # nothing half-made


@pytest.mark.skipif(not hasattr(os, "fork") or sys.platform == "win32",
                    reason="needs POSIX resource limits (ulimit -f)")
@pytest.mark.parametrize("kib", [16, 64])
@pytest.mark.parametrize("name,args", FULL_DISK, ids=[n for n, _ in FULL_DISK])
def test_file_size_limit(base: Path, name: str, args: list[str], kib: int) -> None:
    """Under ``ulimit -f`` (16 or 64 KiB) a command whose output outgrows it ends with one line
    naming the output and exit status 1, within the timeout; nothing is left (replay ended in
    ``RuntimeError: Flush timed out`` / ``File-writer thread shut down prematurely``)."""
    import resource

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (kib * 1024, kib * 1024))

    rc, output, left = _full_disk_case(base, args, "big", limit)
    shown = "big.rrd" if name == "replay" else "big"
    _one_line_naming(rc, output, left, shown, "File too large")


def _mount_tmpfs(where: Path, size: str) -> bool:
    if sys.platform != "linux" or os.geteuid() != 0 or shutil.which("mount") is None:
        return False
    where.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
                       capture_output=True, text=True)
    return r.returncode == 0


@pytest.fixture
def small_fs(base: Path) -> Any:
    """A 96 KiB tmpfs at ``base/small`` (root on Linux only; the test is skipped otherwise),
    unmounted afterwards."""
    where = base / "small"
    if not _mount_tmpfs(where, "96k"):
        if where.exists():
            where.rmdir()
        pytest.skip("a small file system needs root and mount -t tmpfs (Linux)")
    try:
        yield where
    finally:
        subprocess.run(["umount", str(where)], capture_output=True)
        where.rmdir()


@pytest.mark.parametrize("name,args", FULL_DISK, ids=[n for n, _ in FULL_DISK])
def test_full_file_system(base: Path, small_fs: Path, name: str, args: list[str]) -> None:
    """On a full small file system each command ends, with one line naming the output, and
    leaves nothing on it (replay printed the flush traceback after 10 s and never exited)."""
    with tempfile.TemporaryDirectory(prefix="afford-full-") as d:
        work = Path(d) / "work"
        shutil.copytree(base, work, symlinks=True, ignore=shutil.ignore_patterns("small"))
        out = f"{small_fs}/big"
        try:
            r = subprocess.run([*_afford(), *[a.format(out=out) for a in args]], cwd=work,
                               env=_env(), capture_output=True, text=True, timeout=TIMEOUT,
                               stdin=subprocess.DEVNULL)
            rc: int | None = r.returncode
            output = (r.stdout + r.stderr).strip()
        except subprocess.TimeoutExpired as e:
            rc, output = None, str(e)
    left = [(p.name, "file") for p in small_fs.iterdir()]
    shown = f"{out}.rrd" if name == "replay" else out
    _one_line_naming(rc, output, left, shown, "No space left on device")


def test_two_outputs_into_one_file(tmp_path: Path) -> None:
    """Two runs writing one output file (two ``afford replay --out X.rrd``): the one that
    finishes second no longer replaces the first one's file with its own while both report
    success; it fails with one line, and keeps its file in its temporary folder."""
    from afford.errors import AffordError
    from afford.runs import staged_files

    out = tmp_path / "shared.rrd"
    with pytest.raises(AffordError, match=r"shared\.rrd: written by another run while this one "
                                          r"ran; the new files are kept in .*\.shared\.rrd\.tmp-"):
        with staged_files(out) as tmp:
            (tmp / out.name).write_text("second\n")
            out.write_text("first\n")  # the other run finished meanwhile
    assert out.read_text() == "first\n"  # nothing lost
    with staged_files(out, force=True) as tmp:  # with --force, replacing is asked for
        (tmp / out.name).write_text("forced\n")
    assert out.read_text() == "forced\n"


@pytest.mark.skipif(os.name != "posix", reason="the folder lock is flock (POSIX)")
def test_second_experiment_in_one_folder(base: Path, tmp_path: Path) -> None:
    """While an ``afford experiment`` writes into a folder, a second one into the same folder
    fails at once with one line, and writes nothing (its failed jobs wrote error.txt into the
    first one's job folders)."""
    import fcntl

    out = tmp_path / "exp"
    out.mkdir()
    with open(out / ".afford.lock", "w") as lock:  # the first run, as it holds the folder
        fcntl.flock(lock, fcntl.LOCK_EX)  # (afford.runs.folder_lock)
        lock.write(f"{os.getpid()}\n")
        lock.flush()
        before = listing(tmp_path)
        r = subprocess.run([*_afford(), "experiment", str(base / "exp-ok.yaml"), "--out",
                            str(out)], cwd=tmp_path, env=_env(), capture_output=True,
                           text=True, timeout=TIMEOUT * 3, stdin=subprocess.DEVNULL)
        assert listing(tmp_path) == before
    lines = [ln for ln in (r.stdout + r.stderr).splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1, r.stdout + r.stderr
    assert lines[0].startswith(f"error: {out}: another afford experiment is writing into this "
                               f"folder (pid {os.getpid()})"), lines[0]


@pytest.mark.slow
@pytest.mark.skipif(os.name != "posix", reason="the folder lock is flock (POSIX)")
def test_two_experiments_in_one_folder(base: Path, tmp_path: Path) -> None:
    """Two real ``afford experiment`` runs started into one folder: the second fails with one
    line, the first finishes, and no job folder holds an error.txt."""
    out = tmp_path / "exp"
    cmd = [*_afford(), "experiment", str(base / "exp-ok.yaml"), "--out", str(out)]
    first = subprocess.Popen(cmd, cwd=tmp_path, env=_env(), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + TIMEOUT
    while not (out / "experiment.yaml").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    second = subprocess.run(cmd, cwd=tmp_path, env=_env(), capture_output=True, text=True,
                            timeout=TIMEOUT * 3, stdin=subprocess.DEVNULL)
    out1, err1 = first.communicate(timeout=TIMEOUT * 5)
    assert first.returncode == 0, out1 + err1
    lines = [ln for ln in (second.stdout + second.stderr).splitlines() if ln.strip()]
    assert second.returncode == 2 and len(lines) == 1, second.stdout + second.stderr
    assert "another afford experiment is writing into this folder" in lines[0]
    assert not list(out.rglob("error.txt"))
