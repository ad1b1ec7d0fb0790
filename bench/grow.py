"""Benchmark: the rule learner sizes itself (issue 20 §2, last bullet).

The 20-bit multiplexer (4 address bits, 16 data bits) needs 16 rules of 5 tests; the default
``max_rules=10, max_tests=4`` cannot express it. Per seed, ONE default
``RuleListClassifier(random_state=seed).fit`` on 4000 random training inputs, scored on 5000
held-out ones, next to the same fit with growth off (``grow=0``): held-out accuracy, rules,
the sizes the fit grew to, and wall / CPU seconds of the fit (target: >= 99% within 60 s).

Run: ``python bench/grow.py [--seeds 0 1 2] [--train 4000] [--held-out 5000] [--k 4]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from afford.conditions.estimator import RuleListClassifier  # noqa: E402


def multiplexer(k: int, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``n`` random inputs of the (k + 2^k)-bit multiplexer and its outputs."""
    X = rng.integers(0, 2, size=(n, k + 2**k)).astype(float)
    addr = (X[:, :k] @ (2 ** np.arange(k)[::-1])).astype(int)
    return X, X[np.arange(n), k + addr].astype(int)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--train", type=int, default=4000)
    ap.add_argument("--held-out", type=int, default=5000)
    ap.add_argument("--k", type=int, default=4, help="address bits (4: the 20-bit one)")
    a = ap.parse_args()
    bits = a.k + 2**a.k
    table = Table(title=f"{bits}-bit multiplexer: one fit per seed, {a.train} training / "
                        f"{a.held_out} held-out inputs")
    for col in ("seed", "grow", "held-out acc", "rules", "grew to (rules, tests)", "wall s",
                "CPU s"):
        table.add_column(col, justify="right")
    for seed in a.seeds:
        rng = np.random.default_rng(seed)
        X, y = multiplexer(a.k, a.train, rng)
        Xh, yh = multiplexer(a.k, a.held_out, rng)
        for grow in (RuleListClassifier().grow, 0):
            t0, c0 = time.perf_counter(), time.process_time()
            clf = RuleListClassifier(random_state=seed, grow=grow).fit(X, y)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            table.add_row(str(seed), str(grow), f"{100 * clf.score(Xh, yh):.1f}%",
                          str(clf.rule_list_.n_rules), f"{clf.max_rules_}, {clf.max_tests_}",
                          f"{wall:.1f}", f"{cpu:.1f}")
    Console(width=120).print(table)


if __name__ == "__main__":
    main()
