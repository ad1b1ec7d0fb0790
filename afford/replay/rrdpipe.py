"""The ``.rrd`` file of ``afford replay``, written through a pipe (:class:`RrdPipe`).

Rerun's own file sink writes from a thread of Rerun's; when a write fails there (a full disk, a
file-size limit) Rerun logs it and the recording ends in ``RuntimeError: Flush timed out`` or
``File-writer thread shut down prematurely``, or the process cannot exit. So Rerun's file sink
writes into a named pipe in the system's temporary folder, and a thread here copies the pipe
into the file: every failed write is an :class:`OSError` of this process, naming the output.
"""

from __future__ import annotations

import errno
import os
import tempfile
import threading
from pathlib import Path
from typing import Any


def _close_quietly(f: Any) -> None:
    """Close a file whose writes failed (closing flushes its buffer, which fails again)."""
    try:
        f.close()
    except OSError:
        try:
            os.close(f.fileno())
        except (OSError, ValueError):
            pass


class RrdPipe:
    """Rerun's file sink writes into a pipe; a thread here copies the pipe to the ``.rrd``.

    Rerun writes its file from a thread of its own, and a failed write there (a full disk, a
    file-size limit such as ``ulimit -f``) ended in a log line, ``RuntimeError: Flush timed
    out`` or ``File-writer thread shut down prematurely``, and could leave the process unable
    to exit. Through the pipe, Rerun's writes never fail: the copy here does, with an
    :class:`OSError` that :meth:`close` raises naming the output (``name``, the ``--out``
    path, not the temporary one); after a failed write the pipe is still drained, so Rerun
    never blocks. Without named pipes (Windows) Rerun writes the file itself."""

    def __init__(self, path: Path, name: Path) -> None:
        import rerun as rr

        self.path, self.name = path, name
        self.error: OSError | None = None
        self.thread: threading.Thread | None = None
        self._dir: tempfile.TemporaryDirectory[str] | None = None
        try:
            self._dir = tempfile.TemporaryDirectory(prefix="afford-replay-")
            self.fifo = Path(self._dir.name) / "rrd.pipe"
            os.mkfifo(self.fifo, 0o600)
        except (AttributeError, OSError):  # no named pipes here: Rerun writes the file itself
            self.cleanup()
            self.sink = rr.FileSink(str(path))
            return
        self.thread = threading.Thread(target=self._copy, name="afford-rrd-pipe", daemon=True)
        self.thread.start()
        self.sink = rr.FileSink(str(self.fifo))

    def _fail(self, e: OSError) -> None:
        if self.error is None:
            self.error = OSError(e.errno, e.strerror, str(self.name))

    def _copy(self) -> None:
        try:
            with open(self.fifo, "rb", buffering=0) as src:  # until Rerun opens it
                try:
                    dst: Any = open(self.path, "wb")  # noqa: SIM115 - closed below
                except OSError as e:
                    self._fail(e)
                    dst = None
                while chunk := src.read(1 << 16):
                    if dst is None:
                        continue  # keep draining: Rerun must never block on the pipe
                    try:
                        dst.write(chunk)
                    except OSError as e:
                        self._fail(e)
                        _close_quietly(dst)
                        dst = None
                if dst is not None:
                    try:
                        dst.flush()
                        os.fsync(dst.fileno())
                        dst.close()
                    except OSError as e:
                        self._fail(e)
                        _close_quietly(dst)
        except OSError as e:
            self._fail(e)

    def check(self) -> None:
        """Raise the copy's first write error, if any (the disk filled up: stop)."""
        if self.error is not None:
            raise self.error

    def _unblock(self) -> None:
        """Open the pipe's writing end once (non-blocking), so a reader still waiting for
        Rerun to open it sees the end of the file."""
        try:
            os.close(os.open(self.fifo, os.O_WRONLY | os.O_NONBLOCK))
        except OSError:
            pass

    def close(self, timeout: float = 60.0) -> None:
        """Wait for the copy (Rerun has closed its end); raise its first write error."""
        if self.thread is not None:
            self.thread.join(timeout)
            if self.thread.is_alive():
                self._unblock()
                self.thread.join(1.0)
                raise OSError(errno.ETIMEDOUT, f"the recording was not finished within "
                                               f"{timeout:.0f} s", str(self.name))
        self.cleanup()
        if self.error is not None:
            raise self.error

    def cleanup(self) -> None:
        if self.thread is not None and self.thread.is_alive():
            self._unblock()
            self.thread.join(5.0)
        if self._dir is not None:
            self._dir.cleanup()
            self._dir = None
