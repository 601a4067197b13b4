"""The job manager's SQL: every statement on ``job`` and ``server_lease`` rows it sends.

Keyword-only functions on an open session (the routes' counterpart is :mod:`server.crud`);
the caller opens the session and commits (:func:`server.db.writing`), so the places that
reach the database are the callers' ``writing``/``read_session`` blocks. A write to a job
this server runs is conditional on its ownership (:func:`update_owned`), so a server that
lost a job cannot overwrite the new owner's attempt.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from sqlalchemy import delete, or_, text, update
from sqlmodel import Session, select

from ..models import ACTIVE_STATES, Artifact, Job, JobState, Metric, Motor, ServerLease, utcnow


def row_fields(job: Job) -> dict[str, Any]:
    """The columns of a job row that change while it runs, for the event streams."""
    names = ("state", "progress", "message", "error", "traceback", "attempt")
    return {n: getattr(job, n) for n in names} | {
        "cancel_requested": job.cancel_requested,
        "started_at": job.started_at,
        "finished_at": job.finished_at,
        "updated_at": job.updated_at,
    }


# ----------------------------------------------------------------------------------------
# Job rows


def get_job(*, session: Session, job_id: int, for_update: bool = False) -> Job | None:
    return session.get(Job, job_id, with_for_update=for_update)


def jobs_by_id(*, session: Session, job_ids: Sequence[int], for_update: bool = False) -> list[Job]:
    query = select(Job).where(Job.id.in_(list(job_ids))).order_by(Job.id)
    return list(session.exec(query.with_for_update() if for_update else query).all())


def owned_active(*, session: Session, owner: str) -> list[tuple[int, JobState]]:
    """``(id, state)`` of the active jobs of ``owner``, in id order."""
    rows = session.exec(
        select(Job.id, Job.state)
        .where(Job.owner == owner, Job.state.in_(ACTIVE_STATES))
        .order_by(Job.id)
    ).all()
    return [(int(i), JobState(st)) for i, st in rows]


def update_owned(*, session: Session, job_id: int, owner: str, values: dict[str, Any]) -> bool:
    """Write ``values`` to a job that is active and owned by ``owner``; True if it was."""
    mine = (Job.id == job_id, Job.state.in_(ACTIVE_STATES), Job.owner == owner)
    return bool(session.exec(update(Job).where(*mine).values(**values)).rowcount)


def request_cancel(*, session: Session, job_id: int) -> bool:
    """Mark an active job's cancel request; True when it was active."""
    n = session.exec(
        update(Job)
        .where(Job.id == job_id, Job.state.in_(ACTIVE_STATES))
        .values(cancel_requested=True, updated_at=utcnow())
    ).rowcount
    return bool(n)


def claim_jobs(*, session: Session, job_ids: Sequence[int], owner: str) -> list[int]:
    """Give ``owner`` those of ``job_ids`` that are active and unowned; their ids."""
    claimed = session.exec(
        update(Job)
        .where(Job.id.in_(list(job_ids)), Job.owner.is_(None), Job.state.in_(ACTIVE_STATES))
        .values(owner=owner)
        .returning(Job.id)
    ).all()
    return sorted(int(r[0]) for r in claimed)


def claim_queued(*, session: Session, owner: str, limit: int) -> list[int]:
    """Give ``owner`` up to ``limit`` unowned queued jobs, oldest first, skipping the rows
    another server is claiming (PostgreSQL's ``SKIP LOCKED``); their ids."""
    ids = session.exec(
        select(Job.id)
        .where(Job.state == JobState.queued, Job.owner.is_(None))
        .order_by(Job.id)
        .limit(limit)
        .with_for_update(skip_locked=True)
    ).all()
    if ids:
        session.exec(update(Job).where(Job.id.in_(ids)).values(owner=owner))
    return list(ids)


def left_active(*, session: Session, dead: Sequence[str] | None) -> list[Job]:
    """The active jobs a dead server left, in id order, locked for the caller.

    ``dead=None`` (SQLite, one server per file): every active job. Otherwise the jobs of
    the ``dead`` servers, of servers without a lease row, and running jobs without owner.
    """
    query = select(Job).where(Job.state.in_(ACTIVE_STATES)).order_by(Job.id)
    if dead is not None:
        query = query.where(
            or_(
                Job.owner.in_(list(dead)),
                Job.owner.is_(None) & (Job.state == JobState.running),
                Job.owner.not_in(select(ServerLease.id)),
            )
        ).with_for_update(skip_locked=True)
    return list(session.exec(query).all())


def orphaned(*, session: Session, dead: Sequence[str]) -> list[Job]:
    """The owned active jobs of the ``dead`` servers or of servers without a lease row."""
    return list(
        session.exec(
            select(Job)
            .where(
                Job.state.in_(ACTIVE_STATES),
                Job.owner.is_not(None),
                or_(Job.owner.in_(list(dead)), Job.owner.not_in(select(ServerLease.id))),
            )
            .with_for_update(skip_locked=True)
        ).all()
    )


def cancel_requests(*, session: Session, owner: str) -> list[tuple[int, int]]:
    """``(job id, attempt)`` of the active jobs of ``owner`` whose cancel was asked for."""
    rows = session.exec(
        select(Job.id, Job.attempt).where(
            Job.owner == owner, Job.cancel_requested, Job.state.in_(ACTIVE_STATES)
        )
    ).all()
    return [(int(i), int(a)) for i, a in rows]


def add_results(
    *,
    session: Session,
    job_id: int,
    files: Sequence[Any],
    metrics: dict[str, float | None],
) -> dict[str, Artifact]:
    """Insert an attempt's artifact rows (from its stored files) and metric rows; the
    artifact rows by file name."""
    rows = {f.name: Artifact(job_id=job_id, **f.row_fields()) for f in files}
    for row in rows.values():
        session.add(row)
    for key, value in metrics.items():
        session.add(Metric(job_id=job_id, key=key, value=value))
    return rows


def get_motor(*, session: Session, motor_id: Any) -> Motor | None:
    """A job's input motor (its tables are artifact rows)."""
    return session.get(Motor, motor_id)


def get_artifact(*, session: Session, artifact_id: Any) -> Artifact | None:
    """A job's input artifact; None for a missing id."""
    return session.get(Artifact, artifact_id)


# ----------------------------------------------------------------------------------------
# Server leases


def upsert_lease(*, session: Session, server_id: str, host: str, pid: int) -> None:
    """Insert or renew a lease on the database's clock (PostgreSQL)."""
    session.execute(
        text(
            "INSERT INTO server_lease (id, host, pid, started_at, heartbeat_at) "
            "VALUES (:id, :host, :pid, now(), now()) "
            "ON CONFLICT (id) DO UPDATE SET heartbeat_at = now()"
        ),
        {"id": server_id, "host": host, "pid": pid},
    )


def touch_lease(*, session: Session, server_id: str, host: str, pid: int) -> None:
    """Insert or renew a lease on this process's clock (SQLite)."""
    lease = session.get(ServerLease, server_id)
    if lease is None:
        lease = ServerLease(id=server_id, host=host, pid=pid)
    lease.heartbeat_at = utcnow()
    session.add(lease)


def other_leases(
    *, session: Session, server_id: str, lease_s: float
) -> list[tuple[str, str, int, bool]]:
    """``(id, host, pid, stale)`` of the other servers' leases, stale when older than
    ``lease_s`` by the database's clock (PostgreSQL)."""
    rows = session.execute(
        text(
            "SELECT id, host, pid, heartbeat_at < now() - make_interval(secs => :lease) "
            "FROM server_lease WHERE id <> :me"
        ),
        {"lease": float(lease_s), "me": server_id},
    ).all()
    return [tuple(r) for r in rows]


def delete_leases(*, session: Session, ids: Sequence[str]) -> None:
    session.exec(delete(ServerLease).where(ServerLease.id.in_(list(ids))))


def delete_other_leases(*, session: Session, server_id: str) -> None:
    """Delete every lease but ``server_id``'s (SQLite: earlier servers of the file)."""
    session.exec(delete(ServerLease).where(ServerLease.id != server_id))
