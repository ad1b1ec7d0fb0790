"""Jobs of ``afford experiment`` and their ``done.json`` markers.

A :class:`Job` is one stage run (``simulate``, ``conditions`` or ``train``) with its own run
folder and parameters. It is finished when every output of its kind exists and its ``done.json``
marker, written atomically after everything else (:func:`mark_done`), records the same kind and
parameters (:func:`is_done`). Paths inside the experiment folder are stored in the marker as
``{experiment}/jobs/...`` (:func:`portable_params`), so a moved or renamed experiment folder
still resumes. Running a job is :func:`afford.experiment.run_job`.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from afford.io import write_json

DONE = "done.json"


@dataclass(frozen=True)
class Job:
    """One stage run: ``kind`` in simulate | conditions | train, its folder and parameters."""

    kind: str
    name: str
    run_dir: str
    params: dict[str, Any] = field(hash=False, default_factory=dict)

    @property
    def path(self) -> Path:
        return Path(self.run_dir)


@dataclass
class JobResult:
    """What running (or skipping) one job gave: ``info`` is the stage's short result."""

    job: Job
    ok: bool
    seconds: float
    skipped: bool = False
    error: str = ""
    info: dict[str, Any] = field(default_factory=dict)


OUTPUTS: dict[str, tuple[str, ...]] = {
    "simulate": ("experiences.mcap", "config.yaml"),
    "conditions": ("conditions.yaml",),
    "conditions+convergence": ("conditions.yaml", "convergence.csv", "convergence.png"),
    "train": ("learning_curve.csv", "state_space.json", "policy.yaml", "config.yaml"),
}


def job_outputs(job: Job) -> tuple[str, ...]:
    """The files a finished job of this kind has (each non-empty)."""
    if job.kind == "conditions" and job.params.get("convergence"):
        return OUTPUTS["conditions+convergence"]
    return OUTPUTS[job.kind]


def portable_params(job: Job) -> dict[str, Any]:
    """``job.params`` with paths inside the experiment folder written relative to it
    (``{experiment}/jobs/...``), so a moved or renamed experiment folder still resumes."""
    root = next((p.parent for p in job.path.resolve().parents if p.name == "jobs"), None)
    if root is None:
        return job.params
    prefix = str(root) + os.sep

    def conv(v: Any) -> Any:
        if isinstance(v, str) and v.startswith(prefix):
            return "{experiment}/" + v[len(prefix):].replace(os.sep, "/")
        if isinstance(v, dict):
            return {k: conv(x) for k, x in v.items()}
        if isinstance(v, list):
            return [conv(x) for x in v]
        return v

    return {k: conv(v) for k, v in job.params.items()}


def is_done(job: Job) -> bool:
    """Finished: the ``done.json`` marker holds the same parameters and every output exists."""
    marker = job.path / DONE
    if not marker.is_file():
        return False
    try:
        done = json.loads(marker.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    # markers written before paths were stored relative to the experiment hold absolute ones
    if done.get("kind") != job.kind or done.get("params") not in (portable_params(job), job.params):
        return False
    return all((job.path / f).is_file() and (job.path / f).stat().st_size > 0
               for f in job_outputs(job))


def mark_done(job: Job, seconds: float, info: dict[str, Any]) -> Path:
    """Write the job's ``done.json`` (atomically; the last file a job writes)."""
    return write_json(job.path / DONE, {"kind": job.kind, "name": job.name,
                                        "params": portable_params(job),
                                        "seconds": round(seconds, 3), "info": info,
                                        "finished": time.strftime("%Y-%m-%dT%H:%M:%S")})


__all__ = ["DONE", "OUTPUTS", "Job", "JobResult", "is_done", "job_outputs", "mark_done",
           "portable_params"]
