"""Local and constructive search over rule lists: exact threshold refinement, pruning,
specialisation, and beam-search covering (paper 2.1; issue 14's stronger search).

Constructive: separate-and-conquer
    :func:`cover_list` builds a rule list for one target class: a beam search over conjunctions
    (:func:`best_rule`) finds the rule with the best Laplace precision ``(pos + 1) / (n + 2)`` of
    the target class on the samples no earlier rule covers; it is appended, its samples are
    removed, and the loop goes on while the list fitness rises. The GA starts from these lists
    (one per class) and :func:`best_rule` restricted to one misclassified sample is its
    "targeted covering" mutation. A beam (rather than greedy growth) matters on problems like
    the multiplexer, where no single test of a good rule stands out on its own.

Local: refinement, pruning, specialisation
    The best rule list is improved by an exact local refinement of each numeric threshold (moved
    to the best midpoint of the samples that reach its rule, all other tests fixed), greedy
    specialisation (the one added test that raises the fitness most) and pruning (tests and rules
    are removed while the fitness does not drop). Refinement puts learned thresholds into the
    gap between the nearest samples on either side of the true boundary.

Size: about 440 lines, the constructive and the local half of one search that share the
problem's masks and the exact cut scores (:func:`cut_scores`); split, each half would import
the other's helpers.
"""

from __future__ import annotations

import numpy as np

from afford.conditions.problem import (
    Genome,
    GRule,
    GTest,
    Problem,
    canon_rule,
    is_relational,
    scores,
)

#: numeric thresholds offered to the beam per feature (quantiles of the uncovered samples);
#: refinement then moves a chosen threshold to its exact best position
BEAM_THRESHOLDS = 12
#: categorical values offered to the beam per feature
BEAM_VALUES = 16


def _is_threshold(p: Problem, t: GTest) -> bool:
    """A numeric threshold test that refinement can move (more than one candidate midpoint)."""
    return p.kinds[t[0]] == "num" and not is_relational(t) and p.mids[t[0]].size > 1


# -- constructive: beam search and separate-and-conquer ------------------------------------------

def literals(p: Problem, free: np.ndarray, sample: int = -1) -> list[GTest]:
    """Candidate tests over the ``free`` samples (only those ``sample`` passes, if given)."""
    out: list[GTest] = []
    for f in p.usable:
        kind = p.kinds[f]
        col = p.X[free, f]
        col = col[~np.isnan(col)]
        if col.size == 0:
            continue
        if kind == "bool":
            out += [(f, "==", 1.0), (f, "==", 0.0)]
        elif kind == "cat":
            vals, cnt = np.unique(col, return_counts=True)
            keep = vals[np.argsort(-cnt, kind="stable")[:BEAM_VALUES]]
            out += [(f, op, float(v)) for v in np.sort(keep) for op in ("==", "!=")]
        else:
            mids = p.mids[f]
            lo, hi = float(col.min()), float(col.max())
            inside = mids[(mids > lo) & (mids < hi)]
            if inside.size == 0:
                continue
            if inside.size > BEAM_THRESHOLDS:
                q = np.quantile(col, np.linspace(0, 1, BEAM_THRESHOLDS + 2)[1:-1])
                pick = np.unique(np.clip(np.searchsorted(inside, q), 0, inside.size - 1))
                inside = inside[pick]
            out += [(f, op, float(v)) for v in inside for op in ("<=", ">")]
    for i, j in p.pairs:
        ops = ("r<=", "r>") if p.kinds[i] == "num" else ("r==", "r!=")
        out += [(i, op, float(j)) for op in ops]
    if sample >= 0:
        out = [t for t in out if p.test_mask(t)[sample]]
    return out


def best_rule(p: Problem, free: np.ndarray, target: int, width: int,
              sample: int = -1) -> GRule | None:
    """Beam search for the conjunction with the best Laplace precision of class ``target`` on
    the ``free`` samples (ties: more samples, then fewer tests). None if nothing covers one."""
    lits = literals(p, free, sample)
    if not lits:
        return None
    # the literals' masks on the free samples as packed bits, one row per literal: counts are
    # popcounts (exact; 1 bit per sample and literal, not the 5 bytes of a boolean and a float32
    # matrix, and no BLAS call, whose threads spin on a loaded machine: issue 20)
    nbytes, words = -(-p.n // 8), -(-p.n // 64)
    L = np.zeros((len(lits), words * 8), dtype=np.uint8)
    for i, t in enumerate(lits):
        L[i, :nbytes] = np.packbits(p.test_mask(t) & free)
    L64 = L.view(np.uint64)
    pos = p.ymask[target] & free
    beam: list[tuple[GRule, np.ndarray]] = [((), free)]
    best: tuple[float, int, GRule] | None = None
    jitter = p.rng.random(len(lits)) * 1e-9

    def count(m: np.ndarray) -> np.ndarray:
        """Samples of ``m`` each literal passes, as float32 (the scores' arithmetic)."""
        mp = np.zeros(words * 8, dtype=np.uint8)
        mp[:nbytes] = np.packbits(m)
        return np.bitwise_count(L64 & mp.view(np.uint64)).sum(axis=1).astype(np.float32)

    def lit_mask(li: int) -> np.ndarray:
        return np.unpackbits(L[li], count=p.n).view(bool)

    for _ in range(p.cfg.max_tests):
        seen: set[GRule] = set()
        # (score, samples, rule, literal, parent mask): a candidate's own mask is made only if
        # it joins the beam (width^2 masks of n booleans each were ~13 MB at 1M experiences)
        cand: list[tuple[float, int, GRule, int, np.ndarray]] = []
        for rule, m in beam:
            n = count(m)
            k = count(m & pos)
            sc = (k + 1.0) / (n + 2.0) + jitter
            order = np.argsort(-(sc + 1e-7 * n / max(p.n, 1)), kind="stable")
            taken = 0
            for li in order:
                if n[li] == 0 or k[li] == 0 or lits[li] in rule:
                    continue
                r = canon_rule(rule + (lits[li],))
                if r in seen:
                    continue
                seen.add(r)
                cand.append((float(sc[li]), int(n[li]), r, int(li), m))
                taken += 1
                if taken >= width:
                    break
        if not cand:
            break
        cand.sort(key=lambda c: (-c[0], -c[1]))
        beam = [(c[2], lit_mask(c[3]) & c[4]) for c in cand[:width]]
        top = cand[0]
        if best is None or top[0] > best[0] + 1e-12:
            best = (top[0], top[1], top[2])
        if all(int(np.count_nonzero(m & ~pos)) == 0 for _, m in beam):
            break  # every rule in the beam is pure: specialising cannot help
    return None if best is None else best[2]


def cover_list(p: Problem, target: int, width: int) -> Genome:
    """Separate-and-conquer: rules for class ``target`` while the list fitness rises."""
    rules: list[GRule] = []
    free = p.ones
    fit = p.evaluate(())[0]
    while len(rules) < p.cfg.max_rules and np.any(free & p.ymask[target]):
        r = best_rule(p, free, target, width)
        if r is None:
            break
        f = p.evaluate(tuple(rules) + (r,))[0]
        if f <= fit + 1e-12:
            break
        rules.append(r)
        fit = f
        free = free & ~p.rule_mask(r)
    return tuple(rules)


def targeted_cover(p: Problem, g: Genome, width: int) -> Genome:
    """Cover one misclassified sample: a beam-searched rule the sample passes, for its class,
    inserted right in front of the region that misclassifies it."""
    wrong = p.wrong(g)
    if wrong.size == 0 or len(g) >= p.cfg.max_rules:
        return g
    rng = p.rng
    s = int(wrong[rng.integers(wrong.size)])
    reg = p.assignment(g)
    pos = int(rng.integers(int(reg[s]) + 1))
    free = p.ones
    for q in g[:pos]:
        free = free & ~p.rule_mask(q)
    r = best_rule(p, free, int(p.y[s]), width, sample=s)
    if not r:
        return g
    return g[:pos] + (r,) + g[pos:]


# -- local search ------------------------------------------------------------------------------

#: Elements (rows x region-class columns) per block of :func:`cut_scores`' work arrays (2 MiB
#: of float64 each): whole (samples x columns) arrays cost ~1 KB per sample at 10 rules (100 MiB
#: traced on 200 000 samples, a 1M-experience log's condition; tests/test_memory.py, issue 20)
CUT_BLOCK = 1 << 18


def cut_scores(codes: np.ndarray, base: np.ndarray, L: int, K: int, covers_first: bool,
               tau: float) -> np.ndarray:
    """Fitness sum (before normalising) of every cut of the sorted samples of one rule.

    ``codes[q]``: region * K + class of the q-th sorted sample when the rule does not cover it;
    ``base``: the (region, class) counts of the samples the rule never sees. Entry ``c`` of the
    result is the total region score when the rule covers the first ``c`` sorted samples
    (``covers_first``, a ``<=`` test) or the last ``m - c``. Computed in blocks of
    :data:`CUT_BLOCK` elements over the cuts: every entry is bit for bit what whole
    (cuts x columns) arrays give (integer counts, the same element operations and the same
    per-row reduction), at constant memory."""
    W = (L + 1) * K
    m = codes.size
    tot = np.bincount(codes, minlength=W).astype(np.float64)  # counts of all m samples
    tot_cls = tot.reshape(L + 1, K).sum(axis=0)
    base_tot = base + tot
    total = np.empty(m + 1)
    rows = max(2, CUT_BLOCK // W)
    carry = np.zeros(W)  # counts of the samples before the block
    for s in range(0, m + 1, rows):
        e = min(m + 1, s + rows)
        cum = np.zeros((e - s, W))  # cum[r - s]: counts of the first r sorted samples
        cum[np.arange(1, e - s), codes[s:e - 1]] = 1.0
        np.cumsum(cum, axis=0, out=cum)
        cum += carry
        if e <= m:
            carry = cum[-1].copy()
            carry[codes[e - 1]] += 1.0
        cum_cls = cum.reshape(e - s, L + 1, K).sum(axis=1)  # class counts of the first r
        if covers_first:
            covered = cum_cls
            others = base_tot - cum
        else:
            covered = tot_cls - cum_cls
            others = base + cum
        total[s:e] = scores(covered, tau) + scores(others.reshape(e - s, L + 1, K),
                                                   tau).sum(axis=1)
    return total


def refine_threshold(p: Problem, g: list[GRule], i: int, k: int) -> bool:
    """Move numeric threshold k of rule i to its best position (exact, all else fixed)."""
    rule = g[i]
    f, op, v = rule[k]
    L = len(g)
    K = p.K
    free = p.ones  # not covered by an earlier rule
    for r in g[:i]:
        free = free & ~p.rule_mask(r)
    others = p.ones  # passes the other tests of rule i
    for j, t in enumerate(rule):
        if j != k:
            others = others & p.test_mask(t)
    C = free & others
    assign = p.assignment(g, skip=i)  # region of each sample when rule i does not cover it
    col = p.X[:, f]
    inC = C & ~np.isnan(col)
    idx = np.flatnonzero(inC)
    if idx.size < 2:
        return False
    base = np.zeros((L + 1) * K)
    rest = ~inC
    np.add.at(base, assign[rest] * K + p.y[rest], 1.0)
    order = idx[np.argsort(col[idx], kind="stable")]
    vals = col[order]
    m = vals.size
    total = cut_scores(assign[order] * K + p.y[order], base, L, K, op == "<=", p.tau)
    # candidate cut positions: between two distinct sorted values
    ps = np.flatnonzero(vals[1:] > vals[:-1]) + 1
    if ps.size == 0:
        return False
    cand = total[ps]
    cur_p = int(np.searchsorted(vals, v, side="right"))
    best = cand.max()
    if total[cur_p] >= best - 1e-9 and (cur_p == 0 or cur_p == m):
        return False  # the test is empty / redundant on its rule; pruning decides
    # Runs of equally good consecutive cuts: any threshold between the sample before the run's
    # first cut and the sample after its last cut scores the same. Take the centre of that
    # range (largest margin to the samples that matter), for the run nearest the current value.
    good = np.flatnonzero(cand >= best - 1e-9)
    breaks = np.flatnonzero(np.diff(good) > 1)
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [good.size - 1]])
    lo = vals[ps[good[starts]] - 1]
    hi = vals[ps[good[ends]]]
    dist = np.where(v < lo, lo - v, np.where(v > hi, v - hi, 0.0))
    j = int(np.argmin(dist))
    new_v = float((lo[j] + hi[j]) / 2.0)
    if new_v == v:
        return False
    new_rule = list(rule)
    new_rule[k] = (f, op, new_v)
    g[i] = canon_rule(new_rule)
    return True


def refine(p: Problem, g: Genome, passes: int = 3) -> Genome:
    gl = list(g)
    for _ in range(passes):
        changed = False
        for i in range(len(gl)):
            for k in range(len(gl[i])):
                if k < len(gl[i]) and _is_threshold(p, gl[i][k]):
                    before = p.evaluate(tuple(gl))[0]
                    old = gl[i]
                    if refine_threshold(p, gl, i, k):
                        if p.evaluate(tuple(gl))[0] < before - 1e-12:
                            gl[i] = old  # never worse (guards against tie handling)
                        else:
                            changed = True
        if not changed:
            break
    return tuple(gl)


def prune(p: Problem, g: Genome) -> Genome:
    """Remove rules and tests while the fitness does not drop (fewer, more general rules)."""
    cur = g
    fit = p.evaluate(cur)[0]
    improved = True
    while improved:
        improved = False
        for i in range(len(cur)):
            cand = cur[:i] + cur[i + 1:]
            f = p.evaluate(cand)[0]
            if f >= fit - 1e-12:
                cur, fit, improved = cand, f, True
                break
        if improved:
            continue
        for i in range(len(cur)):
            for k in range(len(cur[i])):
                r = cur[i][:k] + cur[i][k + 1:]
                cand = cur[:i] + ((r,) if r else ()) + cur[i + 1:]
                f = p.evaluate(cand)[0]
                if f >= fit - 1e-12:
                    cur, fit, improved = cand, f, True
                    break
            if improved:
                break
    return cur


def prefer_boolean(p: Problem, g: Genome) -> Genome:
    """Replace a test by a boolean test with the same mask on the data (``n_visible > 0.5`` ->
    ``visible(x)``): same fitness, simpler reading."""
    bools = [f for f in p.usable if p.kinds[f] == "bool"]
    out = []
    for r in g:
        tests = []
        for t in r:
            if p.kinds[t[0]] != "bool":
                m = p.test_mask(t)
                for f in bools:
                    for v in (1.0, 0.0):
                        if np.array_equal(p.test_mask((f, "==", v)), m):
                            t = (f, "==", v)
                            break
                    if p.kinds[t[0]] == "bool":
                        break
            tests.append(t)
        out.append(canon_rule(tests))
    return tuple(out)


def prefer_significant(p: Problem, g: Genome, z: float) -> Genome:
    """Replace a numeric or relational test by a boolean test unless it classifies the samples
    on which the two differ significantly better: net gain in correctly classified samples
    ``<= z * sqrt(samples whose predicted label changes)`` (a sign test) keeps the boolean. The exact
    threshold search otherwise turns one lucky sample into a threshold (``bearing(x) > -0.51``
    where ``visible(x)`` is meant)."""
    if z <= 0:
        return g
    bools = [f for f in p.usable if p.kinds[f] == "bool"]
    cur = g
    for i in range(len(cur)):
        for t in cur[i]:
            if p.kinds[t[0]] == "bool" or t not in cur[i]:
                continue
            before = np.asarray(p.evaluate(cur)[1])[p.assignment(cur)]
            for f in bools:
                done = False
                for v in (1.0, 0.0):
                    b = (f, "==", v)
                    if b in cur[i]:
                        continue
                    cand = cur[:i] + (canon_rule([b if u == t else u for u in cur[i]]),) \
                        + cur[i + 1:]
                    labels = p.evaluate(cand)[1]
                    after = np.asarray(labels)[p.assignment(cand)]
                    moved = int(np.count_nonzero(after != before))  # predictions that change
                    # net samples the test classifies better (undetermined counts as wrong)
                    gain = int(np.count_nonzero(before == p.y) - np.count_nonzero(after == p.y))
                    if moved and gain <= z * np.sqrt(moved):
                        cur, done = cand, True
                        break
                if done:
                    break
    return cur


def specialise(p: Problem, g: Genome) -> Genome:
    """Greedy hill-climbing: add to one rule the single test (with its exactly refined
    threshold) that raises the fitness most; repeat while it helps."""
    cur = g
    fit = p.evaluate(cur)[0]
    for _ in range(p.cfg.max_tests):
        best: tuple[float, Genome] | None = None
        for i, rule in enumerate(cur):
            if len(rule) >= p.cfg.max_tests:
                continue
            for f in p.usable:
                kind = p.kinds[f]
                cands: list[Genome] = []
                if kind == "num":
                    mids = p.mids[f]
                    for op in ("<=", ">"):
                        t = (f, op, float(mids[mids.size // 2]))
                        if t in rule:
                            continue
                        r = rule + (t,)
                        gl = list(cur[:i]) + [r] + list(cur[i + 1:])
                        if mids.size > 1:
                            refine_threshold(p, gl, i, len(r) - 1)
                        cands.append(tuple(gl))
                else:
                    vals = p.values[f]
                    cands = [cur[:i] + (canon_rule(rule + ((f, op, float(v)),)),) + cur[i + 1:]
                             for v in vals for op in (("==",) if kind == "bool" else ("==", "!="))]
                cands += [cur[:i] + (canon_rule(rule + ((f, op, float(j)),)),) + cur[i + 1:]
                          for fi, j in p.pairs if fi == f
                          for op in (("r<=", "r>") if kind == "num" else ("r==", "r!="))]
                for c in cands:
                    fc = p.evaluate(c)[0]
                    if fc > fit + 1e-12 and (best is None or fc > best[0]):
                        best = (fc, c)
        if best is None:
            break
        fit, cur = best
    return cur


def polish(p: Problem, g: Genome) -> Genome:
    z = p.cfg.significance
    for _ in range(3):
        new = prefer_boolean(p, prune(p, refine(p, specialise(p, g))))
        new = prefer_significant(p, new, z)
        if new == g:
            break
        g = new
    return g

