"""The state changes of the job rows this server runs, each committed and announced.

queued -> running with progress (:meth:`Transitions.progress`, the one place progress
reports are written), running -> succeeded with the attempt's metrics and artifact rows
in the same transaction (:meth:`Transitions.record`, the one place results are recorded),
-> failed or cancelled (:meth:`Transitions.final`), and back to queued for a new attempt
(:func:`requeue`, used by the claims). Every write is conditional on this server owning
the job (:func:`store.update_owned`), and every commit is counted and published
(:class:`~server.jobs.notify.Changes`).
"""

from __future__ import annotations

import math
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from sqlalchemy.engine import Engine
from sqlmodel import Session

from .. import artifacts
from ..db import writing
from ..models import ACTIVE_STATES, Artifact, Job, JobState, utcnow
from . import store
from .base import RecordContext
from .kinds import KINDS
from .notify import Changes
from .worker import Outcome


class Gone(Exception):
    """The job row changed under us (another attempt, or finished)."""


class Transitions:
    """The writer of the job rows this server owns."""

    def __init__(
        self, *, engine: Engine, server_id: str, changes: Changes, artifacts_dir: Path
    ) -> None:
        self.engine = engine
        self.server_id = server_id
        self.shared = changes.shared
        self._changes = changes
        self._artifacts_dir = artifacts_dir

    def _write_owned(self, updates: dict[int, dict[str, Any]]) -> None:
        """Write ``{job_id: values}`` to the jobs this server still owns, in one
        transaction, and announce what was written."""
        changes = {}
        with writing(self.engine) as session:
            for job_id, values in updates.items():
                if store.update_owned(
                    session=session, job_id=job_id, owner=self.server_id, values=values
                ):
                    changes[job_id] = values
        self._changes.touch(changes)

    def progress(self, reports: list[tuple[int, dict[str, Any], bool]]) -> None:
        """Write the workers' progress reports, ``(job_id, report, first)``: the job is
        running; the first report of an attempt sets its start time. A report's progress
        is held within 0-100 % (:func:`percent`)."""
        updates = {}
        for job_id, p, first in reports:
            values = {
                "progress": percent(p.get("progress")),
                "message": str(p.get("message", ""))[:500],
                "updated_at": utcnow(),
                "state": JobState.running,
            }
            if first:
                values["started_at"] = datetime.fromtimestamp(float(p.get("started", 0)), UTC)
            updates[job_id] = values
        self._write_owned(updates)

    def restarted(self, job_id: int, message: str) -> None:
        """Reset a started job's progress: it runs again from the start."""
        values = {"progress": 0.0, "message": message, "updated_at": utcnow()}
        self._write_owned({job_id: values})

    def final(
        self,
        job_id: int,
        state: JobState,
        *,
        message: str,
        error: str | None = None,
        traceback: str | None = None,
    ) -> None:
        """Finish a job without results: failed or cancelled."""
        now = utcnow()
        values = {
            "state": state,
            "message": message,
            "error": error,
            "traceback": traceback,
            "finished_at": now,
            "updated_at": now,
        }
        self._write_owned({job_id: values})

    def request_cancel(self, job_id: int) -> bool:
        """Record that a job should stop (any server's job); True when it was active."""
        with writing(self.engine) as session:
            active = store.request_cancel(session=session, job_id=job_id)
        if active:
            self._changes.touch({job_id: {"cancel_requested": True}})
        return active

    def record(self, job_id: int, outcome: Outcome) -> None:
        """Record a succeeded attempt: its artifact and metric rows, the kind's ``record``
        hook and the final state, in one transaction. Raises :class:`Gone` when the job's
        current attempt is another one or another server's. Tried again after a database error, it
        is done once: an attempt already recorded (a commit went through but its answer
        was lost with the connection) is left as it is."""
        with writing(self.engine) as session:
            job = store.get_job(session=session, job_id=job_id, for_update=self.shared)
            if job is None or job.owner != self.server_id or job.attempt != outcome.attempt:
                raise Gone()
            if job.state != JobState.succeeded:  # else an earlier try's commit went through
                if job.state not in ACTIVE_STATES:
                    raise Gone()
                rows = store.add_results(
                    session=session, job_id=job_id, files=outcome.files, metrics=outcome.metrics
                )
                self._record_hook(session, job, rows, outcome.metrics)
                succeeded(job)
                session.add(job)
            fields = store.row_fields(job)
        self._changes.touch({job_id: fields})

    def _record_hook(
        self, session: Session, job: Job, rows: dict[str, Artifact], metrics: dict
    ) -> None:
        """Run the kind's ``record`` hook, if it has one, on the flushed result rows."""
        kind = KINDS.get(job.kind)
        if kind is None or kind.record is None:
            return
        session.flush()
        summary = None
        if "summary.json" in rows:
            summary = artifacts.load_json(self._artifacts_dir, rows["summary.json"].path)
        kind.record(
            RecordContext(
                session=session, job=job, artifacts=rows, metrics=metrics, summary=summary
            )
        )


def percent(value: Any) -> float:
    """A worker's reported progress as a job's: a number within 0-100 %, 0 for none."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        return 0.0
    return min(100.0, max(0.0, x)) if math.isfinite(x) else 0.0


def succeeded(job: Job) -> None:
    """A job whose attempt succeeded: finished at 100 %."""
    now = utcnow()
    job.state = JobState.succeeded
    job.progress = 100.0
    job.message = "succeeded"
    job.finished_at = now
    job.updated_at = now
    job.started_at = job.started_at or now


def requeue(job: Job, message: str) -> bool:
    """A job its server left active: cancelled if a cancel was asked for, else queued for
    a new attempt with ``message``. True when it was queued."""
    job.updated_at = utcnow()
    if job.cancel_requested:
        job.state = JobState.cancelled
        job.finished_at = utcnow()
        job.message = "cancelled"
        return False
    job.attempt += 1
    job.state = JobState.queued
    job.progress = 0.0
    job.started_at = None
    job.message = message
    return True
