"""Regression guard: the memory of ``afford learn-conditions`` per experience (issue 20 §2).

The peak RSS of a child ``afford learn-conditions`` (its own ``ru_maxrss``, from ``os.wait4``)
on a 5000-experience random-exploration log, minus the peak on a 300-experience one (the
interpreter, imports and the fixed-size caches), per extra experience. Measured (load ~20):
7.7 KB per experience now, 31 KB before the logistic band's grid was computed in blocks (the
cause of 2.97 GB at 100k). The bound, 16 KB, is twice today's figure. 5000 rather than the
issue's 20 000 experiences keep the test at ~25 s; the 20k figures are ``bench/memory.py``'s
(README, *Memory*).
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

from conftest import EXPLORE, afford_command, cli_env

from afford.worlds.foraging.config import ForagingConfig

#: KB of peak RSS per experience above the small log's peak (twice the measured 7.7)
BOUND_KB_PER_EXPERIENCE = 16.0
SIZES = (300, 5000)


def peak_rss_mb(args: list[str]) -> float:
    """Peak RSS of one child process (its own, not the largest of all children so far)."""
    p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         env=cli_env())
    _, status, usage = os.wait4(p.pid, 0)
    assert p.stderr is not None
    err = p.stderr.read().decode(errors="replace")
    p.stderr.close()
    p.returncode = os.waitstatus_to_exitcode(status)
    assert p.returncode == 0, err[-2000:]
    return usage.ru_maxrss / 1024  # Linux: KB


def test_learn_conditions_memory_per_experience(tmp_path: Path, foraging: ForagingConfig) -> None:
    from afford.simulate import run_simulate

    peaks = {}
    for n in SIZES:
        run = tmp_path / f"sim-{n}"
        run_simulate(foraging, EXPLORE, run, experiences=n, seed=0, progress=False)
        peaks[n] = peak_rss_mb([*afford_command(), "learn-conditions", str(run), "--out",
                                str(tmp_path / f"c{n}.yaml")])
    per = (peaks[SIZES[1]] - peaks[SIZES[0]]) * 1024 / (SIZES[1] - SIZES[0])
    assert per <= BOUND_KB_PER_EXPERIENCE, \
        f"learn-conditions: {per:.1f} KB per experience (peaks {peaks} MB), expected <= " \
        f"{BOUND_KB_PER_EXPERIENCE}"
