"""The job manager: one ``concurrent.futures.Executor`` and the writer of its jobs' rows.

Submission inserts a queued row (the route) and hands the job to :meth:`JobManager.submit`.
A single monitor thread in the API process then does every state change: it polls the
progress files of active jobs (queued -> running, progress %, message) and finishes jobs
whose futures are done (metrics and artifact rows in the same transaction as the final
state). Workers never write the database.

Reliability:

- at start, jobs left queued or running by a dead server are requeued with a new attempt
  number (their partial files are deleted) and run again with their stored seed;
- a job that raises is failed with its error and traceback and the pool keeps serving;
- a worker process that dies (``os._exit``, SIGKILL, a crash in compiled code) breaks a
  process pool, and the pool terminates its other workers (SIGTERM). The pool is rebuilt;
  the job whose worker died on its own is failed with the exit code; every other job of
  the broken pool, started or not, is resubmitted with its stored seed and attempt, so it
  finishes as if nothing had happened (at most :data:`MAX_RESTARTS` times).

When the database is unavailable (:func:`server.outage.unavailable`: PostgreSQL down or
out of reach, SQLite locked beyond its busy timeout) nothing is lost and nothing dies:

- the jobs run on; progress reports that the database does not take are tried again,
  the worker's latest one first, at a backoff pace (:mod:`.retry`);
- the end of a job that finished meanwhile (its result, from the files the worker
  already wrote, or failed/cancelled) is written when the database is back, tried for
  ``RIPPLELAB_RECORD_RETRY_S``; after that the job is dropped here and requeued when the
  database is back, to run again at attempt + 1 as after a crash;
- a job whose claim or start failed at submission stays queued and is taken up at the
  next lease renewal, as is any active job this server owns but does not run
  (:meth:`server.jobs.claims.Claims.own_orphans`).

The parts, one file each beside this one: the pool and how its workers ended
(:mod:`.pool`), an attempt's task and files (:mod:`.attempts`), leases, claims and
requeue (:mod:`.claims`), the row transitions (:mod:`.transitions`), change notification
(:mod:`.notify`), the pace of tries while the database is out (:mod:`.retry`), the ends
it did not take yet (:mod:`.ends`) and the
SQL they send (:mod:`.store`). This module holds none of the
database: progress reports are written by :meth:`Transitions.progress`, results recorded
by :meth:`Transitions.record`, the lease renewed by :meth:`Claims.renew_lease`. Every
committed change of a job row is published to :attr:`JobManager.events`
(:class:`~server.jobs.events.JobEvents`), which feeds the event streams.
"""

from __future__ import annotations

import logging
import os
import queue
import threading
from collections.abc import Callable
from concurrent.futures import Future
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from sqlalchemy.engine import Engine

from .. import artifacts
from ..config import Settings
from ..db import is_postgres
from ..models import JobState
from ..outage import unavailable
from . import attempts
from .attempts import ActiveJob
from .claims import Claims
from .ends import PendingEnds
from .events import JobEvents
from .notify import Changes
from .pool import (
    MAX_RESTARTS,
    ExecutorFactory,
    Pool,
    default_executor_factory,
    died_on_its_own,
    exit_codes,
    shutdown,
)
from .retry import Backoff
from .transitions import Gone, Transitions
from .worker import Outcome, execute

__all__ = ["ExecutorFactory", "JobManager"]

log = logging.getLogger("ripplelab.jobs")


class JobManager:
    """Runs jobs in an executor and keeps their rows up to date."""

    def __init__(
        self,
        *,
        engine: Engine,
        settings: Settings,
        executor_factory: ExecutorFactory | None = None,
    ) -> None:
        self.engine = engine
        self.settings = settings
        self._pool = Pool(
            executor_factory or default_executor_factory(settings), workers=settings.workers
        )
        self._lock = threading.RLock()
        self._active: dict[int, ActiveJob] = {}
        self._done: queue.Queue[tuple[int, Future]] = queue.Queue()
        self._taking: set[int] = set()  # ids submit() is claiming and starting
        self._requeue_reasons: dict[int, str] = {}  # for Claims.own_orphans
        self._backoff = Backoff()
        self._stop = threading.Event()
        self._ends = PendingEnds(self._backoff, self._stop)  # ends the database did not take
        self._thread: threading.Thread | None = None
        self.events = JobEvents()
        """Committed changes of job rows, for the event streams."""
        self.boot_id = os.urandom(8).hex()
        self.server_id = self.boot_id
        """This server's id: its ``server_lease`` row and the ``owner`` of its jobs."""
        self.shared = is_postgres(engine)
        """Whether other servers may use the same database (PostgreSQL)."""
        ids = {"engine": engine, "server_id": self.server_id}
        self._changes = Changes(**ids, shared=self.shared, events=self.events)
        self._claims = Claims(**ids, settings=settings, changes=self._changes)
        self._rows = Transitions(**ids, changes=self._changes, artifacts_dir=settings.artifacts_dir)

    @property
    def version(self) -> int:
        """The change counter of job rows (:attr:`server.jobs.notify.Changes.version`)."""
        return self._changes.version

    def touch(self, changes: dict[int, dict] | None = None) -> None:
        """Count a committed change and publish what was written, ``{job_id: fields}``."""
        self._changes.touch(changes)

    # ------------------------------------------------------------------ lifecycle

    def start(self) -> None:
        """Create the pool, requeue jobs a dead server left behind, start the monitor."""
        self.settings.artifacts_dir.mkdir(parents=True, exist_ok=True)
        self.settings.jobs_dir.mkdir(parents=True, exist_ok=True)
        if not self.shared:  # another live server's files may be in the making
            artifacts.remove_partial(self.settings.artifacts_dir)
        self._claims.renew_lease()
        if self.shared:
            self._changes.start_listening(self._stop)
        self._pool.open()
        for job_id in self.recover():
            self._submit_owned(job_id)
        if self.shared:
            self._lease_tick()  # claim the queued jobs no server has yet
        self._thread = threading.Thread(target=self._monitor, name="job-monitor", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the monitor and the pool; running jobs stay active and rerun at restart."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10)
        if self._ends:
            log.warning(
                "stopping with the end of job(s) %s not written (the database was "
                "unavailable): they run again at the next start",
                self._ends.ids(),
            )
        self._changes.join(timeout=5)
        self._claims.give_up_lease()
        with self._lock:
            ex = self._pool.detach()
            acts = list(self._active.values())
            self._active.clear()
        for act in acts:  # thread workers cannot be killed: ask them to stop early
            try:
                Path(act.task.cancel_path).touch()
            except OSError:
                pass
        if ex is not None:
            shutdown(ex)

    def recover(self) -> list[int]:
        """Requeue the jobs a dead server left queued or running, owned by this server
        (:meth:`server.jobs.claims.Claims.recover`); returns their ids in order."""
        return self._claims.recover()

    # ------------------------------------------------------------------ API

    def submit(self, job_id: int) -> None:
        """Claim a job whose row was just inserted (queued, no owner) and queue it; a job
        another server (or this one's monitor) claimed first is left to it. When the
        database is unavailable the job stays queued: the monitor takes it up when it is
        back (:meth:`_lease_tick`)."""
        with self._lock:
            self._taking.add(job_id)  # own_orphans leaves it alone meanwhile
        try:
            if self._claims.claim([job_id]):
                self._submit_owned(job_id)
        except Exception as e:
            reason = unavailable(e)
            if reason is None:
                raise
            log.warning("job %s stays queued until the database is back: %s", job_id, reason)
        finally:
            with self._lock:
                self._taking.discard(job_id)

    def cancel(self, job_id: int) -> bool:
        """Ask a job to stop; True when it was active. The row is finished by the monitor."""
        if not self._rows.request_cancel(job_id):
            return False
        # a job another server runs: its monitor sees cancel_requested (_lease_tick)
        with self._lock:
            act = self._active.get(job_id)
        if act is not None:
            act.request_stop()
            if act.future is not None:
                act.future.cancel()  # succeeds only while it waits in the pool's queue
        return True

    def active_ids(self) -> list[int]:
        with self._lock:
            return sorted(self._active)

    def monitoring(self) -> bool:
        """Whether the monitor thread runs (it writes every job row and renews the lease)."""
        return self._thread is not None and self._thread.is_alive()

    def _running_ids(self) -> set[int]:
        with self._lock:
            return set(self._active) | self._taking

    # ------------------------------------------------------------------ running

    def _submit_owned(self, job_id: int) -> None:
        """Queue a job this server owns."""
        with self._lock:
            if job_id in self._active:
                return
        try:
            task = attempts.load_task(
                engine=self.engine, settings=self.settings, job_id=job_id, owner=self.server_id
            )
        except attempts.MissingInput as e:
            self._final(job_id, JobState.failed, message="an input file is missing", error=str(e))
            return
        if task is None:
            return
        self.touch()  # the row was just created (or requeued)
        self._dispatch(ActiveJob(task=task))

    def _dispatch(self, act: ActiveJob) -> None:
        with self._lock:
            if self._stop.is_set():
                return
            submitted = self._pool.submit(execute, act.task)
            if submitted is None:
                return
            act.future, act.generation = submitted
            self._active[act.task.job_id] = act
        job_id, fut = act.task.job_id, act.future
        fut.add_done_callback(lambda f: self._done.put((job_id, f)))

    def _monitor(self) -> None:
        interval = self.settings.poll_interval_s
        while not self._stop.is_set():
            try:
                events = [self._done.get(timeout=interval)]
            except queue.Empty:
                events = []
            while True:
                try:
                    events.append(self._done.get_nowait())
                except queue.Empty:
                    break
            try:
                self._tick(events)
            except Exception:  # the monitor must outlive any one bad round
                log.exception("job monitor")

    def _tick(self, events: list[tuple[int, Future]]) -> None:
        """One round of the monitor: progress, the jobs that ended, the ends still to
        write, the lease. Each part that needs the database waits for the backoff."""
        self._db_step(self._poll_progress)
        for job_id, fut in events:
            try:
                self._finish(job_id, fut)
            except Exception:  # a bug: drop the job here, the lease tick requeues it
                log.exception("finishing job %s", job_id)
                self._forget(job_id)
        self._db_step(self._ends.retry)
        self._give_up_unwritten()
        if self._claims.lease_due():
            self._db_step(self._lease_tick)

    def _db_step(self, step: Callable[[], bool]) -> None:
        """Run a part of the monitor's round that writes the database (it returns whether
        it reached the database), unless the backoff says to wait; the monitor outlives
        any error of it."""
        if self._stop.is_set() or not self._backoff.ready():
            return
        try:
            reached = step()
        except Exception as e:
            reason = unavailable(e)
            if reason is None:
                log.exception("job monitor")
            else:
                self._backoff.failed(reason)
            return
        if reached:
            self._backoff.succeeded()

    def _poll_progress(self) -> bool:
        """Write the workers' new progress reports; True when there were some."""
        with self._lock:
            acts = list(self._active.values())
        reports = []
        for act in acts:
            report = act.new_report()
            if report is not None:
                reports.append((act, report))
        if not reports:
            return False
        self._rows.progress([(a.task.job_id, r.fields, r.first) for a, r in reports])
        for act, report in reports:  # else they stay new and are read again next time
            act.written(report)
        return True

    def _lease_tick(self) -> bool:
        """Renew the lease; run this server's active jobs that it does not run and claim
        free ones (on SQLite: those whose claim failed at submission); on PostgreSQL also
        requeue dead servers' jobs and forward cancellations other servers recorded."""
        self._claims.renew_lease()
        if self._stop.is_set():
            return True
        requeued = self._claims.requeue_dead() if self.shared else 0
        ids = self._claims.own_orphans(self._running_ids, self._requeue_reasons)
        with self._lock:
            free = self.settings.workers * 2 - len(self._active) - len(ids)
        ids += self._claims.claim_queued(free) if free > 0 else []
        for job_id in ids:
            self._submit_owned(job_id)
        if requeued or ids:
            self.touch()
        if not self.shared:
            return True
        for job_id, attempt in self._claims.cancel_requests():
            with self._lock:
                act = self._active.get(job_id)
            if act is not None and act.task.attempt == attempt:
                Path(act.task.cancel_path).touch()
        return True

    # ------------------------------------------------------------------ finishing

    def _finish(self, job_id: int, fut: Future) -> None:
        with self._lock:
            act = self._active.get(job_id)
            if act is None or act.future is not fut:
                return  # a superseded future (resubmitted after a broken pool)
        if fut.cancelled():
            self._final(job_id, JobState.cancelled, message="cancelled before it started")
            return
        exc = fut.exception()
        if exc is not None:
            if isinstance(exc, BrokenProcessPool) and not self._stop.is_set():
                self._recover_broken_pool(act.generation)
                return
            error = f"{type(exc).__name__}: {exc}"
            self._final(job_id, JobState.failed, message="the worker process died", error=error)
            return
        outcome: Outcome = fut.result()
        if outcome.status == "succeeded":
            self._succeed(job_id, act, outcome)
        elif outcome.status == "cancelled":
            self._final(job_id, JobState.cancelled, message="cancelled")
        else:
            self._final(
                job_id,
                JobState.failed,
                message="failed",
                error=outcome.error,
                traceback=outcome.traceback,
            )

    def _recover_broken_pool(self, generation: int) -> None:
        """Rebuild a broken pool once; fail the job whose worker died, rerun the others
        (:func:`server.jobs.pool.died_on_its_own` tells them apart)."""
        with self._lock:
            procs = self._pool.take_broken(generation)
            if procs is None:
                return
            acts = [a for a in self._active.values() if a.generation == generation]
        codes = exit_codes(procs)
        for act in acts:
            fut = act.future
            if fut is not None and fut.done() and not fut.cancelled():
                if not isinstance(fut.exception(), BrokenProcessPool):
                    continue  # it finished before the break: its own event records it
            job_id = act.task.job_id
            death = died_on_its_own(act.worker_pid(), codes)
            if death is not None:
                error = f"BrokenProcessPool: {death}"
            elif act.restarts >= MAX_RESTARTS:
                error = (
                    f"BrokenProcessPool: the pool broke {act.restarts + 1} times while this job ran"
                )
            else:
                self._restart(act)
                continue
            self._final(job_id, JobState.failed, message="the worker process died", error=error)

    def _restart(self, act: ActiveJob) -> None:
        """Run an innocent job of a broken pool again, from the start, in the new pool."""
        task = act.task
        artifacts.remove_dir(self.settings.artifacts_dir, task.rel_dir)
        Path(task.progress_path).unlink(missing_ok=True)
        log.info("job %s resubmitted after a broken pool", task.job_id)
        self._dispatch(ActiveJob(task=task, started=act.started, restarts=act.restarts + 1))
        if act.started:  # the row's progress back to 0; the next report does it otherwise
            self._db_step(lambda: self._restarted(task.job_id))

    def _restarted(self, job_id: int) -> bool:
        self._rows.restarted(job_id, "restarted: another job's worker process died")
        return True

    def _succeed(self, job_id: int, act: ActiveJob, outcome: Outcome) -> None:
        self._ends.settle(job_id, lambda: self._record(job_id, act, outcome))

    def _record(self, job_id: int, act: ActiveJob, outcome: Outcome) -> None:
        """Record a succeeded attempt and forget it. While the database is unavailable it
        raises and the files stay for the next try; any other error fails the job."""
        try:
            self._rows.record(job_id, outcome)
        except Gone:
            artifacts.remove_dir(self.settings.artifacts_dir, act.task.rel_dir)
            self._forget(job_id)
            return
        except Exception as e:
            if unavailable(e) is not None:
                raise
            log.exception("recording job %s", job_id)
            artifacts.remove_dir(self.settings.artifacts_dir, act.task.rel_dir)
            self._rows.final(
                job_id, JobState.failed, message="could not record the result", error=repr(e)
            )
        self._forget(job_id)

    def _final(
        self,
        job_id: int,
        state: JobState,
        *,
        message: str,
        error: str | None = None,
        traceback: str | None = None,
    ) -> None:
        """Fail or cancel a job and forget it."""

        def write() -> None:
            self._rows.final(job_id, state, message=message, error=error, traceback=traceback)
            self._forget(job_id)

        self._ends.settle(job_id, write)

    # ------------------------------------------------------------------ an unavailable database

    def _give_up_unwritten(self) -> None:
        """Drop the jobs whose end was not written within ``record_retry_s`` of their
        end, their files deleted: they are requeued when the database is back
        (:meth:`_lease_tick`) and run again at attempt + 1, as after a crash."""
        bound = self.settings.record_retry_s
        for job_id in self._ends.overdue(bound):
            with self._lock:
                act = self._active.get(job_id)
            if act is not None:
                artifacts.remove_dir(self.settings.artifacts_dir, act.task.rel_dir)
            self._requeue_reasons[job_id] = (
                f"requeued: its end could not be written within {bound:g} s "
                "(the database was unavailable)"
            )
            log.warning(
                "job %s: its end was not written within %g s (the database is unavailable); "
                "it runs again when the database is back",
                job_id,
                bound,
            )
            self._forget(job_id)

    def _forget(self, job_id: int) -> None:
        with self._lock:
            self._active.pop(job_id, None)
        attempts.remove_scratch(self.settings, job_id)
