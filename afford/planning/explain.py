"""``afford explain``: every rule of every condition and every split traced to its experiences.

For a RUN (a simulate folder with its conditions.yaml, or a train-policy folder), from its log:

- per condition ``a.pre`` / ``a.ind`` and per rule (the ``otherwise`` rule too): the
  experiences of skill ``a`` it covers (first match, on the source snapshot for ``.pre``, the
  destination for ``.ind``, as the condition was learned), how many of them it gets right (the
  outcome equals the rule's label; an *undetermined* rule is never right or wrong, its
  outcomes are counted), and the log positions (episode, step) of the first few hits and
  errors;
- per split of a train-policy run: its record (state, action, kind, rule, coverage, p-value,
  the experience at which it was made) and, recomputed from the log, the experiences of that
  (state, action) up to then on each side of its classifier and their units (episode x target
  object, as the split test counts them);
- with ``state``: for one internal state (a label of the run, e.g. ``11110011`` or
  ``11110011:1``), the first logged snapshot in it and, per condition, its value and the rule
  that fired there.

Text by default, JSON (``--json``) for tools. Reads only; writes nothing.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from afford.errors import AffordError
from afford.planning.model import Rows, read_rows
from afford.planning.symbols import load_run

UNDETERMINED = "undetermined"


def _positions(rows: Rows, idx: np.ndarray, k: int) -> list[list[int]]:
    return [[int(rows.episode[i]), int(rows.step[i])] for i in idx[:k]]


def explain_conditions(rows: Rows, conditions: Any, examples: int) -> list[dict[str, Any]]:
    out = []
    for name, c in conditions.conditions.items():
        idx = np.flatnonzero(rows.action == c.action)
        X = (rows.X_src if c.kind == "pre" else rows.X_dest)[idx]
        regions = c.rule_list.regions(X) if idx.size else np.zeros(0, dtype=np.int64)
        outcome = rows.outcome[idx]
        lines = c.rule_list.lines()
        rules = []
        for r, (text, label) in enumerate(zip(lines, c.rule_list.region_labels, strict=True)):
            m = regions == r
            covered = idx[m]
            entry: dict[str, Any] = {"rule": r + 1, "text": text, "label": label,
                                     "covers": int(m.sum())}
            if label == UNDETERMINED:
                entry["outcomes"] = {o: int((outcome[m] == o).sum())
                                     for o in ("success", "failure")}
                entry["examples"] = _positions(rows, covered, examples)
            else:
                right = outcome[m] == label
                entry["right"] = int(right.sum())
                entry["hits"] = _positions(rows, covered[right], examples)
                entry["errors"] = _positions(rows, covered[~right], examples)
            rules.append(entry)
        out.append({"condition": name, "experiences": int(idx.size), "rules": rules})
    return out


def _labels(conditions: Any, splits: list[tuple[str, Any]], X: np.ndarray) -> np.ndarray:
    labels = np.asarray(conditions.state_of_features(X), dtype=object)
    for state, rl in splits:
        rows = np.flatnonzero(labels == state)
        if rows.size:
            pred = rl.predict(X[rows])
            for r, p in zip(rows, pred, strict=True):
                labels[r] = f"{state}:{int(p)}"
    return labels


def explain_splits(rows: Rows, vocab: Any, examples: int) -> list[dict[str, Any]]:
    split_syms = [s for s in vocab.symbols if s.kind == "split"]
    rls = [(str(rec.get("state")), s.rule_list) for rec, s in zip(vocab.splits, split_syms,
                                                                  strict=True)]
    out = []
    for i, rec in enumerate(vocab.splits):
        state, rl = rls[i]
        made_at = int(rec.get("experience", rows.n))
        labels = _labels(vocab.conditions, rls[:i], rows.X_src[:made_at])
        idx = np.flatnonzero((labels == state) & (rows.action[:made_at] == rec.get("action")))
        side = rl.predict(rows.X_src[idx]) if idx.size else np.zeros(0, dtype=np.int64)
        sides = {}
        for v in (0, 1):
            sel = idx[side == v]
            units = {(int(rows.episode[j]), rows.target[j] if rows.target[j] is not None
                      else f"e{j}") for j in sel}
            sides[f"{state}:{v}"] = {"experiences": int(sel.size), "units": len(units),
                                     "examples": _positions(rows, sel, examples)}
        made = [int(rows.episode[made_at - 1]), int(rows.step[made_at - 1])] if made_at else None
        out.append({"split": i, "symbol": split_syms[i].name, "state": state,
                    "action": rec.get("action"), "kind": rec.get("kind"),
                    "rule": rec.get("rule"), "coverage": rec.get("coverage"),
                    "p_value": rec.get("p_value"), "units": rec.get("units"),
                    "refits": rec.get("refits"), "experience": made_at,
                    "made_at": made, "sides": sides, "pooled": rec.get("pooled", []),
                    "provisional": bool(rec.get("provisional", False)),
                    "confirmed": rec.get("confirmed")})
    return out


def explain_state(rows: Rows, vocab: Any, state: str) -> dict[str, Any]:
    split_syms = [s for s in vocab.symbols if s.kind == "split"]
    rls = [(str(rec.get("state")), s.rule_list) for rec, s in zip(vocab.splits, split_syms,
                                                                  strict=True)]
    labels = _labels(vocab.conditions, rls, rows.X_src)
    hit = np.flatnonzero(labels == state)
    if hit.size == 0:
        known = sorted(set(labels.tolist()))
        raise AffordError(f"--state: no logged snapshot in state {state!r}; the log's states "
                          f"are {', '.join(known)}")
    j = int(hit[0])
    x = rows.X_src[j:j + 1]
    conds = []
    for name, c in vocab.conditions.conditions.items():
        r = int(c.rule_list.regions(x)[0])
        conds.append({"condition": name, "value": c.rule_list.region_labels[r],
                      "rule": r + 1, "text": c.rule_list.lines()[r]})
    return {"state": state, "snapshots": int(hit.size),
            "example": [int(rows.episode[j]), int(rows.step[j])], "conditions": conds}


def explain(run_path: Path | str, examples: int = 3, state: str | None = None
            ) -> dict[str, Any]:
    run = load_run(run_path)
    rows = read_rows(run.log, run.vocabulary)
    data: dict[str, Any] = {"run": str(run.path), "run_kind": run.kind,
                            "experiences": rows.n,
                            "conditions": explain_conditions(rows, run.vocabulary.conditions,
                                                             examples),
                            "splits": explain_splits(rows, run.vocabulary, examples)}
    if state is not None:
        data["state"] = explain_state(rows, run.vocabulary, state)
    return data


def _pos(ps: list[list[int]]) -> str:
    return ", ".join(f"({e}, {s})" for e, s in ps) or "-"


def text(data: dict[str, Any]) -> str:
    out = [f"{data['run']} ({data['run_kind']}, {data['experiences']} experiences); "
           f"positions are (episode, step)"]
    for c in data["conditions"]:
        out.append(f"{c['condition']} ({c['experiences']} experiences of its skill)")
        for r in c["rules"]:
            if "right" in r:
                out.append(f"  {r['rule']}. {r['text']}: covers {r['covers']}, right "
                           f"{r['right']}; hits {_pos(r['hits'])}; errors {_pos(r['errors'])}")
            else:
                o = r["outcomes"]
                out.append(f"  {r['rule']}. {r['text']}: covers {r['covers']} (success "
                           f"{o['success']}, failure {o['failure']}); e.g. {_pos(r['examples'])}")
    for s in data["splits"]:
        p = "-" if s["p_value"] is None else s["p_value"]
        out.append(f"split {s['split']} ({s['symbol']}): {s['state']} by {s['action']} "
                   f"({s['kind']}) at experience {s['experience']} {_pos([s['made_at']]) if s['made_at'] else ''}: "
                   f"{s['rule']}; coverage {s['coverage']}, p {p}, units {s['units']}"
                   + (f" (tested pooled over {len(s['pooled'])} states: "
                      f"{', '.join(s['pooled'])})" if s["pooled"] else "")
                   + ("; provisional (p above alpha, not yet confirmed)" if s["provisional"]
                      else f"; provisional until experience {s['confirmed']}"
                      if s["confirmed"] is not None else ""))
        for label, side in s["sides"].items():
            out.append(f"  {label}: {side['experiences']} experiences, {side['units']} units; "
                       f"e.g. {_pos(side['examples'])}")
    if not data["splits"]:
        out.append("no splits (a simulate folder, or a run that made none)")
    if "state" in data:
        st = data["state"]
        out.append(f"state {st['state']}: {st['snapshots']} logged snapshots; the first at "
                   f"{_pos([st['example']])}:")
        for c in st["conditions"]:
            out.append(f"  {c['condition']} = {c['value']} by rule {c['rule']}: {c['text']}")
    return "\n".join(out)


def run_explain(run_path: Path | str, as_json: bool = False, examples: int = 3,
                state: str | None = None) -> str:
    """The explanation of a RUN as text or JSON (the caller prints it)."""
    data = explain(run_path, examples, state)
    return json.dumps(data, indent=1) if as_json else text(data)
