"""Featurizing experiences as they stream in, keeping only feature rows (no snapshots).

:class:`SkillFeatures` is what ``afford learn-conditions`` fills while it reads a log, so that
its memory is the feature rows and not the experiences: about one row of
``language.space.dim`` floats per experience (a source row equal, bit for bit, to the previous
destination row is shared). :func:`afford.conditions.learn.learn_conditions_from_features`
learns from it exactly what :func:`~afford.conditions.learn.learn_conditions` learns from the
same experiences.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from afford.conditions.features import FeatureLanguage
from afford.errors import AffordError
from afford.types import Experience

OUTCOME_CLASSES: tuple[str, ...] = ("failure", "success")


class RowGather:
    """``X[kind]`` of one action, gathered from a :class:`RowTable` when asked."""

    def __init__(self, table: RowTable, rows: dict[str, np.ndarray]) -> None:
        self.table, self.rows = table, rows

    def __getitem__(self, kind: str) -> np.ndarray:
        return self.table.take(self.rows[kind])

    def take(self, kind: str, idx: np.ndarray) -> np.ndarray:
        """``self[kind][idx]`` without gathering the rest."""
        return self.table.take(self.rows[kind][idx])


class RowTable:
    """Feature rows in blocks of :attr:`BLOCK` rows (no copy of the whole table, ever).

    A full block is stored column by column, each column in the narrowest float type that
    holds its values exactly (booleans, categories and counts fit float16), so the table
    costs about half of its float64 size; :meth:`take` gives float64 rows, value for value.
    """

    BLOCK = 1 << 16

    def __init__(self, dim: int) -> None:
        self.dim = dim
        self.blocks: list[list[np.ndarray]] = []  # sealed: one array per column
        self._open = np.empty((self.BLOCK, dim), dtype=np.float64)
        self._fill = 0
        self.n = 0

    def add(self, rows: np.ndarray) -> np.ndarray:
        """Append ``rows``; their indices."""
        start, k = self.n, 0
        while k < len(rows):
            m = min(len(rows) - k, self.BLOCK - self._fill)
            self._open[self._fill:self._fill + m] = rows[k:k + m]
            self._fill += m
            self.n += m
            k += m
            if self._fill == self.BLOCK:
                self._seal()
        return np.arange(start, self.n, dtype=np.int64)

    def _seal(self) -> None:
        block = self._open[:self._fill]
        cols = []
        for c in range(self.dim):
            col = block[:, c]
            for dt in (np.float16, np.float32):
                small = col.astype(dt)
                if np.array_equal(small.astype(np.float64), col, equal_nan=True):
                    cols.append(small)
                    break
            else:
                cols.append(col.copy())
        self.blocks.append(cols)
        self._fill = 0

    def seal(self) -> None:
        """Store the last, partly filled block compactly too (no more rows after this)."""
        if self._fill:
            self._seal()
        self._open = np.empty((0, self.dim), dtype=np.float64)

    def take(self, idx: np.ndarray) -> np.ndarray:
        out = np.empty((len(idx), self.dim), dtype=np.float64)
        blk, off = np.divmod(np.asarray(idx, dtype=np.int64), self.BLOCK)
        for b in np.unique(blk):
            sel = blk == b
            o = off[sel]
            if b < len(self.blocks):
                for c, col in enumerate(self.blocks[int(b)]):
                    out[sel, c] = col[o]
            else:
                out[sel] = self._open[o]
        return out


class SkillFeatures:
    """Experiences featurized as they stream in (``add``), kept as feature rows only.

    Per skill: the row of each experience's source and destination snapshot and its outcome,
    in the order added. A source snapshot whose feature row is bit-for-bit the previous
    destination's (the next step of an episode) shares that row, so a long log costs about one
    row of ``language.space.dim`` floats per experience. :func:`learn_conditions_from_features`
    gives exactly what :func:`learn_conditions` gives on the same experiences.
    """

    def __init__(self, skills: Sequence[str], language: FeatureLanguage,
                 batch: int = 1024) -> None:
        self.skills = tuple(skills)
        self.language = language
        self.batch = batch
        self.table = RowTable(language.space.dim)
        self._pending: list[Experience] = []
        self._last_dest: np.ndarray | None = None  # feature row (int64 view) and its index
        self._last_index = -1
        self._src: dict[str, list[np.ndarray]] = {a: [] for a in self.skills}
        self._dest: dict[str, list[np.ndarray]] = {a: [] for a in self.skills}
        self._y: dict[str, list[np.ndarray]] = {a: [] for a in self.skills}
        self.n = 0
        self._data: dict[str, tuple[dict[str, np.ndarray], np.ndarray]] | None = None

    def add(self, e: Experience) -> None:
        if self._data is not None:
            raise ValueError("SkillFeatures: add() after data()")
        if e.action not in self._src:
            raise AffordError(f"experience (episode {e.episode}, step {e.step}): action expected "
                              f"one of {', '.join(self.skills)}, got {e.action!r}")
        if e.outcome not in OUTCOME_CLASSES:
            raise AffordError(f"experience (episode {e.episode}, step {e.step}): outcome expected "
                              f"success or failure, got {e.outcome!r}")
        self._pending.append(e)
        self.n += 1
        if len(self._pending) >= self.batch:
            self._flush()

    def _flush(self) -> None:
        exps, self._pending = self._pending, []
        if not exps:
            return
        lang = self.language
        S = lang.featurize([e.src for e in exps])
        D = lang.featurize([e.dest for e in exps])
        m = len(exps)
        prev = np.empty_like(D)
        prev[1:] = D[:-1]
        same = np.zeros(m, dtype=bool)
        bits_s, bits_p = S.view(np.int64), prev.view(np.int64)
        same[1:] = (bits_s[1:] == bits_p[1:]).all(axis=1)
        if self._last_dest is not None:
            same[0] = bool((bits_s[0] == self._last_dest).all())
        rows = np.empty((2 * m, S.shape[1]), dtype=np.float64)
        rows[0::2], rows[1::2] = S, D
        keep = np.ones(2 * m, dtype=bool)
        keep[0::2] = ~same
        idx = np.full(2 * m, -1, dtype=np.int64)
        idx[keep] = self.table.add(rows[keep])
        dest = idx[1::2]
        src = idx[0::2].copy()
        src[same] = np.concatenate([[self._last_index], dest[:-1]])[same]
        self._last_dest = D[-1].view(np.int64).copy()
        self._last_index = int(dest[-1])
        actions = np.array([self.skills.index(e.action) for e in exps])
        ok = np.array([e.outcome == "success" for e in exps])
        for k, a in enumerate(self.skills):
            sel = actions == k
            if sel.any():
                self._src[a].append(src[sel].astype(np.int32))
                self._dest[a].append(dest[sel].astype(np.int32))
                self._y[a].append(ok[sel])

    def data(self) -> dict[str, tuple[dict[str, np.ndarray], np.ndarray]]:
        """Per skill: ({"pre": source rows, "ind": destination rows}, outcomes).

        The outcomes are an object array of the two shared strings ``"success"`` /
        ``"failure"`` (8 bytes each, not a string apiece). Adding ends here."""
        if self._data is not None:
            return self._data
        self._flush()
        self.table.seal()
        labels = np.array(OUTCOME_CLASSES, dtype=object)  # failure, success
        out = {}
        for a in self.skills:
            def cat(parts: list[np.ndarray], dt: type) -> np.ndarray:
                return np.concatenate(parts) if parts else np.zeros(0, dtype=dt)

            ok = cat(self._y[a], bool)
            rows = {"pre": cat(self._src[a], np.int32), "ind": cat(self._dest[a], np.int32)}
            self._src[a], self._dest[a], self._y[a] = [], [], []
            out[a] = (rows, labels[ok.astype(np.intp)])
        self._data = out
        return out

    def gather(self, rows: dict[str, np.ndarray]) -> RowGather:
        """``X[kind]`` of one skill's ``rows`` (from :meth:`data`), gathered when asked."""
        return RowGather(self.table, rows)

