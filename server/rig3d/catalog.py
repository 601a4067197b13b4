"""The runs the 3D rig can replay: succeeded ``rig`` jobs and their stored logs."""

from __future__ import annotations

from pathlib import Path

from sqlalchemy.engine import Engine
from sqlmodel import select

from .. import artifacts
from ..db import read_session
from ..models import Artifact, Job, JobState
from .replay import REQUIRED, Replay

MAX_LISTED = 200
"""Newest runs offered in the viewer's list."""


def run_label(params: dict) -> str:
    """A short label of a rig job from its parameters, with units."""
    method = str(params.get("method", "?")).upper()
    star = "*" if params.get("star") else ""
    tau = params.get("tau_ref")
    f = params.get("f_hz")
    parts = [f"{method}{star}"]
    if tau is not None:
        parts.append(f"{float(tau):g} Nm")
    if f is not None:
        parts.append(f"{float(f):g} Hz")
    return " ".join(parts)


class DbRunCatalog:
    """Rig jobs in the server's database; their arrays from the artifact store."""

    def __init__(self, engine: Engine, root: Path) -> None:
        self.engine = engine
        self.root = Path(root)

    def runs(self) -> list[tuple[int, str]]:
        with read_session(self.engine) as s:
            jobs = s.exec(
                select(Job)
                .where(Job.kind == "rig", Job.state == JobState.succeeded)
                .order_by(Job.id.desc())  # type: ignore[union-attr]
                .limit(MAX_LISTED)
            ).all()
            return [(int(j.id), run_label(j.params or {})) for j in jobs]

    def load(self, job_id: int) -> Replay:
        with read_session(self.engine) as s:
            job = s.get(Job, job_id)
            if job is None or job.kind != "rig":
                raise KeyError(f"job {job_id} is not a rig run")
            if job.state != JobState.succeeded:
                raise KeyError(f"rig job {job_id} has not succeeded ({job.state})")
            rows = s.exec(select(Artifact).where(Artifact.job_id == job_id)).all()
            paths = {r.name.removesuffix(".npy"): r.path for r in rows if r.name.endswith(".npy")}
            label = run_label(job.params or {})
        missing = [k for k in REQUIRED if k not in paths]
        if missing:
            raise KeyError(f"rig job {job_id} has no stored {', '.join(missing)}")
        arrays = {k: artifacts.load_array(self.root, paths[k]) for k in REQUIRED}
        return Replay(arrays, label=f"#{job_id} {label}")
