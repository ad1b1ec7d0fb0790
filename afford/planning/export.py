"""``afford export-pddl``: a run's vocabulary and observed transitions as a PDDL domain.

Written with the ``pddl`` package (its objects and formatter; ``pddl``'s parser reads every
file back, tests/test_pddl.py), into ``DIR`` (default ``RUN/pddl``):

- ``domain.pddl``: one predicate per symbol (:mod:`afford.planning.symbols`) plus ``reward``;
  one operator per skill, its precondition the skill's ``.pre`` condition (success, or
  undetermined where its rules can say so: the skill may run there), its effect one
  conditional effect per source state seen in the log where that precondition holds: ``when``
  the state's full description, the changes to the most frequent destination seen from it
  that changes something (the *most-likely-change determinization*: an outcome that changes
  nothing is a failure the closed loop retries), and ``reward`` where that destination's mean
  logged reward was positive;
- ``domain.ppddl``: the same operators with every destination seen, ``(probabilistic p1 e1 …)``
  with the observed frequencies (the ``probabilistic`` effect and its requirement are the only
  text not made by the ``pddl`` package, which has no PPDDL; ``pddl`` cannot read this file);
- ``problem-K.pddl``: one per distinct start state of the log's episodes (most frequent first),
  the goal ``--goal`` (default ``reward``: the log's rewarding event);
- ``symbols.json``: each symbol's PDDL name, kind and rule text, and per operator the states,
  counts and probabilities behind its effects; ``config.yaml``: what was exported and how.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from afford.errors import AffordError
from afford.planning.model import Observed, Rows, read_rows
from afford.planning.symbols import (
    REWARD,
    RunFolder,
    Vocabulary,
    check_names,
    goal_text,
    load_run,
    parse_goal,
    pddl_name,
)

DOMAIN = "afford"
DETERMINIZATION = "most-likely-change"
DETERMINIZATIONS = ("most-likely-change", "all-outcomes")
CONFIG_HEADER = ("# afford export-pddl: what was exported and how.\n"
                 "# determinization: most-likely-change = per skill and source state, the "
                 "destination seen most\n# often among those that change some symbol (or the "
                 "reward; ties: the first in atom order).\n# Not plain most-likely: goto from "
                 "'visible, not pickable' leaves the state unchanged 77% of the\n# time in the "
                 "foraging log, so most-likely makes goto a no-op and the goal unreachable;\n"
                 "# an unchanged outcome is a failure that `afford plan` retries by replanning. "
                 "The\n# probabilities of every outcome are in domain.ppddl and symbols.json.")


def _pddl() -> Any:
    try:
        import pddl  # noqa: F401
    except ImportError:
        raise AffordError("export-pddl needs the 'pddl' package: pip install 'afford[planning]'"
                          ) from None
    import pddl.action
    import pddl.core
    import pddl.formatter
    import pddl.logic.base
    import pddl.logic.effects
    import pddl.logic.predicates
    import pddl.requirements

    return pddl


@dataclass
class Export:
    """The PDDL objects of one export (kept for ``afford plan``)."""

    vocabulary: Vocabulary
    observed: Observed
    domain: Any  # pddl.core.Domain
    ppddl: str
    goal: Any  # the parsed goal (afford.planning.symbols.parse_goal)
    goal_pddl: Any  # a pddl formula
    effects: dict[tuple[str, str], tuple[str, float]]  # (operator, src) -> (dest atoms, p)
    op_skill: dict[str, str]  # operator -> the skill it runs
    determinization: str


def _probabilistic(branches: list[tuple[float, Any]]) -> Any:
    """PPDDL's ``(probabilistic p1 e1 p2 e2 …)``: a ``pddl`` conjunction of the branch effects
    (so that the package checks them) printed with their probabilities."""
    And = _pddl().logic.base.And

    class Probabilistic(And):  # type: ignore[misc, valid-type]
        def __str__(self) -> str:
            return "(probabilistic " + " ".join(f"{p:.6g} {e}" for p, e in branches) + ")"

    return Probabilistic(*(e for _, e in branches))


def _predicates(vocab: Vocabulary) -> dict[str, Any]:
    P = _pddl().logic.predicates.Predicate
    out = {s.name: P(s.pddl) for s in vocab.symbols}
    out[REWARD] = P(REWARD)
    return out


def _state(atoms: str, vocab: Vocabulary, preds: dict[str, Any]) -> Any:
    base = _pddl().logic.base
    lits = [preds[s.name] if c == "1" else base.Not(preds[s.name])
            for s, c in zip(vocab.symbols, atoms, strict=True)]
    return base.And(*lits)


def _changes(src: str, dest: str, vocab: Vocabulary, preds: dict[str, Any],
             reward: bool) -> list[Any]:
    base = _pddl().logic.base
    lits = [preds[s.name] if d == "1" else base.Not(preds[s.name])
            for s, a, d in zip(vocab.symbols, src, dest, strict=True) if a != d]
    return lits + ([preds[REWARD]] if reward else [])


def goal_formula(goal: Any, preds: dict[str, Any]) -> Any:
    base = _pddl().logic.base
    op = goal[0]
    if op == "atom":
        return preds[goal[1]]
    if op == "not":
        return base.Not(goal_formula(goal[1], preds))
    parts = [goal_formula(g, preds) for g in goal[1:]]
    return base.And(*parts) if op == "and" else base.Or(*parts)


def _has_or(goal: Any) -> bool:
    return goal[0] == "or" or (goal[0] != "atom" and any(_has_or(g) for g in goal[1:]))


def _atoms(goal: Any) -> set[str]:
    """The symbols a parsed goal (:func:`afford.planning.symbols.parse_goal`) names."""
    if goal[0] == "atom":
        return {goal[1]}
    return set().union(*(_atoms(g) for g in goal[1:]))


def build(vocab: Vocabulary, observed: Observed, goal_text_: str | None = None,
          option: str = "--goal", exclude: frozenset[tuple[str, str]] = frozenset(),
          determinization: str = DETERMINIZATION) -> Export:
    """The domain, its PPDDL text and the goal; ``exclude`` drops the conditional effects of
    those (operator, source atoms). ``determinization``: ``most-likely-change`` (one operator
    per skill) or ``all-outcomes`` (operator ``SKILL-oK`` has the K-th most frequent change
    seen from each source state: every change seen is a plan step, for ``afford plan``)."""
    if determinization not in DETERMINIZATIONS:
        raise AffordError(f"--determinization: expected one of {list(DETERMINIZATIONS)}, got "
                          f"{determinization!r}")
    pddl = _pddl()
    base, eff, R = pddl.logic.base, pddl.logic.effects, pddl.requirements.Requirements
    check_names(vocab.names + [REWARD])
    preds = _predicates(vocab)
    goal = parse_goal(goal_text_ or REWARD, vocab.names, option)
    actions, p_actions = [], []
    effects: dict[tuple[str, str], tuple[str, float]] = {}
    op_skill: dict[str, str] = {}
    disjunctive = False
    for skill in observed.skills:
        pre_name = f"{skill}.pre"
        pre_i = vocab.index(pre_name)
        # the skill may run where its predictor says success, or cannot say (undetermined)
        pre_u = f"{pre_name}.undetermined"
        pre_iu = vocab.index(pre_u) if pre_u in vocab.names else None
        pre = preds[pre_name] if pre_iu is None else base.Or(preds[pre_name], preds[pre_u])
        if pre_iu is not None:
            disjunctive = True
        whens: dict[int, list[Any]] = {}
        p_whens = []
        for src in observed.sources(skill):
            if src[pre_i] != "1" and (pre_iu is None or src[pre_iu] != "1"):
                continue  # the precondition is false there: the operator never applies
            total = observed.count(skill, src)
            outs = observed.outcomes(skill, src)
            changes = [(d, o) for d, o in outs if d != src or o.mean_reward > 0]
            if determinization == DETERMINIZATION:
                changes = changes[:1]
            for k, (dest, o) in enumerate(changes):
                op = pddl_name(skill) if determinization == DETERMINIZATION else \
                    f"{pddl_name(skill)}-o{k + 1}"
                if (op, src) in exclude:
                    continue
                effects[(op, src)] = (dest, o.count / total)
                lits = _changes(src, dest, vocab, preds, o.mean_reward > 0)
                whens.setdefault(k, []).append(eff.When(_state(src, vocab, preds),
                                                        base.And(*lits)))
            branches = [(oo.count / total, base.And(*ch)) for d, oo in outs
                        if (ch := _changes(src, d, vocab, preds, oo.mean_reward > 0))]
            if branches:
                p_whens.append(eff.When(_state(src, vocab, preds), _probabilistic(branches)))
        name = pddl_name(skill)
        if determinization == DETERMINIZATION:
            op_skill[name] = skill
            actions.append(pddl.action.Action(name, [], precondition=pre,
                                              effect=base.And(*whens.get(0, []))))
        for k in sorted(whens) if determinization != DETERMINIZATION else ():
            op_skill[f"{name}-o{k + 1}"] = skill
            actions.append(pddl.action.Action(f"{name}-o{k + 1}", [],
                                              precondition=pre,
                                              effect=base.And(*whens[k])))
        p_actions.append(pddl.action.Action(name, [], precondition=pre,
                                            effect=base.And(*p_whens)))
    reqs = [R.STRIPS, R.NEG_PRECONDITION, R.CONDITIONAL_EFFECTS]
    goal_pddl = goal_formula(goal, preds)
    if _has_or(goal):
        disjunctive = True
    if disjunctive:
        reqs.append(R.DIS_PRECONDITION)
    domain = pddl.core.Domain(DOMAIN, requirements=reqs, predicates=list(preds.values()),
                              actions=actions)
    p_domain = pddl.core.Domain(DOMAIN, requirements=reqs, predicates=list(preds.values()),
                                actions=p_actions)
    ppddl = pddl.formatter.domain_to_string(p_domain).replace(
        "(:requirements ", "(:requirements :probabilistic-effects ", 1)
    return Export(vocab, observed, domain, ppddl, goal, goal_pddl, effects, op_skill,
                  determinization)


def problem(export: Export, atoms: str, name: str) -> Any:
    """A problem from the start ``atoms`` to the export's goal."""
    pddl = _pddl()
    preds = _predicates(export.vocabulary)
    init = [preds[s.name] for s, c in zip(export.vocabulary.symbols, atoms, strict=True)
            if c == "1"]
    return pddl.core.Problem(name, domain=export.domain, init=init, goal=export.goal_pddl)


def domain_text(export: Export) -> str:
    return _pddl().formatter.domain_to_string(export.domain) + "\n"


def problem_text(export: Export, atoms: str, name: str) -> str:
    return _pddl().formatter.problem_to_string(problem(export, atoms, name)) + "\n"


def symbols_data(export: Export, run: RunFolder | None = None) -> dict[str, Any]:
    vocab, obs = export.vocabulary, export.observed
    ops = []
    for skill in obs.skills:
        rows = []
        for src in obs.sources(skill):
            total = obs.count(skill, src)
            rows.append({"src": src, "true": vocab.true_names(src), "count": total,
                         "applies": src[vocab.index(f"{skill}.pre")] == "1" or (
                             f"{skill}.pre.undetermined" in vocab.names
                             and src[vocab.index(f"{skill}.pre.undetermined")] == "1"),
                         "outcomes": [{"dest": d, "count": o.count,
                                       "prob": round(o.count / total, 6),
                                       "mean_reward": round(o.mean_reward, 6)}
                                      for d, o in obs.outcomes(skill, src)]})
        ops.append({"skill": skill, "operator": pddl_name(skill),
                    "precondition": pddl_name(f"{skill}.pre"), "sources": rows})
    return {
        "format": "afford.pddl-symbols", "version": 1,
        "atoms": "one character per symbol in this order, 1 true, 0 false",
        "symbols": [{"name": s.name, "pddl": s.pddl, "kind": s.kind, "source": s.source,
                     "rule": s.text} for s in vocab.symbols]
        + [{"name": REWARD, "pddl": REWARD, "kind": "event", "source": "log rewards",
            "rule": ["added where the logged mean reward of an outcome was > 0"]}],
        "operators": ops,
        "starts": [{"atoms": a, "true": vocab.true_names(a), "episodes": n}
                   for a, n in _starts(obs)],
        "experiences": obs.n,
    }


def _starts(obs: Observed) -> list[tuple[str, int]]:
    return sorted(obs.starts.items(), key=lambda kv: (-kv[1], kv[0]))


def load_export(run_path: Path | str, goal: str | None = None,
                determinization: str = DETERMINIZATION) -> tuple[RunFolder, Rows, Export]:
    """Read a RUN and build its export (no file written)."""
    _pddl()
    run = load_run(run_path)
    rows = read_rows(run.log, run.vocabulary)
    observed = Observed.of(rows, run.vocabulary)
    export = build(run.vocabulary, observed, goal, determinization=determinization)
    if REWARD in _atoms(export.goal) and not (rows.reward > 0).any():
        # a task-free log (tasks/explore.yaml logs no reward): no operator adds `reward`
        warnings.warn(f"{run.log}: no experience in the log was rewarded, so the goal 'reward' "
                      "cannot be reached; log under a task that pays (afford simulate --world "
                      "W uses the world's own exploration task) or give --goal", stacklevel=2)
    return run, rows, export


def run_export_pddl(run_path: Path | str, out: Path | None = None, goal: str | None = None,
                    force: bool = False, console: Any = None,
                    determinization: str = DETERMINIZATION) -> Path:
    """Write ``domain.pddl``, ``domain.ppddl``, ``problem-K.pddl``, ``symbols.json`` and
    ``config.yaml`` into ``out`` (default ``RUN/pddl``), all at once when done."""
    from afford.io import write_json, write_text, write_yaml
    from afford.runs import check_new_run_dir, staged_run_dir

    out = Path(out) if out is not None else Path(run_path) / "pddl"
    check_new_run_dir(out, force)
    run, rows, export = load_export(run_path, goal, determinization)
    starts = _starts(export.observed)
    with staged_run_dir(out, force=force) as tmp:
        write_text(tmp / "domain.pddl", domain_text(export))
        write_text(tmp / "domain.ppddl", export.ppddl + "\n")
        for k, (atoms, _) in enumerate(starts, 1):
            write_text(tmp / f"problem-{k}.pddl", problem_text(export, atoms, f"start-{k}"))
        write_json(tmp / "symbols.json", symbols_data(export, run))
        write_yaml(tmp / "config.yaml", {
            "run": str(run.path), "run_kind": run.kind, "log": str(run.log),
            "experiences": rows.n, "goal": goal_text(export.goal),
            "determinization": determinization,
            "symbols": len(export.vocabulary.symbols), "problems": len(starts)},
            header=CONFIG_HEADER)
    if console is not None:
        console.print(f"wrote {out}/domain.pddl, domain.ppddl, {len(starts)} problem(s), "
                      f"symbols.json: {len(export.vocabulary.symbols)} symbols, "
                      f"{len(export.observed.skills)} operators, "
                      f"{len(export.effects)} source states, goal {goal_text(export.goal)}",
                      highlight=False)
    return out


def grounded_steps(export: Export, exclude: frozenset[tuple[str, str]] = frozenset()
                   ) -> list[tuple[str, str, str, str, bool]]:
    """The export's effects as (grounded operator name, export operator, source atoms,
    destination atoms, rewarded), one per (operator, source state) not in ``exclude``, in the
    one order :func:`grounded` and ``afford plan``'s planner both use."""
    out = []
    for k, ((op, src), (dest, _)) in enumerate(sorted(export.effects.items())):
        if (op, src) in exclude:
            continue
        reward = any(o.mean_reward > 0 for d, o in
                     export.observed.table[(export.op_skill[op], src)].items() if d == dest)
        out.append((f"{op}-s{k}", op, src, dest, reward))
    return out


def grounded(export: Export, exclude: frozenset[tuple[str, str]] = frozenset()
             ) -> tuple[Any, dict[str, tuple[str, str]]]:
    """The export's effects as plain STRIPS operators (with negative preconditions), one per
    (operator, source state): precondition the source state's full description, effect its
    changes (:func:`grounded_steps`). The same transitions as the conditional effects: Fast
    Downward's translator multiplies out many conditional effects on one operator (measured:
    more than 7 minutes on Minigrid's all-outcomes domain, 14 symbols and 98 source states,
    without an answer), and grounded operators it reads at once. ``afford plan`` builds the
    same operators as unified-planning objects (afford/planning/plan.py). Returns the domain
    and ``grounded operator -> (export operator, source atoms)``."""
    pddl = _pddl()
    base, R = pddl.logic.base, pddl.requirements.Requirements
    vocab = export.vocabulary
    preds = _predicates(vocab)
    actions, back = [], {}
    for name, op, src, dest, reward in grounded_steps(export, exclude):
        back[name] = (op, src)
        actions.append(pddl.action.Action(
            name, [], precondition=_state(src, vocab, preds),
            effect=base.And(*_changes(src, dest, vocab, preds, reward))))
    reqs = [R.STRIPS, R.NEG_PRECONDITION]
    if _has_or(export.goal):
        reqs.append(R.DIS_PRECONDITION)
    return pddl.core.Domain(f"{DOMAIN}-grounded", requirements=reqs,
                            predicates=list(preds.values()), actions=actions), back
