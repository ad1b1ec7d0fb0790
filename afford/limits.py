"""The size bounds that more than one entry point checks, in one place (no imports: the CLI
reads them before it imports numpy or a world).

``afford simulate --experiences`` and an experiment config's log sizes (``exploration``,
``sparse``, ``explorations[].experiences``, a task's ``exploration_experiences`` /
``figure1_experiences``) share :data:`MAX_LOG_EXPERIENCES`; ``train-policy --experiences`` and
an experiment's task experiences share :data:`MAX_TASK_EXPERIENCES`; ``--seeds`` and an
experiment's ``seeds`` share :data:`MAX_SEEDS`.
"""

from __future__ import annotations

#: Experiences of one exploration log: ~545 bytes each (5.4 GB at the bound; README, *Memory*),
#: and learn-conditions' memory is bounded in the log (bench/memory.py).
MAX_LOG_EXPERIENCES = 10_000_000
#: Task experiences of one train-policy run.
MAX_TASK_EXPERIENCES = 100_000
#: Seeds per (task, representation).
MAX_SEEDS = 1000
#: Largest seed (numpy's SeedSequence takes any non-negative int; this keeps it an int64).
MAX_SEED = 2**63 - 1
