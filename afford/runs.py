"""Run folders and run metadata: the helpers every stage shares.

A *run folder* holds one stage's outputs and the resolved ``config.yaml`` it ran with. Seeds are
never global: every stochastic part gets its own :class:`numpy.random.Generator` derived from
the run seed (:mod:`afford.seeds`: ``episode_rng`` for layouts, ``stream_rng`` for a named
stream such as a policy).

Outputs appear whole or not at all. A stage writes its run folder ``DIR`` as a hidden sibling
``.DIR.tmp-XXXXXXXX`` (:func:`staged_run_dir`) that is renamed to ``DIR`` when the stage has
finished; an error or an interrupt (Ctrl-C, SIGTERM through the CLI) removes it, so a folder
named ``DIR`` always holds a finished run. Only a hard kill (SIGKILL, power loss) leaves the
temporary folder behind: its ``experiences.mcap`` is crash-safe (flushed in chunks) and can be
salvaged, e.g. ``afford learn-conditions --salvage .DIR.tmp-XXXXXXXX`` or ``afford replay`` on
it; a later run into the same folder warns about it. Files that sit next to other outputs
(``conditions.yaml`` and its side files, ``replay.rrd``) are written to a temporary folder and
moved into place at the end (:func:`staged_files`), the main file last.

An existing output is never mixed with a new one: writing into a folder that already holds a
run, or over an existing output file, is refused unless ``force`` (``--force``) is given, and
then the old run is replaced whole (:func:`check_new_run_dir`, :func:`check_new_files`). A
folder that is not empty but holds no run is never replaced.
"""

from __future__ import annotations

import glob
import os
import shutil
import tempfile
import time
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from afford.errors import AffordError

#: Files that make a folder a run folder (the outputs of every stage, an experiment's config);
#: the first one found is named when writing into the folder is refused.
RUN_FILES = ("experiences.mcap", "config.yaml", "conditions.yaml", "learning_curve.csv",
             "policy.yaml", "state_space.json", "done.json", "replay.rrd", "experiment.yaml")
#: Longest output name accepted, in bytes (the temporary names add about 20).
MAX_NAME = 200


def new_run_path(prefix: str, root: Path | str = "runs") -> Path:
    """An unused name ``runs/<prefix>-<timestamp>[-k]`` (not created: a staged run creates it)."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    root = Path(root)
    for k in range(1000):
        d = root / (f"{prefix}-{stamp}" + (f"-{k}" if k else ""))
        if not d.exists() and not _leftovers(d):
            return d
    raise AffordError(f"{root}: could not find a name for a new run folder")


def run_metadata(kind: str, seed: int, world: str, resolved_yaml: str,
                 **extra: str) -> dict[str, dict[str, str]]:
    """MCAP metadata records of a run: ``afford`` (versions, kind, seed, world) and ``config``."""
    from afford import __version__
    from afford.logs import SCHEMA_VERSION

    info: dict[str, Any] = {"schema_version": SCHEMA_VERSION, "afford_version": __version__,
                            "kind": kind, "seed": str(seed), "world": world, **extra}
    return {"afford": {k: str(v) for k, v in info.items()}, "config": {"yaml": resolved_yaml}}


# ---------------------------------------------------------------------------------------------
# Checking output paths, and writing outputs whole (see the module docstring)
# ---------------------------------------------------------------------------------------------
def holds_run(folder: Path) -> str | None:
    """The first of :data:`RUN_FILES` in ``folder``, or None."""
    return next((name for name in RUN_FILES if (folder / name).exists()), None)


def check_creatable(path: Path, option: str = "--out") -> None:
    """One-line error unless ``path`` can be created: a name of sensible length, no file where
    a folder above it should be, and the nearest existing folder above it writable."""
    path = Path(path)
    if len(os.fsencode(path.name)) > MAX_NAME:
        raise AffordError(f"{option} {path}: expected a name of at most {MAX_NAME} bytes")
    above = path.parent
    while not above.exists() and above != above.parent:
        above = above.parent
    if not above.is_dir():
        raise AffordError(f"{option} {path}: cannot create it: {above} is a file, not a folder")
    if not os.access(above, os.W_OK | os.X_OK):
        raise AffordError(f"{option} {path}: cannot create it: {above} is not writable")


def check_new_run_dir(path: Path, force: bool = False, option: str = "--out") -> None:
    """One-line error unless ``path`` may become a run folder: a new name or an empty folder,
    or, with ``force``, a folder holding a run (to be replaced whole). Never the current folder
    or one above it, nor a non-empty folder that holds no run."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise AffordError(f"{option} {path}: expected a folder, got a file")
    check_creatable(path, option)
    here, full = Path.cwd().resolve(), path.resolve()
    if full == here or full in here.parents:
        raise AffordError(f"{option} {path}: expected a new folder, not the current folder or "
                          f"one above it")
    if path.is_dir() and any(path.iterdir()):
        marker = holds_run(path)
        if marker is None:
            raise AffordError(f"{path}: not empty and holds no run; expected a new or empty "
                              f"folder")
        if not force:
            raise AffordError(f"{path}: already holds a run ({marker}); use --force to replace "
                              f"it")


def check_resumable_dir(path: Path, marker: str, option: str = "--out") -> None:
    """One-line error unless ``path`` may hold a resumable run (``afford experiment``): a new
    name, an empty folder, or a folder holding ``marker`` (the run to resume)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise AffordError(f"{option} {path}: expected a folder, got a file")
    check_creatable(path, option)
    if path.is_dir() and any(p.name != LOCK for p in path.iterdir()) \
            and not (path / marker).is_file():
        raise AffordError(f"{path}: not empty and holds no {marker}; expected a new or empty "
                          f"folder, or one to resume")


def check_new_files(main: Path, others: Sequence[Path] = (), force: bool = False,
                    option: str = "--out") -> None:
    """One-line error unless the output file ``main`` and its side files ``others`` (in the
    same folder) may be written: no folder in their place, creatable, and, unless ``force``,
    none of them there yet."""
    main = Path(main)
    if main.is_dir():
        raise AffordError(f"{option} {main}: expected a file name, got a folder")
    for p in others:
        if p.is_dir():
            raise AffordError(f"{p}: a folder where {main.name} keeps a file beside it")
    check_creatable(main, option)
    if not force:
        for p in (main, *others):
            if p.exists() or p.is_symlink():
                raise AffordError(f"{p}: already exists; use --force to replace it")


def _leftovers(final: Path) -> list[Path]:
    return sorted(final.parent.glob(f".{glob.escape(final.name)}.tmp-*"))


def _make_parents(folder: Path) -> list[Path]:
    """Create ``folder`` and the folders above it; return the ones created, deepest first."""
    missing = []
    d = folder
    while not d.exists() and d != d.parent:
        missing.append(d)
        d = d.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise AffordError(f"{folder}: cannot create the folder ({e.strerror})") from None
    return missing


def _remove_empty(folders: list[Path]) -> None:
    for d in folders:
        try:
            d.rmdir()
        except OSError:
            return


def _mkdtemp(final: Path, made: list[Path], option: str = "--out") -> Path:
    for attempt in range(3):
        try:
            tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.tmp-", dir=final.parent))
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o777 & ~umask)  # an ordinary folder once it is renamed
            return tmp
        except OSError as e:
            if isinstance(e, FileNotFoundError) and attempt < 2 and not final.parent.exists():
                final.parent.mkdir(parents=True, exist_ok=True)  # a failing sibling removed
                continue  # the (then empty) parent: again
            _remove_empty(made)  # named as given, not the hidden temporary folder
            raise AffordError(f"{option} {final}: cannot create it in {final.parent} "
                              f"({e.strerror})") from None
    raise AssertionError("unreachable")


def _named(e: OSError, tmp: Path, stands_for: Path) -> OSError:
    """``e`` naming the output instead of the temporary folder ``tmp`` that stands for
    ``stands_for`` (a file in ``tmp`` -> the same name in ``stands_for``); an error naming no
    file (a full disk in the log writer) names ``stands_for``."""
    name = e.filename
    if name is None:
        shown = stands_for
    else:
        try:
            shown = stands_for / Path(os.fsdecode(name)).relative_to(tmp)
        except ValueError:
            return e
    return OSError(e.errno, e.strerror or str(e), str(shown))


@contextmanager
def staged_run_dir(final: Path | str, force: bool = False,
                   option: str = "--out") -> Iterator[Path]:
    """``with staged_run_dir(DIR, force) as tmp:`` write the run into ``tmp``.

    ``tmp`` is a new sibling ``.DIR.tmp-XXXXXXXX``. When the block ends normally it is renamed
    to ``DIR`` (over an empty ``DIR``; over a run in ``DIR`` only with ``force``: the old run
    is moved aside, the new one renamed in, the old one deleted). When the block raises (any
    exception, KeyboardInterrupt) ``tmp`` is deleted, with any folders above ``DIR`` that were
    created for it. Checked first with :func:`check_new_run_dir` (one-line errors). A killed
    process leaves ``tmp``: a later run into ``DIR`` warns that its log can be salvaged.
    """
    final = Path(final)
    if final.is_symlink():
        final = final.resolve()
    check_new_run_dir(final, force, option)
    for old in _leftovers(final):
        warnings.warn(f"{old}: left by a killed run into {final} (or one still running); "
                      f"salvage its experiences.mcap (afford learn-conditions --salvage or "
                      f"afford replay read it) or delete the folder", stacklevel=3)
    with _temporary_sibling(final, final, option) as tmp:
        yield tmp
    _move_dir_into_place(tmp, final, force)


@contextmanager
def _temporary_sibling(target: Path, stands_for: Path, option: str = "--out") -> Iterator[Path]:
    """A new hidden folder ``.NAME.tmp-XXXXXXXX`` next to ``target`` (its parents made as
    needed); deleted, with the parents made for it, when the block raises. An OSError of the
    block names the output (``stands_for``: the folder the temporary one stands for), not the
    hidden temporary name (:func:`_named`)."""
    made = _make_parents(target.parent)
    tmp = _mkdtemp(target, made, option)
    try:
        yield tmp
    except OSError as e:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_empty(made)
        named = _named(e, tmp, stands_for)
        if named is e:
            raise
        raise named from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_empty(made)
        raise


def _move_dir_into_place(tmp: Path, final: Path, force: bool) -> None:
    """Rename the finished run ``tmp`` to ``final``; on failure keep it and say where it is."""
    kept = f"; the finished run is kept in {tmp}"
    try:
        if final.is_dir() and any(final.iterdir()):
            marker = holds_run(final)
            if marker is None or not force:
                raise AffordError(f"{final}: filled by something else while this run was "
                                  f"written{kept}")
            aside = Path(tempfile.mkdtemp(prefix=f".{final.name}.old-", dir=final.parent))
            os.rename(final, aside / final.name)
            try:
                os.rename(tmp, final)
            except OSError:
                os.rename(aside / final.name, final)
                raise
            shutil.rmtree(aside, ignore_errors=True)
            return
        try:
            os.rename(tmp, final)  # atomic, also over an empty folder (POSIX)
        except OSError:
            if not (final.is_dir() and not any(final.iterdir())):
                raise
            final.rmdir()  # where rename cannot replace a folder (Windows)
            os.rename(tmp, final)
    except OSError as e:
        raise AffordError(f"{final}: cannot move the run into place ({e.strerror}){kept}") from None


@contextmanager
def staged_files(main: Path | str, others: Sequence[Path] = (), force: bool = False,
                 option: str = "--out") -> Iterator[Path]:
    """``with staged_files(FILE, [SIDE, ...], force) as tmp:`` write ``tmp / FILE.name`` (and
    any of ``tmp / SIDE.name``; side files live in FILE's folder).

    ``tmp`` is a new folder ``.FILE.tmp-XXXXXXXX`` next to FILE. When the block ends normally
    the old FILE is removed first, then each side file is moved in (an old side file the block
    did not write is removed: it described the old FILE), then FILE last, so a FILE on disk
    never sits beside side files of another run. When the block raises, ``tmp`` is deleted
    and the old files stay. Checked first with :func:`check_new_files`.
    """
    main = Path(main)
    if any(p.parent != main.parent for p in others):
        raise ValueError("staged_files: side files must be in the main file's folder")
    check_new_files(main, others, force, option)
    with _temporary_sibling(main, main.parent, option) as tmp:
        yield tmp
    kept = f"the new files are kept in {tmp}"
    if not force:  # another run may have written them meanwhile: never replace its output
        for p in (main, *others):
            if p.exists() or p.is_symlink():
                raise AffordError(f"{p}: written by another run while this one ran; {kept} "
                                  f"(use --force to replace it)")
    try:
        main.unlink(missing_ok=True)
        for p in others:
            if (tmp / p.name).exists():
                os.replace(tmp / p.name, p)
            else:
                p.unlink(missing_ok=True)
        if force:
            os.replace(tmp / main.name, main)
        else:  # no-clobber and atomic: a link fails if another run's file appeared meanwhile
            try:
                os.link(tmp / main.name, main)
            except FileExistsError:
                raise
            except OSError:  # a file system without hard links: checked just above
                os.replace(tmp / main.name, main)
            else:
                os.unlink(tmp / main.name)
    except FileExistsError:
        raise AffordError(f"{main}: written by another run while this one ran; {kept} (use "
                          f"--force to replace it)") from None
    except OSError as e:
        raise AffordError(f"{main}: cannot move the output into place ({e.strerror}); "
                          f"{kept}") from None
    shutil.rmtree(tmp, ignore_errors=True)


#: The lock file of a folder a run writes into over time (``afford experiment``): hidden, it
#: holds the pid of the process that holds the lock.
LOCK = ".afford.lock"


@contextmanager
def folder_lock(folder: Path | str, what: str) -> Iterator[None]:
    """Hold an exclusive lock on ``folder`` (created if needed) while the block runs, so that a
    second process writing into it (``what``, e.g. ``afford experiment``) fails at once with a
    one-line error, before it writes anything, instead of mixing its files with the first's.

    The lock is ``flock`` on ``FOLDER/.afford.lock`` (released by the kernel if the process
    dies; a lock file left by a killed run is reused). The file is removed when the block
    ends, and so is ``folder`` if this call created it and nothing else was written. Without
    ``fcntl`` (Windows) nothing is locked."""
    folder = Path(folder)
    made = _make_parents(folder)
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows
        yield
        return
    path = folder / LOCK
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as e:
            _remove_empty(made)
            raise AffordError(f"{folder}: cannot create the lock file {LOCK} ({e.strerror})"
                              ) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            try:
                pid = os.read(fd, 32).decode("ascii", "replace").strip() or "?"
            finally:
                os.close(fd)
            raise AffordError(f"{folder}: another {what} is writing into this folder (pid {pid}); "
                              f"wait for it to finish, or choose another --out") from None
        try:  # the holder may have removed the file between our open and our lock: again
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        try:
            os.unlink(path)
        except OSError:
            pass
        os.close(fd)
        _remove_empty(made)
