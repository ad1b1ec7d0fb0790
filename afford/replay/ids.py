"""Rerun recording ids and names of replays: one recording per run (the viewer merges
recordings that share an id)."""

from __future__ import annotations

import uuid
from pathlib import Path


def recording_id(log_path: Path) -> str:
    """The Rerun recording id of a replay of ``log_path``: a UUID 5 of the log's resolved path
    (``RUN/experiences.mcap``), so two runs never share one (the viewer would merge them: every
    experiment job folder is ``seed-N``) while replays of one run are one recording."""
    uri = Path(log_path).resolve().as_uri()
    return f"afford-replay-{uuid.uuid5(uuid.NAMESPACE_URL, uri)}"


def recording_name(log_path: Path) -> str:
    """The viewer's name of a replay: the run folder's name (a bare log's file name), for a run
    in an experiment the path below ``jobs/`` (``train/forage/acquired/seed-0``)."""
    path = Path(log_path).resolve()
    if path.name != "experiences.mcap":
        return path.name
    parts = path.parent.parts
    return "/".join(parts[len(parts) - parts[::-1].index("jobs"):]) if "jobs" in parts[:-1] \
        else parts[-1]


__all__ = ["recording_id", "recording_name"]
