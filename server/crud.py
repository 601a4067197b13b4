"""Database logic, in keyword-only functions (routes stay thin)."""

from __future__ import annotations

import secrets
from collections.abc import Sequence
from typing import Any

from sqlalchemy import func
from sqlalchemy.exc import IntegrityError
from sqlmodel import Session, col, select

from .models import (
    Artifact,
    Calibration,
    Job,
    JobState,
    Metric,
    Motor,
)


class Conflict(Exception):
    """An idempotency key reused for a different submission."""


# ----------------------------------------------------------------------------------------
# Jobs


def create_job(
    *,
    session: Session,
    kind: str,
    params: dict[str, Any],
    seed: int | None,
    idempotency_key: str | None,
) -> tuple[Job, bool]:
    """Insert a queued job; with a known idempotency key, return the first job instead.

    ``session`` must be a write session: on SQLite (``BEGIN IMMEDIATE``) the look-up and
    the insert are one serialised transaction; on PostgreSQL two concurrent inserts of one
    key meet the unique constraint, and the loser returns the winner's job. Returns
    ``(job, created)``.
    """

    def same_or_conflict(existing: Job) -> tuple[Job, bool]:
        same = existing.kind == kind and existing.params == params
        if not same or (seed is not None and existing.seed != seed):
            raise Conflict(
                f"idempotency key {idempotency_key!r} was used for another submission "
                f"(job {existing.id})"
            )
        return existing, False

    if idempotency_key is not None:
        existing = session.exec(select(Job).where(Job.idempotency_key == idempotency_key)).first()
        if existing is not None:
            session.rollback()
            return same_or_conflict(existing)
    job = Job(
        kind=kind,
        params=params,
        seed=seed if seed is not None else secrets.randbelow(2**31),
        idempotency_key=idempotency_key,
    )
    session.add(job)
    try:
        session.commit()
    except IntegrityError:  # a concurrent insert of the same key (PostgreSQL)
        session.rollback()
        if idempotency_key is None:
            raise
        existing = session.exec(select(Job).where(Job.idempotency_key == idempotency_key)).one()
        session.rollback()
        return same_or_conflict(existing)
    return job, True  # expire_on_commit=False: the row's values (and id) stay loaded


def get_job(*, session: Session, job_id: int) -> Job | None:
    return session.get(Job, job_id)


def list_jobs(
    *,
    session: Session,
    state: Sequence[JobState] | None = None,
    kind: str | None = None,
    offset: int = 0,
    limit: int = 100,
    newest_first: bool = True,
) -> tuple[list[dict[str, Any]], int]:
    """A page of jobs and the number matching the filters.

    The hot listing path: plain column mappings, no ORM objects, and no traceback (it can
    be long; ``get_job`` has it), which is ``None`` in the mappings, and no ``owner``
    (internal to the job claims).
    """
    table = Job.__table__
    q = select(*(c for c in table.columns if c.name not in ("traceback", "owner")))
    c = select(func.count()).select_from(table)
    if state:
        q = q.where(table.c.state.in_(list(state)))
        c = c.where(table.c.state.in_(list(state)))
    if kind:
        q = q.where(table.c.kind == kind)
        c = c.where(table.c.kind == kind)
    q = q.order_by(table.c.id.desc() if newest_first else table.c.id).offset(offset).limit(limit)
    rows = [{**r._mapping, "traceback": None} for r in session.exec(q).all()]
    return rows, int(session.exec(c).one())


# ----------------------------------------------------------------------------------------
# Results


def list_metrics(
    *,
    session: Session,
    job_id: Sequence[int] | None = None,
    kind: str | None = None,
    key: str | None = None,
    offset: int = 0,
    limit: int = 1000,
) -> tuple[list[tuple[Metric, str]], int]:
    """Metric rows with their job's kind, filtered, and how many match."""
    q = select(Metric, Job.kind).join(Job, Job.id == Metric.job_id)
    c = select(func.count()).select_from(Metric).join(Job, Job.id == Metric.job_id)
    if job_id:
        q = q.where(col(Metric.job_id).in_(list(job_id)))
        c = c.where(col(Metric.job_id).in_(list(job_id)))
    if kind:
        q = q.where(Job.kind == kind)
        c = c.where(Job.kind == kind)
    if key:
        q = q.where(Metric.key == key)
        c = c.where(Metric.key == key)
    q = q.order_by(col(Metric.job_id), col(Metric.id)).offset(offset).limit(limit)
    return [(m, k) for m, k in session.exec(q).all()], int(session.exec(c).one())


def job_metrics(*, session: Session, job_id: int) -> dict[str, float | None]:
    rows = session.exec(select(Metric).where(Metric.job_id == job_id).order_by(Metric.id)).all()
    return {m.key: m.value for m in rows}


# ----------------------------------------------------------------------------------------
# Artifacts, motors, calibrations


def get_artifact(*, session: Session, artifact_id: int) -> Artifact | None:
    return session.get(Artifact, artifact_id)


def list_artifacts(
    *,
    session: Session,
    job_id: int | None = None,
    motor_id: int | None = None,
    calibration_id: int | None = None,
    offset: int = 0,
    limit: int = 100,
) -> tuple[list[Artifact], int]:
    q = select(Artifact)
    c = select(func.count()).select_from(Artifact)
    for column, value in (
        (Artifact.job_id, job_id),
        (Artifact.motor_id, motor_id),
        (Artifact.calibration_id, calibration_id),
    ):
        if value is not None:
            q = q.where(column == value)
            c = c.where(column == value)
    q = q.order_by(col(Artifact.id)).offset(offset).limit(limit)
    return list(session.exec(q).all()), int(session.exec(c).one())


def list_motors(*, session: Session, offset: int = 0, limit: int = 100) -> tuple[list[Motor], int]:
    q = select(Motor).order_by(col(Motor.id).desc()).offset(offset).limit(limit)
    return list(session.exec(q).all()), int(
        session.exec(select(func.count()).select_from(Motor)).one()
    )


def list_calibrations(
    *, session: Session, offset: int = 0, limit: int = 100
) -> tuple[list[Calibration], int]:
    q = select(Calibration).order_by(col(Calibration.id).desc()).offset(offset).limit(limit)
    return list(session.exec(q).all()), int(
        session.exec(select(func.count()).select_from(Calibration)).one()
    )
