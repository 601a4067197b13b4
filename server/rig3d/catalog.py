"""The runs the 3D rig can replay: succeeded jobs of the kinds that replay as ``"run"``
(one rig run's stored logs) and the runs kept by jobs of the kinds that replay as
``"runs"`` (the last revolution of every run at one speed), as the registry declares
(:attr:`~ripplelab.server.jobs.base.JobKind.replay`).

A run's key is a run job's id (``12``) or ``"J-K"``, run ``K`` of campaign job ``J``
(``"7-3"``); the viewer's URL carries it (``?run=7-3``).

The files are verified against their rows (:mod:`ripplelab.server.artifacts`): a rig run's
arrays and a campaign's summary are read whole, so by size and sha256; a campaign run's
rows are read from memory-mapped arrays, checked by size and, up to
:data:`~ripplelab.server.artifacts.HASH_BOUND_BYTES` (64 MiB), sha256. A damaged file
is a :class:`~ripplelab.server.artifacts.DamagedArtifact` naming the artifact, which the
viewer shows; the list of runs leaves out a campaign whose summary is damaged.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from sqlalchemy.engine import Engine
from sqlmodel import select

from .. import artifacts
from ..db import read_session
from ..jobs.kinds import kinds_replaying
from ..models import Artifact, Job, JobState
from .replay import REQUIRED, Replay, RunKey, parse_key

MAX_LISTED = 200
"""Newest runs offered in the viewer's list."""
MAX_CAMPAIGNS = 10
"""Newest campaigns whose runs are offered."""
REPLAY_PREFIX = "replay_"
"""Artifact names of a campaign's replay runs (``replay_t.npy``, ...)."""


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


def campaign_run_label(run: dict) -> str:
    """A campaign run's label: stage, configuration, set-point and speed, with units."""
    tau, f = float(run.get("tau_ref", "nan")), float(run.get("f_hz", "nan"))
    return f"campaign {run.get('stage', '?')} {run.get('configuration', '?')} {tau:g} Nm {f:g} Hz"


class DbRunCatalog:
    """Rig and campaign jobs in the server's database; their arrays from the artifact store."""

    def __init__(self, engine: Engine, root: Path) -> None:
        self.engine = engine
        self.root = Path(root)

    def _succeeded(self, s, kinds: list[str], limit: int) -> list[Job]:
        return list(
            s.exec(
                select(Job)
                .where(Job.kind.in_(kinds), Job.state == JobState.succeeded)  # type: ignore[attr-defined]
                .order_by(Job.id.desc())  # type: ignore[union-attr]
                .limit(limit)
            ).all()
        )

    def _campaign_runs(self, s, job_id: int, *, strict: bool = False) -> list[dict]:
        """The replay runs a campaign's summary lists; ``strict``: a damaged summary
        raises DamagedArtifact (else the campaign has none)."""
        row = s.exec(
            select(Artifact).where(Artifact.job_id == job_id, Artifact.name == "summary.json")
        ).first()
        if row is None:
            return []
        try:
            summary = artifacts.verified_json(self.root, row)
        except artifacts.DamagedArtifact:
            if strict:
                raise
            return []
        except ValueError:
            return []
        return list(((summary or {}).get("replay") or {}).get("runs") or [])

    def runs(self) -> list[tuple[RunKey, str]]:
        """(key, label) of every replayable run, newest job first."""
        with read_session(self.engine) as s:
            out: list[tuple[RunKey, str]] = [
                (int(j.id), run_label(j.params or {}))
                for j in self._succeeded(s, kinds_replaying("run"), MAX_LISTED)
            ]
            for j in self._succeeded(s, kinds_replaying("runs"), MAX_CAMPAIGNS):
                for k, r in enumerate(self._campaign_runs(s, int(j.id))):
                    out.append((f"{j.id}-{k}", campaign_run_label(r)))
        return out[:MAX_LISTED]

    def load(self, key: RunKey) -> Replay:
        """The replay of a run by its key (KeyError naming why it cannot be replayed)."""
        k = parse_key(key)
        if k is None:
            raise KeyError(f"{key!r} is not a run: give a rig job's id or campaign-run 'J-K'")
        if isinstance(k, str):
            job_id, run = (int(x) for x in k.split("-"))
            return self._load_campaign_run(job_id, run)
        return self._load_rig(k)

    def _arrays(self, s, job_id: int) -> dict[str, Artifact]:
        rows = s.exec(select(Artifact).where(Artifact.job_id == job_id)).all()
        return {r.name.removesuffix(".npy"): r for r in rows if r.name.endswith(".npy")}

    def _load_rig(self, job_id: int) -> Replay:
        with read_session(self.engine) as s:
            job = s.get(Job, job_id)
            if job is None or job.kind not in kinds_replaying("run"):
                raise KeyError(f"job {job_id} is not a rig run")
            if job.state != JobState.succeeded:
                raise KeyError(f"rig job {job_id} has not succeeded ({job.state})")
            files = self._arrays(s, job_id)
            label = run_label(job.params or {})
        missing = [k for k in REQUIRED if k not in files]
        if missing:
            raise KeyError(f"rig job {job_id} has no stored {', '.join(missing)}")
        arrays = {k: artifacts.verified_array(self.root, files[k]) for k in REQUIRED}
        return Replay(arrays, label=f"#{job_id} {label}")

    def _load_campaign_run(self, job_id: int, run: int) -> Replay:
        with read_session(self.engine) as s:
            job = s.get(Job, job_id)
            if job is None or job.kind not in kinds_replaying("runs"):
                raise KeyError(f"job {job_id} is not a campaign")
            if job.state != JobState.succeeded:
                raise KeyError(f"campaign job {job_id} has not succeeded ({job.state})")
            runs = self._campaign_runs(s, job_id, strict=True)
            files = self._arrays(s, job_id)
        if not 0 <= run < len(runs):
            raise KeyError(f"campaign job {job_id} keeps {len(runs)} runs; there is no run {run}")
        missing = [k for k in REQUIRED if REPLAY_PREFIX + k not in files]
        if missing:
            raise KeyError(f"campaign job {job_id} has no stored replay {', '.join(missing)}")
        arrays = {}
        for k in REQUIRED:  # memory-mapped: only this run's rows are read
            art = files[REPLAY_PREFIX + k]
            a = np.load(
                artifacts.verified_path(self.root, art, whole=artifacts.within_hash_bound(art)),
                mmap_mode="r",
                allow_pickle=False,
            )
            if a.shape[0] != len(runs):
                raise KeyError(f"campaign job {job_id}: replay_{k} does not match its run list")
            arrays[k] = np.array(a[run], dtype=float)
        return Replay(arrays, label=f"#{job_id}-{run} {campaign_run_label(runs[run])}")
