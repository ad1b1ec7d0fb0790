"""Benchmark of the noisy-boundary steps' numerics (afford/conditions/bands.py).

Prints the time per call of the binomial tail (McNemar's p-value of the significance pruning),
the binomial CDF (the purity test of undetermined readings) and the monotone (isotonic) fit of
the undetermined bands, for the sizes learn-conditions meets (a few to thousands of discordant
samples; hundreds to 100k readings along a feature), and one end-to-end pruning + band pass on
pick-like noisy data (5k samples). With ``--module FILE`` the functions come from that copy of
bands.py (e.g. ``git show main:afford/conditions/bands.py > bands_main.py``), to compare
two versions on one machine.

Usage::

    python bench/bands.py [--module FILE] [--repeat 5]
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np


def load(module: Path | None) -> ModuleType:
    if module is None:
        import afford.conditions.bands as bands

        return bands
    spec = importlib.util.spec_from_file_location("bands_under_test", module)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def per_call(fn: Callable[[], Any], calls: int, repeat: int) -> float:
    """The best of ``repeat`` runs of ``calls`` calls, in microseconds per call."""
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, time.perf_counter() - t)
    return best / calls * 1e6


def pick_data(n: int, noise: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """As tests/test_noise.py: success iff size <= 250 and distance <= 500; readings noisy."""
    size = rng.uniform(100, 400, n)
    dist = rng.uniform(0, 1000, n)
    y = np.where((size <= 250) & (dist <= 500), "success", "failure")
    X = np.column_stack([np.ones(n), size + rng.normal(0, noise / 2, n),
                         dist + rng.normal(0, noise, n), rng.uniform(0, 3000, n)])
    return X, y


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--module", type=Path, default=None)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    b = load(args.module)
    rng = np.random.default_rng(0)
    print(f"bands module: {b.__file__}")
    for n in (10, 100, 1000, 10000):
        a = int(0.6 * n)
        calls = max(20, 20000 // n)
        us = per_call(partial(b.binomial_tail, a, n), calls, args.repeat)
        print(f"binomial_tail(a={a}, n={n}): {us:10.1f} us")
        k = int(0.85 * n)
        us = per_call(partial(b.binomial_cdf, k, n, 0.9), calls, args.repeat)
        print(f"binomial_cdf(k={k}, n={n}, p=0.9): {us:10.1f} us")
    for n in (100, 1000, 10000, 100000):
        c = (rng.random(n) < np.linspace(0, 1, n)).astype(np.float64)
        w = rng.integers(1, 4, n).astype(np.float64)
        calls = max(3, 100000 // n)
        b.isotonic(c, w)  # warm-up (a first call may import)
        us = per_call(partial(b.isotonic, c, w), calls, args.repeat)
        print(f"isotonic(n={n}): {us:12.1f} us")
    from afford.conditions.features import Feature, FeatureSpace
    from afford.conditions.rules import Rule, RuleList, make_test

    space = FeatureSpace((Feature("visible", "bool"), Feature("size", "num"),
                          Feature("distance", "num"), Feature("min_sonar", "num")))
    X, y = pick_data(5000, 20.0, rng)
    rl = RuleList((Rule((make_test(space, 1, "<=", 250.0), make_test(space, 2, "<=", 500.0),
                         make_test(space, 3, ">", 5.0)), "success"),), "failure", space)

    def end_to_end() -> None:
        b.add_bands(b.prune_chance_tests(rl, X, y, 0.05, rules=True), X, y, 0.95, 2, "both")

    ms = per_call(end_to_end, 1, min(args.repeat, 3)) / 1e3
    print(f"prune_chance_tests + add_bands (5k samples): {ms:9.1f} ms")


if __name__ == "__main__":
    main()
