"""The learned vocabulary as propositional symbols: conditions and split symbols of a run folder.

A RUN is a simulate folder with the ``conditions.yaml`` of learn-conditions beside its log, or
a train-policy folder (its copy of the conditions, and ``state_space.json`` with its splits).

Symbols, in this order (:class:`Vocabulary`):

- one per condition ``a.pre`` / ``a.ind`` (eq. 3-4), true where the condition says *success*;
- one ``a.kind.undetermined`` for a condition whose rules can give *undetermined* (2.2), true
  there, so that the third value is not merged into *failure*;
- one per split of a train-policy run (eq. 13-14), true where its classifier says ``1`` (the
  block with the higher value or reinforcement). Its name is read from its rule when the rule
  is one test (``color(x) == red -> 1``: ``color_red``), else ``split<i>``. As in the acquired
  representation, a split applies only inside the state it split (its classifier is asked
  only there, splits in the order they were made), so the atoms are the train-policy run's
  state labels; elsewhere the symbol is false. (Evaluated on every snapshot instead, the
  symbols cut the log's states into pieces it has no transitions from: measured in
  docs/planning.md.)

A snapshot's *atoms* are the string of the symbols' truth values, ``1`` / ``0`` in symbol
order, e.g. ``10110011…``. PDDL names replace ``.`` by ``-`` (``pick.ind`` is ``pick-ind``).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from afford.conditions.learn import Conditions
from afford.conditions.rules import UNDETERMINED, RuleFormatError, RuleList
from afford.errors import AffordError

#: The atom that an operator adds where the log's reward was positive (the task's rewarding
#: event; not a state symbol: no snapshot makes it true or false).
REWARD = "reward"
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_.\-]*\Z")


class RunError(AffordError):
    """A RUN folder that is not a simulate or train-policy folder with its conditions."""


@dataclass(frozen=True)
class Symbol:
    """One proposition of the vocabulary."""

    name: str  # as afford writes it: pick.ind, goto.ind.undetermined, color_red
    kind: str  # condition | undetermined | split
    source: str  # the condition's name, or split<i>
    rule_list: RuleList
    value: Any  # the rule list's label that makes the symbol true

    @property
    def pddl(self) -> str:
        return pddl_name(self.name)

    @property
    def text(self) -> list[str]:
        return self.rule_list.lines()


def pddl_name(name: str) -> str:
    """A PDDL name for an afford name: ``.`` becomes ``-``, lower case."""
    return name.replace(".", "-").lower()


def _split_name(i: int, rl: RuleList) -> str:
    """``color_red`` for ``color(x) == red -> 1``, ``size_le_250p15`` for ``size(x) <= 250.15
    -> 1``, ``not_...`` when the one rule predicts 0; ``split<i>`` for any other rule list."""
    if len(rl.rules) != 1 or len(rl.rules[0].tests) != 1:
        return f"split{i}"
    rule = rl.rules[0]
    t = rule.tests[0]
    feat = rl.space[t.f]
    if t.other is not None:
        word = {"==": "eq", "!=": "ne", "<=": "le", ">": "gt"}[t.op]
        base = f"{feat.name}_{word}_{rl.space[t.other].name}"
    elif feat.kind == "bool":
        base = feat.name if t.value >= 0.5 else f"not_{feat.name}"
    elif feat.kind == "cat":
        value = re.sub(r"[^A-Za-z0-9]", "_", str(feat.decode(t.value)))
        base = f"{feat.name}_{value}" if t.op == "==" else f"{feat.name}_not_{value}"
    else:
        shown = feat.show(t.value).replace("-", "m").replace(".", "p")
        base = f"{feat.name}_{'le' if t.op == '<=' else 'gt'}_{re.sub(r'[^A-Za-z0-9]', '', shown)}"
    return base if int(rule.label) == 1 else f"not_{base}"


@dataclass
class Vocabulary:
    """The symbols of a run and how to evaluate them on feature rows."""

    conditions: Conditions
    symbols: list[Symbol]
    splits: list[dict[str, Any]]  # the split records of state_space.json (empty for simulate)

    @staticmethod
    def of(conditions: Conditions, splits: Sequence[dict[str, Any]] = (),
           source: str = "state_space.json") -> Vocabulary:
        space = conditions.language.space
        symbols: list[Symbol] = []
        for name, c in conditions.conditions.items():
            symbols.append(Symbol(name, "condition", name, c.rule_list, "success"))
            if UNDETERMINED in c.rule_list.region_labels:
                symbols.append(Symbol(f"{name}.undetermined", "undetermined", name, c.rule_list,
                                      UNDETERMINED))
        taken = {s.name for s in symbols}
        for i, rec in enumerate(splits):
            key = f"{source}: key 'splits[{i}].rule_data'"
            if not isinstance(rec, dict):
                raise RunError(f"{source}: key 'splits[{i}]': expected a mapping, got "
                               f"{type(rec).__name__}")
            try:
                rl = RuleList.from_dict(rec.get("rule_data"), space, labels=(0, 1),
                                        key=f"splits[{i}].rule_data")
            except RuleFormatError as e:
                raise RunError(f"{source}: {e}") from None
            except (TypeError, ValueError) as e:
                raise RunError(f"{key}: {e}") from None
            name = _split_name(i, rl)
            if name in taken:
                name = f"{name}_{i}"
            taken.add(name)
            symbols.append(Symbol(name, "split", f"split{i}", rl, 1))
        return Vocabulary(conditions, symbols, list(splits))

    @property
    def names(self) -> list[str]:
        return [s.name for s in self.symbols]

    def atoms_of_features(self, X: np.ndarray) -> list[str]:
        """The atoms string of every feature row (``1`` / ``0`` per symbol, in order)."""
        if X.shape[0] == 0:
            return []
        labels = np.asarray(self.conditions.state_of_features(X), dtype=object)
        cols = []
        for s in self.symbols:
            if s.kind != "split":
                pred = s.rule_list.predict(X)
                cols.append(np.where(pred == s.value, "1", "0"))
                continue
            # as the acquired representation labels: the split applies inside its state only
            state = str(self.splits[int(s.source.removeprefix("split"))].get("state"))
            inside = labels == state
            col = np.full(X.shape[0], "0")
            if inside.any():
                rows = np.flatnonzero(inside)
                pred = s.rule_list.predict(X[rows])
                col[rows[pred == 1]] = "1"
                for r, p in zip(rows, pred, strict=True):
                    labels[r] = f"{state}:{int(p)}"
            cols.append(col)
        out = cols[0]
        for col in cols[1:]:
            out = np.char.add(out, col)
        return [str(a) for a in out.tolist()]

    def atoms(self, snapshots: Sequence[Any]) -> list[str]:
        return self.atoms_of_features(self.conditions.language.featurize(list(snapshots)))

    def true_names(self, atoms: str) -> list[str]:
        return [s.name for s, c in zip(self.symbols, atoms, strict=True) if c == "1"]

    def index(self, name: str) -> int:
        for i, s in enumerate(self.symbols):
            if s.name == name or s.pddl == name:
                return i
        raise KeyError(name)


# -- goal formulas ------------------------------------------------------------------------------

_TOKEN = re.compile(r"\s*(?:(\()|(\))|(&|\band\b)|(\||\bor\b)|(!|~|\bnot\b)|"
                    r"([A-Za-z][A-Za-z0-9_.\-]*))")


def parse_goal(text: str, names: Sequence[str], option: str = "--goal") -> Any:
    """A goal formula over ``names`` (and ``reward``) as a tree of tuples: ``("atom", name)``,
    ``("not", f)``, ``("and", f, g, …)``, ``("or", f, g, …)``. Operators ``&`` ``|`` ``!``
    (or ``and`` ``or`` ``not``), parentheses; ``!`` binds tightest, then ``&``, then ``|``.
    Never evaluated as code; a one-line error naming the first unknown symbol or bad token."""
    if not text or not text.strip():
        raise AffordError(f"{option}: expected a formula over the vocabulary, got {text!r}")
    tokens: list[tuple[str, str]] = []
    pos = 0
    kinds = ("(", ")", "and", "or", "not", "name")
    while pos < len(text):
        if text[pos:].strip() == "":
            break
        m = _TOKEN.match(text, pos)
        if m is None:
            raise AffordError(f"{option}: unexpected {text[pos:].strip()[:20]!r} in {text!r}")
        k = next(i for i in range(6) if m.group(i + 1) is not None)
        tokens.append((kinds[k], m.group(k + 1)))
        pos = m.end()
    known = set(names) | {REWARD}
    i = 0

    def peek() -> str | None:
        return tokens[i][0] if i < len(tokens) else None

    def take(kind: str) -> str:
        nonlocal i
        if peek() != kind:
            got = tokens[i][1] if i < len(tokens) else "the end"
            raise AffordError(f"{option}: expected {'a symbol' if kind == 'name' else repr(kind)} "
                              f"in {text!r}, got {got!r}")
        i += 1
        return tokens[i - 1][1]

    def disj() -> Any:
        parts = [conj()]
        while peek() == "or":
            take("or")
            parts.append(conj())
        return parts[0] if len(parts) == 1 else ("or", *parts)

    def conj() -> Any:
        parts = [unary()]
        while peek() == "and":
            take("and")
            parts.append(unary())
        return parts[0] if len(parts) == 1 else ("and", *parts)

    def unary() -> Any:
        if peek() == "not":
            take("not")
            return ("not", unary())
        if peek() == "(":
            take("(")
            f = disj()
            take(")")
            return f
        name = take("name")
        if name not in known:
            raise AffordError(f"{option}: unknown symbol {name!r}; expected one of "
                              f"{', '.join(sorted(known))}")
        return ("atom", name)

    f = disj()
    if i != len(tokens):
        raise AffordError(f"{option}: unexpected {tokens[i][1]!r} in {text!r}")
    return f


def goal_holds(goal: Any, true: set[str]) -> bool:
    """Whether a parsed goal holds where exactly the names in ``true`` are true."""
    op = goal[0]
    if op == "atom":
        return goal[1] in true
    if op == "not":
        return not goal_holds(goal[1], true)
    if op == "and":
        return all(goal_holds(g, true) for g in goal[1:])
    return any(goal_holds(g, true) for g in goal[1:])


def goal_text(goal: Any) -> str:
    op = goal[0]
    if op == "atom":
        return str(goal[1])
    if op == "not":
        return "!" + goal_text(goal[1])
    sep = " & " if op == "and" else " | "
    return "(" + sep.join(goal_text(g) for g in goal[1:]) + ")"


# -- run folders --------------------------------------------------------------------------------

@dataclass
class RunFolder:
    """What the commands read from a RUN: its kind, log, vocabulary and resolved config."""

    path: Path
    kind: str  # simulate | train-policy
    log: Path
    vocabulary: Vocabulary
    config: dict[str, Any]
    state_space: dict[str, Any] | None


def load_run(path: Path | str) -> RunFolder:
    """Read a simulate folder (with its conditions.yaml) or a train-policy folder (with its
    conditions and splits); one-line errors naming the file and what was expected."""
    from afford.config import load_yaml
    from afford.errors import ConfigError
    from afford.learn_conditions import load_conditions
    from afford.logs.strictjson import loads as strict_loads

    p = Path(path)
    if not p.is_dir():
        raise RunError(f"{p}: expected a run folder (of simulate or train-policy), "
                       f"{'got a file' if p.exists() else 'not found'}")
    log = p / "experiences.mcap"
    if not log.is_file():
        raise RunError(f"{p}: no experiences.mcap; expected a simulate or train-policy folder")
    cond = p / "conditions.yaml"
    if not cond.is_file():
        raise RunError(f"{p}: no conditions.yaml; run `afford learn-conditions {p}` first "
                       f"(or give a train-policy folder of the acquired representation)")
    conditions = load_conditions(cond)
    ss_path = p / "state_space.json"
    state_space = None
    splits: list[Any] = []
    if ss_path.is_file():
        try:
            state_space = strict_loads(ss_path.read_bytes())
        except (ValueError, UnicodeDecodeError) as e:
            raise RunError(f"{ss_path}: expected strict JSON ({e})") from None
        if not isinstance(state_space, dict):
            raise RunError(f"{ss_path}: expected a JSON object at the top level")
        splits = state_space.get("splits", [])
        if not isinstance(splits, list):
            raise RunError(f"{ss_path}: key 'splits': expected a list, got "
                           f"{type(splits).__name__}")
    cfg_path = p / "config.yaml"
    try:
        config = load_yaml(cfg_path) if cfg_path.is_file() else {}
    except ConfigError as e:
        raise RunError(str(e)) from None
    if not isinstance(config, dict):
        raise RunError(f"{cfg_path}: expected a mapping at the top level")
    vocab = Vocabulary.of(conditions, splits, str(ss_path))
    return RunFolder(p, "train-policy" if state_space is not None else "simulate", log, vocab,
                     config, state_space)


def check_names(names: Sequence[str]) -> None:
    """Every symbol name is a PDDL name once ``.`` is replaced (a guard on the generated ones)."""
    seen: set[str] = set()
    for n in names:
        if not _NAME.match(n):
            raise AffordError(f"symbol {n!r}: not a valid PDDL name")
        if pddl_name(n) in seen:
            raise AffordError(f"symbol {n!r}: its PDDL name {pddl_name(n)!r} is taken twice")
        seen.add(pddl_name(n))

