"""State representations: functions from a sensory snapshot to an internal-state label.

Every representation compared in the paper (section 4) sits behind :class:`Representation`:

- ``acquired`` — learned outcome conditions plus task-specific splits (this module, for every
  world);
- a world's own comparison representations, declared in its ``WorldKind.representations``
  (foraging: ``expert``, the five states of Figure 2(a), and ``discretized:N``;
  ``afford/worlds/foraging/representations.py``).

A spec is ``kind[:argument]``; :func:`build_representation` resolves it for a world.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from afford.errors import AffordError
from afford.worlds.representation import Representation


def parse_spec(spec: object, choices: Sequence[str] = ("acquired",),
               syntax: Sequence[str] | None = None) -> tuple[str, str | None]:
    """Split a representation spec ``kind[:argument]`` and check that the kind is a choice."""
    if not isinstance(spec, str) or not spec.strip():
        raise bad_spec(spec, syntax or choices)
    kind, sep, arg = spec.strip().partition(":")
    if kind not in choices or (sep and not arg):
        raise bad_spec(spec, syntax or choices)
    return kind, (arg if sep else None)


def bad_spec(spec: object, syntax: Sequence[str]) -> AffordError:
    """The one-line error for a representation spec, listing the accepted forms."""
    forms = [f"'{s}'" for s in syntax]
    listed = forms[0] if len(forms) == 1 else ", ".join(forms[:-1]) + " or " + forms[-1]
    return AffordError(f"representation: expected {listed}, got {spec!r}")


def representation_choices(world_kind: Any) -> tuple[str, ...]:
    """The representation kinds a world offers: ``acquired`` plus its own comparisons."""
    return ("acquired", *world_kind.representations)


def representation_syntax(world_kind: Any) -> tuple[str, ...]:
    """How each representation kind is written (a factory's ``syntax`` attribute, else its name)."""
    return ("acquired", *(getattr(f, "syntax", k) for k, f in world_kind.representations.items()))


def check_spec(spec: str, world_kind: Any) -> tuple[str, str | None]:
    """Validate a spec for a world without building it: (kind, argument)."""
    return parse_spec(spec, representation_choices(world_kind), representation_syntax(world_kind))


def build_representation(spec: str, world_kind: Any, world_cfg: Any,
                         acquired: Representation | None = None) -> Representation:
    """Build the representation named by ``spec`` for a world.

    ``acquired`` is the learned representation (it needs learned conditions, made by the
    caller); ``'acquired'`` returns it and is an error when it is not given. A world's factory
    raises ``ValueError`` for a bad argument.
    """
    kind, arg = check_spec(spec, world_kind)
    if kind != "acquired":
        try:
            return world_kind.representations[kind](arg, world_cfg)
        except ValueError as e:  # the factory's reason: "expected N in [0.01, 100000] (mm)"
            raise AffordError(f"{bad_spec(spec, representation_syntax(world_kind))}: "
                              f"{' '.join(str(e).split())}") from None
    if arg is not None:
        raise bad_spec(spec, representation_syntax(world_kind))
    if acquired is None:
        raise AffordError(
            "representation 'acquired': expected learned outcome conditions to build it from, "
            "got none"
        )
    return acquired


class AcquiredRepresentation(Representation):
    """Learned outcome conditions (eq. 6) refined by task-specific splits (paper 3.2).

    The base label is the internal-state string of the learned conditions, e.g. ``11110011``.
    Each split replaces one label L by ``L:0`` / ``L:1`` according to a rule classifier over
    the snapshot (``:1`` is the block with the higher value or reinforcement); splits are
    applied in the order they were made, so children can be split again (``L:1:0``).
    """

    name = "acquired"

    def __init__(self, conditions: Any) -> None:
        self.conditions = conditions
        self._featurize = conditions.language.featurize
        self.splits: list[tuple[str, Any]] = []  # (state label, RuleList predicting 0/1)

    def add_split(self, state: str, rule_list: Any) -> tuple[str, str]:
        self.splits.append((state, rule_list))
        return f"{state}:0", f"{state}:1"

    def remove_split(self, i: int) -> None:
        """Undo split ``i`` (its children were not split again: the splitter's rule)."""
        del self.splits[i]

    def replace_split(self, i: int, rule_list: Any) -> None:
        self.splits[i] = (self.splits[i][0], rule_list)

    def labels_of_features(self, X: np.ndarray, upto: int | None = None) -> list[str]:
        """Labels from a feature matrix made by the conditions' feature language.

        ``upto`` applies only the first ``upto`` splits (the labels before split ``upto``).
        """
        labels = np.asarray(self.conditions.state_of_features(X), dtype=object)
        for state, rl in self.splits[:upto]:
            rows = np.flatnonzero(labels == state)
            if rows.size == 0:
                continue
            pred = rl.predict(X[rows])
            for r, p in zip(rows, pred, strict=True):
                labels[r] = f"{state}:{int(p)}"
        return [str(s) for s in labels]

    def label_of_row(self, x: np.ndarray) -> str:
        """:meth:`labels_of_features` of one feature row (the same label, without numpy's
        per-call cost: the online learner labels one snapshot per experience)."""
        row = x.tolist()
        label = self.conditions.state_of_row(row)
        for state, rl in self.splits:
            if label == state:
                label = f"{state}:{int(rl.region_labels[rl.region_of_row(row)])}"
        return label

    def features(self, snapshots: Iterable[Any]) -> np.ndarray:
        return self._featurize(list(snapshots))

    def label(self, snapshot: Any) -> str:
        return self.label_of_row(self._featurize([snapshot])[0])

    def labels(self, snapshots: Iterable[Any]) -> list[str]:
        return self.labels_of_features(self._featurize(list(snapshots)))
