"""Claims: which server runs which job, its lease, and the requeue of dead servers' jobs.

A server runs only the jobs it owns (``job.owner``, its server id). A new row has no
owner; :meth:`Claims.claim` takes it with a conditional update (``owner IS NULL``), so one
server wins. Each server holds a lease (``server_lease``) that it renews every third of
``RIPPLELAB_LEASE_S`` (:meth:`Claims.renew_lease`); on PostgreSQL it also requeues
(owner cleared, attempt + 1) the active jobs of servers whose lease expired or whose row
is gone, and claims unowned queued jobs with ``SELECT … FOR UPDATE SKIP LOCKED``. With
SQLite one server owns the file: at start it requeues every active job.

On both backends each lease renewal also takes up what an unavailable database left
behind: unowned queued jobs whose claim at submission failed (:meth:`Claims.claim_queued`)
and this server's own active jobs that it does not run (:meth:`Claims.own_orphans`), so
no job stays queued, or running with no one running it, once the database is back.
"""

from __future__ import annotations

import logging
import os
import socket
import time
from collections.abc import Callable

from sqlalchemy.engine import Engine
from sqlmodel import Session

from ..config import Settings
from ..db import read_session, writing
from ..models import ACTIVE_STATES, JobState
from . import store
from .attempts import clean_attempts
from .notify import Changes
from .transitions import requeue

log = logging.getLogger("ripplelab.jobs")


class Claims:
    """This server's lease and its claims on job rows."""

    def __init__(
        self, *, engine: Engine, settings: Settings, server_id: str, changes: Changes
    ) -> None:
        self.engine = engine
        self.settings = settings
        self.server_id = server_id
        self.shared = changes.shared
        self._changes = changes
        self._host = socket.gethostname()[:255]
        self._next_lease = 0.0

    # ------------------------------------------------------------------ the lease

    def renew_lease(self) -> None:
        """Insert or renew this server's lease (the database's clock on PostgreSQL).

        Only the job monitor renews it, so a lease is fresh only while a monitor runs this
        server's jobs; a renewal that fails (the database unavailable) stays due, and is
        tried again at the monitor's next try."""
        me = {"server_id": self.server_id, "host": self._host, "pid": os.getpid()}
        with writing(self.engine) as session:
            if self.shared:
                store.upsert_lease(session=session, **me)
            else:
                store.touch_lease(session=session, **me)
        self._next_lease = time.monotonic() + self.settings.lease_s / 3

    def lease_due(self) -> bool:
        return time.monotonic() >= self._next_lease

    def give_up_lease(self) -> None:
        """Delete the lease: the other servers requeue this one's active jobs at once."""
        try:
            with writing(self.engine) as session:
                store.delete_leases(session=session, ids=[self.server_id])
        except Exception:
            log.warning("could not give up the lease", exc_info=True)

    def _dead_owners(self, session: Session) -> list[str]:
        """Servers on the database that are dead, their lease rows deleted (PostgreSQL).

        Dead: a lease older than ``lease_s``, or a server of this host whose process is gone
        (or whose pid is this process's: a previous life of a restarted container).
        """
        rows = store.other_leases(
            session=session, server_id=self.server_id, lease_s=self.settings.lease_s
        )
        dead = [
            sid
            for sid, host, pid, stale in rows
            if stale or (host == self._host and (pid == os.getpid() or not _pid_alive(pid)))
        ]
        if dead:
            store.delete_leases(session=session, ids=dead)
        return dead

    # ------------------------------------------------------------------ requeue

    def recover(self) -> list[int]:
        """Requeue the jobs a dead server left queued or running, owned by this server;
        returns their ids in order.

        With SQLite every active job is a dead server's. On PostgreSQL only the jobs of
        servers without a live lease are (:meth:`_dead_owners`); the other live servers'
        jobs are theirs to finish.
        """
        with writing(self.engine) as session:
            if self.shared:
                dead = self._dead_owners(session)
            else:  # one server per SQLite file: earlier servers' leases are stale
                dead = None
                store.delete_other_leases(session=session, server_id=self.server_id)
            jobs = store.left_active(session=session, dead=dead)
            ids, changes = [], {}
            for job in jobs:
                if requeue(job, "requeued after a server restart"):
                    job.owner = self.server_id
                    ids.append(job.id)
                session.add(job)
                changes[job.id] = store.row_fields(job)
        self._changes.touch(changes)
        for job in jobs:
            clean_attempts(self.settings, job.id)
        if ids:
            log.info("requeued %d job(s) left by a previous server: %s", len(ids), ids)
        return ids

    def requeue_dead(self) -> int:
        """Give the active jobs of dead servers back to the queue (no owner, attempt + 1);
        how many there were."""
        with writing(self.engine) as session:
            dead = self._dead_owners(session)
            jobs = store.orphaned(session=session, dead=dead)
            changes = {}
            for job in jobs:
                requeue(job, "requeued: the server running it stopped")
                job.owner = None
                session.add(job)
                changes[job.id] = store.row_fields(job)
        if jobs:
            log.info("requeued %d job(s) of stopped servers: %s", len(jobs), sorted(changes))
            for job in jobs:
                clean_attempts(self.settings, job.id)
            self._changes.touch(changes)
        return len(jobs)

    def own_orphans(self, running: Callable[[], set[int]], reasons: dict[int, str]) -> list[int]:
        """This server's active jobs that it does not run, to run them: their ids.

        ``running()`` gives the ids the server runs or is taking, read after the rows (a
        job is only ever added to it after its claim). A queued one is run as it is
        (its start failed at submission); a running one, or one with a message in
        ``reasons`` (a job whose end the database did not take in time), is requeued for
        a new attempt (attempt + 1, its partial files deleted) as after a crash, with
        that message.
        """
        with read_session(self.engine) as session:
            rows = store.owned_active(session=session, owner=self.server_id)
        if not rows:
            return []
        mine = running()
        orphans = [(i, st) for i, st in rows if i not in mine]
        again = [i for i, st in orphans if st == JobState.running or i in reasons]
        ids = [i for i, _ in orphans if i not in again]
        if not again:
            return ids
        changes: dict[int, dict] = {}
        with writing(self.engine) as session:
            for job in store.jobs_by_id(session=session, job_ids=again, for_update=True):
                if job.owner != self.server_id or job.state not in ACTIVE_STATES:
                    continue
                message = reasons.get(job.id) or "requeued: this server was not running it"
                if requeue(job, message):
                    ids.append(job.id)
                session.add(job)
                changes[job.id] = store.row_fields(job)
        self._changes.touch(changes)
        for job_id in changes:
            reasons.pop(job_id, None)
            clean_attempts(self.settings, job_id)
        if changes:
            log.warning("requeued job(s) this server was not running: %s", sorted(changes))
        return sorted(ids)

    # ------------------------------------------------------------------ claims

    def claim(self, job_ids: list[int]) -> list[int]:
        """Take ownership of those of ``job_ids`` that are active and unowned."""
        if not job_ids:
            return []
        with writing(self.engine) as session:
            return store.claim_jobs(session=session, job_ids=job_ids, owner=self.server_id)

    def claim_queued(self, limit: int) -> list[int]:
        """Take up to ``limit`` unowned queued jobs, oldest first: on PostgreSQL those no
        server took yet, on SQLite those whose claim at submission did not go through
        (the database was unavailable)."""
        with writing(self.engine) as session:
            return store.claim_queued(session=session, owner=self.server_id, limit=limit)

    def cancel_requests(self) -> list[tuple[int, int]]:
        """``(job id, attempt)`` of this server's active jobs whose cancel another server
        recorded."""
        with read_session(self.engine) as session:
            return store.cancel_requests(session=session, owner=self.server_id)


def _pid_alive(pid: int) -> bool:
    """Whether a process of this host lives (a zombie does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return True
