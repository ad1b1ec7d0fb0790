"""The foraging world beside other Python threads (issue: ``afford simulate`` aborted or crashed
at a terminal, where rich's progress bar refreshes from a thread of its own).

pymunk frees each shape, body and constraint in a finalizer that first removes it from the
Chipmunk space it is still in. Every pymunk shape sits in a reference cycle, so those finalizers
run wherever the cyclic collector runs, in any thread that allocates. Measured before the fix
(gdb and faulthandler on the crashed runs): the progress bar's refresh thread, in a collection,
ran a body's finalizer that removed a shape from the episode's old space while the main thread
was emptying and freeing that very space (``cpSpace.c:507: !space->locked``, or exit 139).

The world therefore empties a space, on its own thread, before it lets go of it
(``Arena.empty_space``): no finalizer can then find its object in a space, so each touches only
its own memory, in whatever thread it runs.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pymunk._chipmunk import ffi, lib

from afford.worlds.foraging.arena import Arena
from afford.worlds.foraging.config import ForagingConfig
from afford.worlds.foraging.skills import run_action


def _in_a_space(obj: object) -> bool:
    """Whether the Chipmunk object behind a pymunk shape, body or constraint is in a space."""
    if hasattr(obj, "_shape"):
        return lib.cpShapeGetSpace(obj._shape) != ffi.NULL
    if hasattr(obj, "_body"):
        return lib.cpBodyGetSpace(obj._body) != ffi.NULL
    return lib.cpConstraintGetSpace(obj._constraint) != ffi.NULL


def test_reset_leaves_nothing_in_the_space_it_lets_go_of() -> None:
    """After a reset, no shape, body or constraint of the previous episode is in a space: a
    collection in any thread may free them at once, and their finalizers must not touch a
    space (fails on the code that crashed: the old space still held 17 shapes)."""
    world = Arena(ForagingConfig())
    rng = np.random.default_rng(3)
    for episode in range(6):
        world.reset(rng)
        for a in ("find", "goto", "pick", "find", "goto", "drop", "find", "goto", "pick"):
            run_action(world, a)
        old = world.space
        objects = [*old.constraints, *old.shapes, *old.bodies]
        assert len(objects) > 10
        world.reset(rng)
        assert not [o for o in objects if _in_a_space(o)], f"episode {episode}"
        assert not (old.shapes or old.bodies or old.constraints)


def test_a_collection_in_another_thread_beside_the_episodes() -> None:
    """300 short episodes while a second thread collects garbage in a loop (what a progress
    bar's refresh thread does, far more often): no abort, no crash, and the same outcomes as
    without the thread. A child process, so that a crash fails the test instead of ending it;
    on the code that crashed, 5 of 5 such children aborted (``!space->locked``)."""
    code = r"""
import gc, sys, threading
import numpy as np
from afford.worlds.foraging.arena import Arena
from afford.worlds.foraging.config import ForagingConfig
from afford.worlds.foraging.skills import run_action

def run(threaded):
    stop = threading.Event()
    def churn():
        while not stop.is_set():
            gc.collect(0)
    t = threading.Thread(target=churn, daemon=True)
    if threaded:
        t.start()
    world, rng, out = Arena(ForagingConfig()), np.random.default_rng(7), []
    try:
        for _ in range(300):
            out.append(world.reset(rng).holding)
            for a in rng.choice(["find", "goto", "pick", "drop"], size=2):
                out.append(run_action(world, str(a)).outcome)
    finally:
        stop.set()
    return out

assert run(True) == run(False)
print("ok")
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", (proc.returncode,
                                                                  proc.stderr[-2000:])


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("script") is None, reason="needs util-linux `script` (a pty)")
def test_simulate_in_a_terminal_runs_to_the_end(tmp_path: Path) -> None:
    """``afford simulate`` as a user at a shell runs it: in a pseudo-terminal, so that the live
    progress bar and its refresh thread are on. Two concurrent 300k runs (the machine loaded, as
    it is for a user with another job); before the fix 18 of 24 such terminal runs of 200k-1M
    died (and every one of 3 runs at 300k here), the earliest after 19 s. About 5 minutes on 2
    cores."""
    afford = Path(sys.executable).with_name("afford")
    runs = []
    for i in range(2):
        cmd = f"{afford} simulate --experiences 300000 --seed {i + 4} --out {tmp_path / f'run{i}'}"
        runs.append(subprocess.Popen(
            ["script", "-qefc", cmd, str(tmp_path / f"log{i}")], stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            env={**os.environ, "COLUMNS": "100"}))
    codes = [p.wait(timeout=1800) for p in runs]
    for i, code in enumerate(codes):
        tail = (tmp_path / f"log{i}").read_bytes()[-600:].decode(errors="replace")
        assert code == 0, (i, code, tail)
        assert (tmp_path / f"run{i}" / "experiences.mcap").stat().st_size > 0
        assert "experiences per second" in tail
