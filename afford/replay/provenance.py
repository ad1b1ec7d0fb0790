"""Provenance in the recording: the experiences behind every internal state and every split.

For a run whose log labels its experiences with internal states (a train-policy run), the
replay adds one entity per state and one per split, each with a row on the ``experience`` (and
``sim_time``) timeline at exactly the experiences behind it, so that selecting the entity in the
viewer marks those experiences on the timeline and its rows list them:

- ``provenance/states/<label>`` (the label escaped as one path part): a text-log row at every
  replayed experience whose source state was ``<label>`` when it was logged, saying its
  position (episode, step), skill and outcome, and the rule of every condition that fired on
  its source snapshot (the run's ``conditions.yaml``; the state is the conditions' values, so
  these rules are why the snapshot is in that state). Static: a text document (the label, the
  node it is in the state graph, the experience count, the rules that fired on its first
  experience) and ``AnyValues`` ``experiences`` (the global indices, for tools).
- ``provenance/splits/<i>``: the split's evidence, a row at every replayed experience of the
  split's state and action logged before the split was made (the ones its test compared),
  saying which side of the split's rule it falls on and the rule that fired; a ``WARN`` row at
  the experience the split was made at. Static: a text document (state, action, kind, rule,
  p-value, coverage, children) and ``AnyValues`` ``experiences``.

A log without state labels, or a run folder without ``state_space.json``, gets none of this.
Without a ``conditions.yaml`` beside the log the rows name no rules. docs/explain.md.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from afford.types import Experience, JSONDict

STATES = "provenance/states"
SPLITS = "provenance/splits"


def state_path(label: str) -> str:
    import rerun as rr

    return f"{STATES}/{rr.escape_entity_path_part(label)}"


@dataclass
class Provenance:
    """Per experience of the log (global index order): what the provenance rows need."""

    state_space: JSONDict
    conditions: Any = None  # afford.conditions.learn.Conditions, or None
    src_state: list[str | None] = field(default_factory=list)
    episode: list[int] = field(default_factory=list)
    step: list[int] = field(default_factory=list)
    action: list[str] = field(default_factory=list)
    outcome: list[str] = field(default_factory=list)
    regions: list[np.ndarray] = field(default_factory=list)  # per episode: (n, conditions)
    features: list[np.ndarray] = field(default_factory=list)  # per episode: (n, dim)

    @staticmethod
    def for_run(run_dir: Path, state_space: JSONDict | None) -> Provenance | None:
        """For a run folder with a state space (None otherwise); its conditions when present."""
        if state_space is None:
            return None
        cond = run_dir / "conditions.yaml"
        conditions = None
        if cond.is_file():
            from afford.learn_conditions import load_conditions

            conditions = load_conditions(cond)
        return Provenance(state_space, conditions)

    def add(self, experiences: Sequence[Experience]) -> None:
        """One episode's experiences, in log order."""
        for e in experiences:
            self.src_state.append(e.src_state)
            self.episode.append(int(e.episode))
            self.step.append(int(e.step))
            self.action.append(str(e.action))
            self.outcome.append(str(e.outcome))
        if self.conditions is not None and experiences:
            X = self.conditions.language.featurize([e.src for e in experiences])
            self.features.append(X)
            self.regions.append(np.column_stack(
                [c.rule_list.regions(X) for c in self.conditions.conditions.values()]))

    # -- what the rows say ----------------------------------------------------------------------
    def _matrix(self, parts: list[np.ndarray]) -> np.ndarray | None:
        return np.concatenate(parts) if parts else None

    def why(self, regions: np.ndarray | None, i: int) -> str:
        """The rule of every condition that fired on experience ``i``'s source snapshot."""
        if regions is None or self.conditions is None:
            return ""
        parts = []
        for k, (name, c) in enumerate(self.conditions.conditions.items()):
            r = int(regions[i, k])
            parts.append(f"{name} = {c.rule_list.region_labels[r]} (rule {r + 1}: "
                         f"{c.rule_list.lines()[r]})")
        return "; ".join(parts)

    def where(self, i: int) -> str:
        return (f"experience {i} (episode {self.episode[i]}, step {self.step[i]}): "
                f"{self.action[i]} -> {self.outcome[i]}")


@dataclass
class Entity:
    """One provenance entity: its rows (experience indices and texts) and static document."""

    path: str
    exp: list[int]
    text: list[str]
    level: list[str]
    document: str
    experiences: list[int]  # the ones behind the state or split (AnyValues ``experiences``)


def entities(prov: Provenance, sel: Sequence[int]) -> list[Entity]:
    """The state and split entities over the replayed experiences ``sel`` (sorted)."""
    from afford.conditions.rules import RuleFormatError, RuleList

    regions = prov._matrix(prov.regions)
    X = prov._matrix(prov.features)
    by_state: dict[str, list[int]] = {}
    for i in sel:
        s = prov.src_state[i] if i < len(prov.src_state) else None
        if s is not None:
            by_state.setdefault(s, []).append(i)
    out: list[Entity] = []
    for label in sorted(by_state):
        idx = by_state[label]
        lines = [f"{prov.where(i)}. {prov.why(regions, i)}".rstrip(". ") for i in idx]
        first = prov.why(regions, idx[0]).replace("; ", "\n- ")
        doc = (f"# state `{label}`\n\nThe node `{label}` of the state graph (graph/states). "
               f"{len(idx)} replayed experience(s) started in this state; their positions are "
               f"this entity's rows on the `experience` timeline.\n\n"
               + (f"Rules that fired on the first one ({prov.where(idx[0])}):\n\n- {first}\n"
                  if first else ""))
        out.append(Entity(state_path(label), idx, lines, ["INFO"] * len(idx), doc, idx))
    splits = prov.state_space.get("splits", [])
    for k, rec in enumerate(splits if isinstance(splits, list) else []):
        if not isinstance(rec, dict):
            continue
        state, action = str(rec.get("state")), rec.get("action")
        made = int(rec.get("experience", 0))
        idx = [i for i in sel if i < made and prov.src_state[i] == state
               and prov.action[i] == action]
        rl = None
        if prov.conditions is not None:
            try:
                rl = RuleList.from_dict(rec.get("rule_data"), prov.conditions.language.space,
                                        labels=(0, 1), key=f"splits[{k}].rule_data")
            except (RuleFormatError, TypeError, ValueError):
                rl = None  # an old state space without rule data: no sides
        lines = []
        for i in idx:
            side = ""
            if rl is not None and X is not None:
                r = int(rl.regions(X[i:i + 1])[0])
                side = (f" -> side {state}:{rl.region_labels[r]} (rule {r + 1}: "
                        f"{rl.lines()[r]})")
            lines.append(f"{prov.where(i)}{side}. {prov.why(regions, i)}".rstrip(". "))
        levels = ["INFO"] * len(idx)
        evidence = list(idx)
        if made >= 1 and (not sel or made - 1 in set(sel)):
            idx = idx + [made - 1]
            lines.append(f"split {k} of {state} by {action} made here (after experience "
                         f"{made - 1}): {rec.get('rule')}")
            levels.append("WARN")
        order = np.argsort(np.asarray(idx, dtype=np.int64), kind="stable")
        rule = rec.get("rule")
        doc = (f"# split {k}: state `{state}`, skill `{action}`\n\n"
               f"- kind: {rec.get('kind')}\n- rule: `{rule}`\n"
               f"- children: {', '.join(str(c) for c in rec.get('children', []))}\n"
               f"- made after experience {made - 1}\n- p-value: {rec.get('p_value')}\n"
               f"- coverage: {rec.get('coverage')}\n\n"
               f"Its evidence: the {len(evidence)} "
               f"replayed experience(s) of `{action}` from `{state}` before it, the rows of "
               f"this entity.\n")
        out.append(Entity(f"{SPLITS}/{k}", [idx[j] for j in order], [lines[j] for j in order],
                          [levels[j] for j in order], doc, evidence))
    return out


def send_provenance(rec: Any, prov: Provenance | None, sel: Sequence[int],
                    sim_end: np.ndarray) -> int:
    """Send the provenance entities (rows at their experiences, static document and indices);
    returns how many entities were sent."""
    import rerun as rr

    from afford.replay.senders import indexes

    if prov is None or not sel:
        return 0
    sel_arr = np.asarray(sel, dtype=np.int64)
    ents = entities(prov, sel)
    for ent in ents:
        rec.log(ent.path, rr.TextDocument(ent.document, media_type=rr.MediaType.MARKDOWN),
                rr.AnyValues(experiences=np.asarray(ent.experiences, dtype=np.int64)),
                static=True)
        if ent.exp:
            sim = sim_end[np.searchsorted(sel_arr, np.asarray(ent.exp, dtype=np.int64))]
            rec.send_columns(ent.path, indexes=indexes(ent.exp, sim),
                             columns=rr.TextLog.columns(text=ent.text, level=ent.level))
    return len(ents)
