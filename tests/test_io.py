"""afford/io.py: atomic output files get the permissions the umask gives, as ``open`` does."""

from __future__ import annotations

import os
import stat
from collections.abc import Iterator
from pathlib import Path

import pytest
from typer.testing import CliRunner

from afford.cli import app
from afford.io import write_bytes, write_csv, write_json, write_text, write_yaml


@pytest.fixture
def umask_022() -> Iterator[None]:
    old = os.umask(0o022)
    try:
        yield
    finally:
        os.umask(old)


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@pytest.mark.parametrize("umask", [0o022, 0o027, 0o077, 0o002])
def test_written_files_get_the_mode_the_umask_gives(tmp_path: Path, umask: int) -> None:
    old = os.umask(umask)
    try:
        paths = [write_text(tmp_path / "a.txt", "x"), write_bytes(tmp_path / "b.bin", b"x"),
                 write_json(tmp_path / "c.json", {}), write_yaml(tmp_path / "d.yaml", {"k": 1}),
                 write_csv(tmp_path / "e.csv", ["h"], [[1]])]
        (tmp_path / "plain.txt").write_text("x")  # what an ordinary write gives
    finally:
        os.umask(old)
    expected = _mode(tmp_path / "plain.txt")
    assert expected == 0o666 & ~umask
    assert {p.name: _mode(p) for p in paths} == {p.name: expected for p in paths}
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [p.name for p in paths] + ["plain.txt"])  # no temporary file left


def test_a_failed_write_leaves_no_temporary_file(tmp_path: Path) -> None:
    from afford.io import atomic_write

    def boom(f: object) -> None:
        raise RuntimeError("boom")

    with pytest.raises(RuntimeError):
        atomic_write(tmp_path / "x.json", boom)
    assert list(tmp_path.iterdir()) == []


def test_run_folders_files_are_readable_by_others(tmp_path: Path, umask_022: None) -> None:
    out = tmp_path / "run"
    r = CliRunner().invoke(app, ["simulate", "--experiences", "20", "--seed", "1",
                                 "--out", str(out)])
    assert r.exit_code == 0, r.output
    ga = tmp_path / "ga.yaml"
    ga.write_text("ga: {population: 6, generations: 2, patience: 1, islands: 1}\n")
    r = CliRunner().invoke(app, ["learn-conditions", str(out), "--ga", str(ga)])
    assert r.exit_code == 0, r.output
    modes = {p.relative_to(tmp_path).as_posix(): _mode(p) for p in tmp_path.rglob("*")
             if p != ga}
    assert modes["run"] == 0o755
    assert {k: v for k, v in modes.items() if k != "run"} == {
        k: 0o644 for k in modes if k != "run"}
    assert {"run/config.yaml", "run/conditions.yaml", "run/experiences.mcap"} <= modes.keys()
