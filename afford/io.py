"""Atomic file output: write to a temporary file in the same folder, fsync, rename.

The temporary file is created with mode 0o666 filtered by the umask, as ``open(path, "w")``
creates a file (``tempfile.mkstemp`` would make every output private, ``-rw-------``).
"""

from __future__ import annotations

import csv
import io
import json
import os
import secrets
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import IO, Any

import yaml


def atomic_write(path: Path | str, write: Callable[[IO[Any]], None], binary: bool = False) -> Path:
    """Call ``write(f)`` on a temp file next to ``path`` and atomically rename it into place."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = _create_temp(path)
    try:
        with os.fdopen(fd, "wb" if binary else "w", **({} if binary else {"encoding": "utf-8"})) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def _create_temp(path: Path) -> tuple[int, Path]:
    """A new file ``.NAME.XXXXXXXX.tmp`` next to ``path``, opened for writing; its mode is what
    the umask gives (0o666 & ~umask), like any file ``open`` creates."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    for _ in range(100):
        tmp = path.parent / f".{path.name}.{secrets.token_hex(4)}.tmp"
        try:
            return os.open(tmp, flags, 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(f"{path.parent}: no free temporary name for {path.name}")


def write_text(path: Path | str, text: str) -> Path:
    return atomic_write(path, lambda f: f.write(text))


def write_bytes(path: Path | str, data: bytes) -> Path:
    return atomic_write(path, lambda f: f.write(data), binary=True)


#: libyaml's emitter when PyYAML was built with it (3-4x faster on a run's policy.yaml); it
#: writes the same text as the pure-Python SafeDumper (tests/test_config.py compares them)
_DUMPER: Any = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def yaml_text(data: Any, **kwargs: Any) -> str:
    """``yaml.safe_dump(data, **kwargs)``, through libyaml when available."""
    return yaml.dump(data, Dumper=_DUMPER, **kwargs)


def write_yaml(path: Path | str, data: Any, header: str = "") -> Path:
    text = yaml_text(data, sort_keys=False, allow_unicode=True, width=100)
    return write_text(path, (header + "\n" if header else "") + text)


def write_json(path: Path | str, data: Any) -> Path:
    return write_text(path, json.dumps(data, indent=1, sort_keys=False) + "\n")


def write_csv(path: Path | str, header: Sequence[str], rows: Iterable[Sequence[Any]]) -> Path:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return write_text(path, buf.getvalue())
