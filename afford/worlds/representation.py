"""The state-representation interface a world implements for its comparison representations.

A representation maps a sensory snapshot to an internal-state label (a string). A world declares
its own (foraging: ``expert``, ``discretized:N``) in ``WorldKind.representations``; the learned
``acquired`` one is the library's (:mod:`afford.policy.states`), for every world. It lives with
the worlds' interface so that a world imports nothing of the library above it
(tests/test_architecture.py).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterable
from typing import Any


class Representation(ABC):
    """Maps snapshots to internal-state labels (strings)."""

    name: str

    @abstractmethod
    def label(self, snapshot: Any) -> str:
        """The internal state of one snapshot."""

    def labels(self, snapshots: Iterable[Any]) -> list[str]:
        """The internal states of many snapshots (override for a vectorised version)."""
        return [self.label(s) for s in snapshots]
