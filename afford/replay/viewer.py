"""Viewers: ``--connect URL`` (stream to a running Rerun viewer) and ``--spawn`` (open one).

Neither ever blocks or fails the recording: an unreachable viewer, a missing ``rerun``
executable or a headless machine is reported in one line, and the ``.rrd`` file is written
regardless.
"""

from __future__ import annotations

import os
import re
import shutil
import socket
import subprocess
import sys
from pathlib import Path
from urllib.parse import urlparse

from afford.errors import AffordError

#: A host name (letters, digits, dots, hyphens, underscores) or an IPv6 address.
_HOST = re.compile(r"[A-Za-z0-9_]([A-Za-z0-9._-]*[A-Za-z0-9_])?|[0-9A-Fa-f:.]*:[0-9A-Fa-f:.%A-Za-z]*")


def normalize_url(url: str) -> tuple[str, str, int]:
    """A viewer URL (``rerun+http://host:port/proxy``, ``host:port`` or a port).

    Returns (normalised url, host, port)."""
    u = url.strip()
    if u.isdigit():
        u = f"127.0.0.1:{u}"
    if "://" not in u:
        u = f"rerun+http://{u}"
    p = urlparse(u)
    if p.scheme not in ("rerun", "rerun+http", "rerun+https", "http", "https"):
        raise AffordError(f"--connect: expected a URL like rerun+http://127.0.0.1:9876/proxy, "
                          f"got {url!r}")
    if p.scheme in ("http", "https"):
        p = p._replace(scheme=f"rerun+{p.scheme}")
    host = p.hostname or "127.0.0.1"
    if not _HOST.fullmatch(host) or any(c.isspace() for c in u):  # "not a url": not a host
        raise AffordError(f"--connect: expected a URL like rerun+http://127.0.0.1:9876/proxy, "
                          f"HOST:PORT or a port, got {url!r}")
    try:
        port = p.port or (443 if p.scheme.endswith("https") else 9876)
    except ValueError:
        raise AffordError(f"--connect: bad port in {url!r}") from None
    path = p.path if p.path not in ("", "/") else "/proxy"
    netloc = f"{host}:{port}" if ":" not in host else f"[{host}]:{port}"
    return f"{p.scheme}://{netloc}{path}", host, port


def port_open(host: str, port: int, timeout: float = 1.0) -> bool:
    """True when something accepts TCP connections at ``host:port``."""
    try:
        with socket.create_connection((host, port), timeout=timeout):
            return True
    except OSError:
        return False


def rerun_executable() -> str | None:
    """The ``rerun`` CLI next to this Python (a venv's), else on PATH."""
    cand = Path(sys.executable).parent / ("rerun.exe" if os.name == "nt" else "rerun")
    if cand.exists():
        return str(cand)
    return shutil.which("rerun")


def spawn_viewer(path: Path) -> str:
    """Open ``path`` in a new native viewer; returns the one-line report."""
    exe = rerun_executable()
    if exe is None:
        return f"no `rerun` executable found; open {path} with the Rerun viewer"
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        return f"no display (headless machine); open {path} later with `rerun {path}`"
    try:
        proc = subprocess.Popen([exe, str(path)], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, start_new_session=True)
    except OSError as e:
        return f"could not start the viewer ({e}); open {path} with `rerun {path}`"
    try:
        code = proc.wait(timeout=1.5)
    except subprocess.TimeoutExpired:
        return f"opened {path} in a new Rerun viewer (pid {proc.pid})"
    return f"the viewer exited at once (status {code}); open {path} with `rerun {path}`"
