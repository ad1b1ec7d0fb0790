"""A genetic algorithm that evolves rule lists (paper 2.1), started from covering rule lists.

The problem (genome, tests, labels, fitness and how "undetermined" is learned, paper 2.2) is in
``afford/conditions/problem.py``; refinement, pruning and the beam-search covering in
``afford/conditions/search.py``; the scikit-learn estimator in ``afford/conditions/estimator.py``.

Search (issue 14: a stronger search with the same readable output)
    1. Covering starts: for every class, a separate-and-conquer rule list built by beam search
       (search.py), polished. These and the empty list join random lists in every island.
    2. ``islands`` independent populations evolve side by side; every ``migrate_every``
       generations each island's best replaces the worst rule list of the next island (ring).
    3. A generation: elitism, the polished best (every ``refine_every`` generations), a share of
       fresh random lists, then children by tournament selection, one-point crossover of rule
       lists or rule-level (uniform) crossover, and mutation: threshold moves, operator flips,
       test replacement / insertion / removal, rule insertion / removal / swap, and *targeted
       covering*: a beam-searched rule for one misclassified sample, inserted in front of the
       region that misclassifies it.
    4. Stopping on a plateau: the search ends when the best fitness over all islands has not
       risen for ``patience`` generations (``generations`` is only an upper bound); the best
       rule list is polished once more.

All randomness comes from the ``numpy.random.Generator`` passed in: the same seed gives the same
rules.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from afford.conditions.features import FeatureSpace
from afford.conditions.gaconfig import GAConfig
from afford.conditions.problem import Genome, Problem, canon_rule, is_relational, to_test
from afford.conditions.rules import UNDETERMINED, Rule, RuleList
from afford.conditions.search import cover_list, polish, prune, targeted_cover

# -- variation operators -----------------------------------------------------------------------

def _tournament(fits: np.ndarray, k: int, rng: np.random.Generator) -> int:
    idx = rng.integers(fits.size, size=k)
    return int(idx[np.argmax(fits[idx])])


def _crossover(a: Genome, b: Genome, max_rules: int, rng: np.random.Generator) -> Genome:
    """One-point crossover of two rule lists: a head of ``a`` then a tail of ``b``."""
    i = int(rng.integers(len(a) + 1))
    j = int(rng.integers(len(b) + 1))
    return (a[:i] + b[j:])[:max_rules]


def _rule_crossover(a: Genome, b: Genome, max_rules: int, rng: np.random.Generator) -> Genome:
    """Rule-level (uniform) crossover: each rule of either parent is inherited with probability
    1/2, at its relative position in its parent's list, so both orders are kept."""
    keyed = [((i + 0.5) / len(a), 0, r) for i, r in enumerate(a) if rng.random() < 0.5]
    keyed += [((i + 0.5) / len(b), 1, r) for i, r in enumerate(b) if rng.random() < 0.5]
    keyed.sort(key=lambda t: (t[0], t[1]))
    return tuple(dict.fromkeys(r for _, _, r in keyed))[:max_rules]


def _mutate(p: Problem, g: Genome) -> Genome:
    rng = p.rng
    cfg = p.cfg
    rules = [list(r) for r in g]
    op = int(rng.integers(10))
    n_tests = sum(len(r) for r in rules)
    if not rules or op == 0:  # insert a random rule
        if len(rules) < cfg.max_rules:
            r = p.random_rule()
            if r:
                rules.insert(int(rng.integers(len(rules) + 1)), list(r))
    elif op == 1 and p.n:  # cover a misclassified sample with a new rule in front of its region
        if cfg.beam:
            return targeted_cover(p, g, max(2, cfg.beam // 2))
        fit, labels = p.evaluate(g)
        reg = p.assignment(g)
        lab = np.asarray(labels)[reg]
        wrong = np.flatnonzero((lab != p.y) & (lab != p.U))
        if wrong.size and len(rules) < cfg.max_rules:
            s = int(wrong[rng.integers(wrong.size)])
            pos = int(rng.integers(int(reg[s]) + 1))
            if rng.random() < 0.5:
                r = p.covering_rule(s)
            else:
                free = p.ones
                for q in g[:pos]:
                    free = free & ~p.rule_mask(q)
                r = p.grow_rule(s, free)
            if r:
                rules.insert(pos, list(r))
    elif op == 2:  # remove a rule
        del rules[int(rng.integers(len(rules)))]
    elif op == 3 and len(rules) >= 2:  # swap two rules
        i, j = rng.choice(len(rules), size=2, replace=False)
        rules[i], rules[j] = rules[j], rules[i]
    elif op == 4:  # add a test to a rule
        r = rules[int(rng.integers(len(rules)))]
        if len(r) < cfg.max_tests:
            t = p.random_test()
            if t is not None:
                r.append(t)
    elif op == 5 and n_tests:  # remove a test
        r = rules[int(rng.integers(len(rules)))]
        if r:
            del r[int(rng.integers(len(r)))]
    elif op == 6 and n_tests:  # replace a test
        r = rules[int(rng.integers(len(rules)))]
        t = p.random_test()
        if r and t is not None:
            r[int(rng.integers(len(r)))] = t
    elif n_tests:  # ops 7-9: move a threshold / flip an operator / change a category
        r = rules[int(rng.integers(len(rules)))]
        if r:
            k = int(rng.integers(len(r)))
            f, o, v = r[k]
            kind = p.kinds[f]
            if is_relational(r[k]):  # flip the comparison
                o = {"r<=": "r>", "r>": "r<=", "r==": "r!=", "r!=": "r=="}[o]
            elif kind == "num":
                mids = p.mids[f]
                if op == 8:
                    o = ">" if o == "<=" else "<="
                else:
                    i = int(np.searchsorted(mids, v))
                    step = int(rng.geometric(0.15)) * (1 if rng.random() < 0.5 else -1)
                    v = float(mids[int(np.clip(i + step, 0, mids.size - 1))])
            elif kind == "bool":
                v = 1.0 - v
            else:
                if op == 8:
                    o = "!=" if o == "==" else "=="
                else:
                    vals = p.values[f]
                    v = float(vals[rng.integers(vals.size)])
            r[k] = (f, o, v)
    out = tuple(canon_rule(r) for r in rules)
    return tuple(r for r in out if r)


# -- the search --------------------------------------------------------------------------------

@dataclass
class GAResult:
    """The evolved rule list with its training fitness and the search's progress."""

    rule_list: RuleList
    fitness: float
    generations: int
    history: list[float]  # best fitness after each generation


def evolve(X: np.ndarray, y: Sequence[Any] | np.ndarray, config: GAConfig,
           rng: np.random.Generator, *, space: FeatureSpace | None = None, tau: float = 0.5,
           classes: Sequence[Any] | None = None,
           undetermined_label: Any = UNDETERMINED) -> GAResult:
    """Evolve a rule list predicting ``y`` from the feature matrix ``X`` (paper 2.1-2.2).

    ``classes`` fixes the class labels and their order (default: sorted distinct ``y``);
    regions whose majority share is below ``tau`` get ``undetermined_label``.
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng: expected a numpy.random.Generator, got {type(rng).__name__}")
    if not 0.5 <= tau <= 1.0:
        raise ValueError(f"tau: expected a purity threshold in [0.5, 1], got {tau}")
    X = np.asarray(X, dtype=np.float64)
    if X.ndim != 2:
        raise ValueError(f"X: expected a 2-D matrix, got shape {X.shape}")
    space = space or FeatureSpace.generic(X.shape[1])
    if space.dim != X.shape[1]:
        raise ValueError(f"X: expected {space.dim} columns, got {X.shape[1]}")
    y_list = list(y.tolist() if isinstance(y, np.ndarray) else y)
    if len(y_list) != X.shape[0]:
        raise ValueError(f"y: expected {X.shape[0]} labels (one per row), got {len(y_list)}")
    if classes is None:
        classes = sorted(set(y_list), key=lambda v: (str(type(v)), v))
    classes = list(classes)
    index = {c: i for i, c in enumerate(classes)}
    try:
        yi = np.array([index[v] for v in y_list], dtype=np.int64)
    except KeyError as e:
        raise ValueError(f"y: label {e.args[0]!r} not in classes {classes}") from None

    def to_rule_list(g: Genome, labels: tuple[int, ...]) -> RuleList:
        def lab(i: int) -> Any:
            return undetermined_label if i == len(classes) else classes[i]

        rules = tuple(
            Rule(tuple(to_test(space, t) for t in r), lab(labels[j]))
            for j, r in enumerate(g)
        )
        return RuleList(rules, lab(labels[-1]), space)

    if X.shape[0] == 0 or not classes:
        default = undetermined_label if tau > 0.5 or not classes else classes[0]
        return GAResult(RuleList((), default, space), 0.0, 0, [])

    p = Problem(X, yi, len(classes), space, config, tau, rng)
    best, _, gen, history = _search(p)
    final = _final(p, best)
    fit, labels = p.evaluate(final)
    return GAResult(to_rule_list(final, labels), fit, gen, history)


def _final(p: Problem, polished: Genome) -> Genome:
    """The rule list :func:`evolve` returns, with its guarantees (issue 21):

    - its fitness is at least the empty list's, the polished best's and the best evaluated
      list's (with ``significance > 0``: the best evaluated list once polished, since the
      significance rule deliberately gives up training fitness for a boolean test);
    - pruning is the last step, so no rule or test can be removed without lowering the
      fitness, and in particular no rule's removal leaves every training prediction as it is
      (such a removal keeps the data term and saves the rule's penalty)."""

    def fitness(g: Genome) -> float:
        return p.evaluate(g)[0]

    cands = [polished, ()]
    seen = p.best_seen
    if fitness(seen) > fitness(polished) + 1e-12:
        cands.append(polish(p, seen))
        if p.cfg.significance <= 0:
            cands.append(seen)
    final = max(cands, key=fitness)  # the first of equals: the polished best
    if final and len(final[-1]) == 1 and p.kinds[final[-1][0][0]] == "bool" \
            and final[-1][0][2] == 0.0:
        # "...; !b -> l1; otherwise -> l2" reads better as "...; b -> l2; otherwise -> l1"
        # (the same fitness unless b is missing somewhere: then it stays)
        f = final[-1][0][0]
        flipped = final[:-1] + (((f, "==", 1.0),),)
        if fitness(flipped) >= fitness(final) - 1e-12:
            final = flipped
    return prune(p, final)


def _search(p: Problem) -> tuple[Genome, float, int, list[float]]:
    """Islands of GA populations started from covering lists; the polished best rule list."""
    cfg = p.cfg
    starts: list[Genome] = [()]
    if cfg.beam and p.n:
        for c in range(p.K):
            if np.any(p.ymask[c]):
                starts.append(polish(p, cover_list(p, c, cfg.beam)))
    starts = list(dict.fromkeys(starts))
    pops: list[list[Genome]] = []
    for _ in range(cfg.islands):
        pop = starts[: cfg.population]
        pop += [p.random_genome() for _ in range(cfg.population - len(pop))]
        pops.append(pop)
    fits = [np.array([p.evaluate(g)[0] for g in pop]) for pop in pops]
    best, best_fit = (), -np.inf
    for pop, fit in zip(pops, fits, strict=True):
        i = int(np.argmax(fit))
        if fit[i] > best_fit:
            best, best_fit = pop[i], float(fit[i])
    history: list[float] = []
    stale = 0
    gen = 0
    done: dict[Genome, Genome] = {}  # best -> polished (polishing is deterministic)
    for gen in range(1, cfg.generations + 1):
        polished = None
        if cfg.refine_every and gen % cfg.refine_every == 0:
            polished = done.get(best)
            if polished is None:
                polished = done[best] = polish(p, best)
        for k in range(cfg.islands):
            pops[k], fits[k] = _generation(p, pops[k], fits[k], polished)
        if cfg.islands > 1 and gen % cfg.migrate_every == 0:
            tops = [pops[k][int(np.argmax(fits[k]))] for k in range(cfg.islands)]
            for k in range(cfg.islands):
                w = int(np.argmin(fits[k]))
                pops[k][w] = tops[k - 1]
                fits[k][w] = p.evaluate(tops[k - 1])[0]
        improved = False
        for pop, fit in zip(pops, fits, strict=True):
            i = int(np.argmax(fit))
            if fit[i] > best_fit + 1e-12:
                best, best_fit, improved = pop[i], float(fit[i]), True
        stale = 0 if improved else stale + 1
        history.append(best_fit)
        if stale >= cfg.patience:
            break
    final = polish(p, best)
    return final, p.evaluate(final)[0], gen, history


def _generation(p: Problem, pop: list[Genome], fits: np.ndarray,
                extra: Genome | None) -> tuple[list[Genome], np.ndarray]:
    """One generation of one island: elites, the polished best (if any), fresh random lists,
    then children by tournament selection, crossover (one-point or rule-level) and mutation."""
    cfg = p.cfg
    rng = p.rng
    order = np.argsort(-fits, kind="stable")
    new: list[Genome] = [pop[int(i)] for i in order[: cfg.elite]]
    if extra is not None:
        new.append(extra)
    new.extend(p.random_genome() for _ in range(int(round(cfg.random_share * cfg.population))))
    while len(new) < cfg.population:
        a = pop[_tournament(fits, cfg.tournament, rng)]
        if rng.random() < cfg.crossover:
            b = pop[_tournament(fits, cfg.tournament, rng)]
            rule_level = cfg.rule_crossover > 0 and rng.random() < cfg.rule_crossover
            child = (_rule_crossover if rule_level else _crossover)(a, b, cfg.max_rules, rng)
            if rng.random() < 0.5:
                child = _mutate(p, child)
        else:
            child = _mutate(p, a)
        new.append(child)
    new = new[: cfg.population]
    return new, np.array([p.evaluate(g)[0] for g in new])
