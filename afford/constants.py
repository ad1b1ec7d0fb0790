"""Bounds shared by the CLI, the config models and the stages: one definition each.

Imported by ``afford.cli`` at start-up, so this module imports nothing.
"""

from __future__ import annotations

#: Largest seed anywhere (a 64-bit signed integer; numpy's generators take any of them).
MAX_SEED = 2**63 - 1
#: Most seeds per (task, representation) of one experiment (shipped 5, --full 10).
MAX_SEEDS = 1000
#: Most experiences of one exploration log, `afford simulate --experiences` and an experiment's
#: exploration / sparse logs alike (~545 bytes of log each: ~5.4 GB at the bound; learn-conditions'
#: memory is bounded in the log, bench/memory.py).
MAX_LOG_EXPERIENCES = 10_000_000
#: Most task experiences of one train-policy run (a task's ``learning.experiences``; shipped
#: 300-1000).
MAX_TASK_EXPERIENCES = 100_000
