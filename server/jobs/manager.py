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

Every committed change of a job row is published to :attr:`JobManager.events`
(:class:`~server.jobs.events.JobEvents`), which feeds the event streams.

Claims (several servers on one PostgreSQL database): a server runs only the jobs it owns
(``job.owner``, its :attr:`JobManager.server_id`). The route's new row has no owner;
:meth:`JobManager.submit` claims it with a conditional update (``owner IS NULL``), so one
server wins. Each server holds a lease (``server_lease``) that its monitor renews every
third of ``RIPPLELAB_LEASE_S``; on PostgreSQL the monitor also requeues (owner cleared,
attempt + 1) the active jobs of servers whose lease expired or whose row is gone, and
claims unowned queued jobs with ``SELECT … FOR UPDATE SKIP LOCKED`` up to its pool's free
places. Every state change a server writes is conditional on its ownership, so a server
that lost a job (declared dead while it was only slow) cannot overwrite the new owner's
attempt. With SQLite one server owns the file: at start it requeues every active job.
The page cache's version (:attr:`JobManager.version`) and the event streams follow the
other servers' changes through PostgreSQL's ``LISTEN``/``NOTIFY`` (the payload names the
server and the changed jobs).
"""

from __future__ import annotations

import dataclasses
import logging
import multiprocessing
import multiprocessing.connection
import os
import queue
import shutil
import signal
import socket
import threading
import time
from collections.abc import Callable
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from sqlalchemy import delete, or_, text, update
from sqlalchemy.engine import Engine
from sqlmodel import select

from .. import artifacts
from ..config import Settings
from ..db import is_postgres, read_session, writing
from ..models import ACTIVE_STATES, Artifact, Job, JobState, Metric, Motor, ServerLease, utcnow
from .base import RecordContext
from .events import JobEvents
from .kinds import KINDS, get_kind
from .worker import Outcome, Task, execute, init_worker, read_progress, warm_up

log = logging.getLogger("ripplelab.jobs")

ExecutorFactory = Callable[[], Executor]

MAX_RESTARTS = 3
"""How often a job is resubmitted after other jobs' workers broke its pool."""

NOTIFY_CHANNEL = "ripplelab_jobs"
"""PostgreSQL channel on which servers announce committed changes of job rows."""


def default_executor_factory(settings: Settings) -> ExecutorFactory:
    """The pool of the settings: a Dask cluster (``dask_scheduler``, ``dask_local``), a
    spawn-context process pool, or threads."""
    if settings.dask_scheduler or settings.dask_local:
        from .dask import dask_executor_factory

        return dask_executor_factory(settings.dask_scheduler, local_workers=settings.dask_local)
    if settings.executor == "thread":
        return lambda: ThreadPoolExecutor(settings.workers, thread_name_prefix="job")
    parent = os.getpid()
    return lambda: ProcessPoolExecutor(
        settings.workers,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=init_worker,
        initargs=(parent,),
    )


@dataclass(slots=True)
class _Active:
    task: Task
    future: Future | None = None
    generation: int = 0
    progress_mtime: float = 0.0
    started: bool = False
    restarts: int = 0  # resubmissions after a broken pool


def job_artifact_dir(job_id: int, attempt: int) -> str:
    """An attempt's artifact directory, relative to the artifact root."""
    return f"jobs/{job_id}/{attempt}"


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
        self._factory = executor_factory or default_executor_factory(settings)
        self._executor: Executor | None = None
        self._generation = 0
        self._lock = threading.RLock()
        self._active: dict[int, _Active] = {}
        self._done: queue.Queue[tuple[int, Future]] = queue.Queue()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._version = 0
        self._version_lock = threading.Lock()
        self._pool_processes: dict[int, dict[int, multiprocessing.process.BaseProcess]] = {}
        self._breaks_handled: set[int] = set()
        self.events = JobEvents()
        """Committed changes of job rows, for the event streams."""
        self.boot_id = os.urandom(8).hex()
        self.server_id = self.boot_id
        """This server's id: its ``server_lease`` row and the ``owner`` of its jobs."""
        self.shared = is_postgres(engine)
        """Whether other servers may use the same database (PostgreSQL)."""
        self._host = socket.gethostname()[:255]
        self._next_lease = 0.0
        self._listener: threading.Thread | None = None

    # ------------------------------------------------------------------ change counter

    @property
    def version(self) -> int:
        """Bumped after every committed change of job rows by this server, and on
        PostgreSQL after every change another server announces (``NOTIFY``), so a page of
        jobs read at one version stays valid until the next."""
        return self._version

    def touch(self, changes: dict[int, dict] | None = None) -> None:
        """Count a committed change and publish what was written, ``{job_id: fields}``."""
        version = self._bump()
        for job_id, fields in (changes or {}).items():
            self.events.publish(job_id, fields, version)
        if self.shared:
            self._notify(sorted(changes or ()))

    def _bump(self) -> int:
        with self._version_lock:
            self._version += 1
            return self._version

    def _notify(self, job_ids: list[int]) -> None:
        """Tell the other servers on the database that job rows changed:
        ``"<server id> <job id>,<job id>…"`` (ids left out past PostgreSQL's 8000 bytes)."""
        ids = ",".join(map(str, job_ids))
        payload = f"{self.server_id} {ids if len(ids) < 7000 else ''}"
        try:
            with self.engine.connect() as conn:
                conn.execute(
                    text("SELECT pg_notify(:channel, :payload)"),
                    {"channel": NOTIFY_CHANNEL, "payload": payload},
                )
                conn.commit()
        except Exception:  # a lost notification costs the others a stale page, not data
            log.warning("could not notify the other servers", exc_info=True)

    # ------------------------------------------------------------------ lifecycle

    def start(self) -> None:
        """Create the pool, requeue jobs a dead server left behind, start the monitor."""
        self.settings.artifacts_dir.mkdir(parents=True, exist_ok=True)
        self.settings.jobs_dir.mkdir(parents=True, exist_ok=True)
        if not self.shared:  # another live server's files may be in the making
            artifacts.remove_partial(self.settings.artifacts_dir)
        self._renew_lease()
        if self.shared:
            self._listener = threading.Thread(target=self._listen, name="job-listen", daemon=True)
            self._listener.start()
        with self._lock:
            self._executor = self._factory()
            self._generation += 1
        if isinstance(self._executor, ProcessPoolExecutor):
            for _ in range(self.settings.workers):
                self._executor.submit(warm_up)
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
        if self._listener is not None:
            self._listener.join(timeout=5)
        try:  # without a lease, the other servers requeue this one's active jobs at once
            with writing(self.engine) as session:
                session.exec(delete(ServerLease).where(ServerLease.id == self.server_id))
        except Exception:
            log.warning("could not give up the lease", exc_info=True)
        with self._lock:
            ex, self._executor = self._executor, None
            acts = list(self._active.values())
            self._active.clear()
        for act in acts:  # thread workers cannot be killed: ask them to stop early
            try:
                Path(act.task.cancel_path).touch()
            except OSError:
                pass
        if ex is not None:
            _shutdown(ex)

    def recover(self) -> list[int]:
        """Requeue the jobs a dead server left queued or running, owned by this server;
        returns their ids in order.

        With SQLite every active job is a dead server's. On PostgreSQL only the jobs of
        servers without a live lease are (:meth:`_dead_owners`); the other live servers'
        jobs are theirs to finish.
        """
        with writing(self.engine) as session:
            query = select(Job).where(Job.state.in_(ACTIVE_STATES)).order_by(Job.id)
            if self.shared:
                dead = self._dead_owners(session)
                query = query.where(
                    or_(
                        Job.owner.in_(dead),
                        Job.owner.is_(None) & (Job.state == JobState.running),
                        Job.owner.not_in(select(ServerLease.id)),
                    )
                ).with_for_update(skip_locked=True)
            else:  # one server per SQLite file: earlier servers' leases are stale
                session.exec(delete(ServerLease).where(ServerLease.id != self.server_id))
            jobs = session.exec(query).all()
            ids, changes = [], {}
            for job in jobs:
                if _requeue(job, "requeued after a server restart"):
                    job.owner = self.server_id
                    ids.append(job.id)
                session.add(job)
                changes[job.id] = _row_fields(job)
        self.touch(changes)
        for job in jobs:
            self._clean_attempts(job.id)
        if ids:
            log.info("requeued %d job(s) left by a previous server: %s", len(ids), ids)
        return ids

    # ------------------------------------------------------------------ API

    def submit(self, job_id: int) -> None:
        """Claim a job whose row was just inserted (queued, no owner) and queue it; a job
        another server (or this one's monitor) claimed first is left to it."""
        if not self._claim([job_id]):
            return
        self._submit_owned(job_id)

    def _claim(self, job_ids: list[int]) -> list[int]:
        """Take ownership of those of ``job_ids`` that are active and unowned."""
        if not job_ids:
            return []
        with writing(self.engine) as session:
            claimed = session.exec(
                update(Job)
                .where(Job.id.in_(job_ids), Job.owner.is_(None), Job.state.in_(ACTIVE_STATES))
                .values(owner=self.server_id)
                .returning(Job.id)
            ).all()
        return sorted(int(r[0]) for r in claimed)

    def _submit_owned(self, job_id: int) -> None:
        """Queue a job this server owns."""
        with self._lock:
            if job_id in self._active:
                return
        with read_session(self.engine) as session:
            job = session.get(Job, job_id)
            if job is None or job.state not in ACTIVE_STATES or job.owner != self.server_id:
                return
            scratch = self.settings.jobs_dir / str(job_id) / str(job.attempt)
            scratch.mkdir(parents=True, exist_ok=True)
            task = Task(
                job_id=job_id,
                attempt=job.attempt,
                kind=job.kind,
                params=dict(job.params),
                seed=int(job.seed or 0),
                artifacts_root=str(self.settings.artifacts_dir),
                rel_dir=job_artifact_dir(job_id, job.attempt),
                progress_path=str(scratch / "progress.json"),
                cancel_path=str(scratch / "cancel"),
            )
            if job.cancel_requested:
                Path(task.cancel_path).touch()
            try:
                files = self._input_files(session, job)
            except ValueError as e:
                files = None
                error = str(e)
        if files is None:
            self._final(job_id, JobState.failed, message="an input file is missing", error=error)
            return
        task = dataclasses.replace(task, files=files)
        self.touch()  # the row was just created (or requeued)
        self._dispatch(_Active(task=task))

    def _input_files(self, session, job: Job) -> dict[str, str]:
        """Absolute paths of a job's input artifacts (``JobKind.file_params``)."""
        try:
            kind = get_kind(job.kind)
        except ValueError:
            return {}  # the worker reports the unknown kind
        out = {}
        for name in kind.motor_params:
            motor_id = job.params.get(name)
            if motor_id is None:
                continue
            motor = session.get(Motor, motor_id)
            if motor is None:
                raise ValueError(f"{name}: motor {motor_id} does not exist")
            for part, art_id in (
                ("K", motor.emf_artifact_id),
                ("tau_cog", motor.cogging_artifact_id),
            ):
                art = session.get(Artifact, art_id)
                try:
                    out[f"{name}.{part}"] = str(
                        artifacts.resolve(self.settings.artifacts_dir, art.path)
                    )
                except (AttributeError, PermissionError, FileNotFoundError):
                    raise ValueError(
                        f"{name}: the {part} table of motor {motor_id} is gone"
                    ) from None
            out[f"{name}.P"] = str(motor.pole_pairs)
        for name in kind.file_params:
            art = session.get(Artifact, job.params.get(name))
            if art is None:
                raise ValueError(f"{name}: artifact {job.params.get(name)} does not exist")
            try:
                out[name] = str(artifacts.resolve(self.settings.artifacts_dir, art.path))
            except (PermissionError, FileNotFoundError):
                raise ValueError(f"{name}: the file of artifact {art.id} is gone") from None
        return out

    def cancel(self, job_id: int) -> bool:
        """Ask a job to stop; True when it was active. The row is finished by the monitor."""
        with writing(self.engine) as session:
            n = session.exec(
                update(Job)
                .where(Job.id == job_id, Job.state.in_(ACTIVE_STATES))
                .values(cancel_requested=True, updated_at=utcnow())
            ).rowcount
        if not n:
            return False
        self.touch({job_id: {"cancel_requested": True}})
        # a job another server runs: its monitor sees cancel_requested (_lease_tick)
        with self._lock:
            act = self._active.get(job_id)
        if act is not None:
            Path(act.task.cancel_path).parent.mkdir(parents=True, exist_ok=True)
            Path(act.task.cancel_path).touch()
            if act.future is not None:
                act.future.cancel()  # succeeds only while it waits in the pool's queue
        return True

    def active_ids(self) -> list[int]:
        with self._lock:
            return sorted(self._active)

    # ------------------------------------------------------------------ internals

    def _dispatch(self, act: _Active) -> None:
        with self._lock:
            if self._executor is None or self._stop.is_set():
                return
            act.generation = self._generation
            try:
                fut = self._executor.submit(execute, act.task)
            except (BrokenProcessPool, RuntimeError):
                self._rebuild_locked(act.generation)
                fut = self._executor.submit(execute, act.task)
                act.generation = self._generation
            act.future = fut
            self._active[act.task.job_id] = act
            # Every worker the pool has started, by pid, kept as they appear: when the pool
            # breaks its own table may already be emptied, and how each worker ended tells
            # the job whose worker died from those the pool terminated.
            self._pool_processes.setdefault(act.generation, {}).update(
                getattr(self._executor, "_processes", None) or {}
            )
        job_id = act.task.job_id
        fut.add_done_callback(lambda f: self._done.put((job_id, f)))

    def _rebuild_locked(self, generation: int) -> None:
        if generation != self._generation or self._executor is None:
            return
        log.warning("job pool broken: building a new one")
        old = self._executor
        # the broken pool's processes by pid, to tell afterwards how each one ended
        self._pool_processes.setdefault(generation, {}).update(
            getattr(old, "_processes", None) or {}
        )
        self._executor = self._factory()
        self._generation += 1
        threading.Thread(target=_shutdown, args=(old,), daemon=True).start()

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
                self._poll_progress()
                for job_id, fut in events:
                    self._finish(job_id, fut)
                if time.monotonic() >= self._next_lease:
                    self._lease_tick()
            except Exception:  # the monitor must outlive any one bad write
                log.exception("job monitor")

    # ------------------------------------------------------------------ claims

    def _mine(self, job_id: int) -> tuple:
        """The condition of a write to a job this server runs: active and owned by it."""
        return (Job.id == job_id, Job.state.in_(ACTIVE_STATES), Job.owner == self.server_id)

    def _renew_lease(self) -> None:
        """Insert or renew this server's lease (the database's clock on PostgreSQL)."""
        self._next_lease = time.monotonic() + self.settings.lease_s / 3
        with writing(self.engine) as session:
            if self.shared:
                session.execute(
                    text(
                        "INSERT INTO server_lease (id, host, pid, started_at, heartbeat_at) "
                        "VALUES (:id, :host, :pid, now(), now()) "
                        "ON CONFLICT (id) DO UPDATE SET heartbeat_at = now()"
                    ),
                    {"id": self.server_id, "host": self._host, "pid": os.getpid()},
                )
                return
            lease = session.get(ServerLease, self.server_id)
            if lease is None:
                lease = ServerLease(id=self.server_id, host=self._host, pid=os.getpid())
            lease.heartbeat_at = utcnow()
            session.add(lease)

    def _dead_owners(self, session) -> list[str]:
        """Servers on the database that are dead, their lease rows deleted (PostgreSQL).

        Dead: a lease older than ``lease_s``, or a server of this host whose process is gone
        (or whose pid is this process's: a previous life of a restarted container).
        """
        rows = session.execute(
            text(
                "SELECT id, host, pid, heartbeat_at < now() - make_interval(secs => :lease) "
                "FROM server_lease WHERE id <> :me"
            ),
            {"lease": float(self.settings.lease_s), "me": self.server_id},
        ).all()
        dead = [
            sid
            for sid, host, pid, stale in rows
            if stale or (host == self._host and (pid == os.getpid() or not _pid_alive(pid)))
        ]
        if dead:
            session.exec(delete(ServerLease).where(ServerLease.id.in_(dead)))
        return dead

    def _lease_tick(self) -> None:
        """Renew the lease; on PostgreSQL requeue dead servers' jobs, claim free ones and
        forward cancellations other servers recorded."""
        self._renew_lease()
        if not self.shared or self._stop.is_set():
            return
        requeued = self._requeue_dead()
        with self._lock:
            free = self.settings.workers * 2 - len(self._active)
        if free > 0:
            with writing(self.engine) as session:
                ids = session.exec(
                    select(Job.id)
                    .where(Job.state == JobState.queued, Job.owner.is_(None))
                    .order_by(Job.id)
                    .limit(free)
                    .with_for_update(skip_locked=True)
                ).all()
                if ids:
                    session.exec(update(Job).where(Job.id.in_(ids)).values(owner=self.server_id))
            for job_id in ids:
                self._submit_owned(job_id)
        if requeued or (free > 0 and ids):
            self.touch()
        with read_session(self.engine) as session:
            cancelled = session.exec(
                select(Job.id, Job.attempt).where(
                    Job.owner == self.server_id,
                    Job.cancel_requested,
                    Job.state.in_(ACTIVE_STATES),
                )
            ).all()
        for job_id, attempt in cancelled:
            with self._lock:
                act = self._active.get(job_id)
            if act is not None and act.task.attempt == attempt:
                Path(act.task.cancel_path).touch()

    def _requeue_dead(self) -> int:
        """Give the active jobs of dead servers back to the queue (no owner, attempt + 1)."""
        with writing(self.engine) as session:
            dead = self._dead_owners(session)
            jobs = session.exec(
                select(Job)
                .where(
                    Job.state.in_(ACTIVE_STATES),
                    Job.owner.is_not(None),
                    or_(Job.owner.in_(dead), Job.owner.not_in(select(ServerLease.id))),
                )
                .with_for_update(skip_locked=True)
            ).all()
            changes = {}
            for job in jobs:
                _requeue(job, "requeued: the server running it stopped")
                job.owner = None
                session.add(job)
                changes[job.id] = _row_fields(job)
        if jobs:
            log.info("requeued %d job(s) of stopped servers: %s", len(jobs), sorted(changes))
            for job in jobs:
                self._clean_attempts(job.id)
            self.touch(changes)
        return len(jobs)

    def _relay(self, job_ids: list[int]) -> None:
        """Count another server's change and publish the rows of the changed jobs that an
        event stream of this server follows."""
        version = self._bump()
        followed = [i for i in job_ids if self.events.followed(i)]
        if not followed:
            return
        with read_session(self.engine) as session:
            jobs = session.exec(select(Job).where(Job.id.in_(followed))).all()
        for job in jobs:
            self.events.publish(job.id, _row_fields(job), version)

    def _listen(self) -> None:
        """Count the other servers' announced changes of job rows (``LISTEN``)."""
        import psycopg

        url = self.engine.url.set(drivername="postgresql")
        dsn = url.render_as_string(hide_password=False)
        while not self._stop.is_set():
            try:
                with psycopg.connect(dsn, autocommit=True) as conn:
                    conn.execute(f"LISTEN {NOTIFY_CHANNEL}")
                    self._bump()  # changes may have been missed while not listening
                    while not self._stop.is_set():
                        for note in conn.notifies(timeout=0.5):
                            sender, _, ids = note.payload.partition(" ")
                            if sender != self.server_id:
                                self._relay([int(i) for i in ids.split(",") if i.isdigit()])
            except Exception:
                if self._stop.is_set():
                    return
                log.warning("listening for other servers' changes failed", exc_info=True)
                self._stop.wait(1.0)

    def _poll_progress(self) -> None:
        with self._lock:
            acts = list(self._active.values())
        updates = []
        for act in acts:
            try:
                mtime = os.stat(act.task.progress_path).st_mtime_ns
            except OSError:
                continue
            if mtime == act.progress_mtime:
                continue
            p = read_progress(act.task.progress_path)
            if not p or p.get("attempt") != act.task.attempt:
                continue
            act.progress_mtime = mtime
            first = not act.started
            act.started = True
            updates.append((act.task.job_id, p, first))
        if not updates:
            return
        changes = {}
        with writing(self.engine) as session:
            for job_id, p, first in updates:
                values = {
                    "progress": float(p.get("progress", 0.0)),
                    "message": str(p.get("message", ""))[:500],
                    "updated_at": utcnow(),
                    "state": JobState.running,
                }
                if first:
                    values["started_at"] = datetime.fromtimestamp(float(p.get("started", 0)), UTC)
                n = session.exec(update(Job).where(*self._mine(job_id)).values(**values)).rowcount
                if n:
                    changes[job_id] = values
        self.touch(changes)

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
            self._final(
                job_id,
                JobState.failed,
                message="the worker process died",
                error=f"{type(exc).__name__}: {exc}",
            )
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
        """Rebuild a broken pool once; fail the job whose worker died, rerun the others.

        A worker that died on its own ended with its own exit code (70 for ``os._exit(70)``,
        -9 for SIGKILL); the pool then terminated the others with SIGTERM (-15), which
        says nothing against their jobs.
        """
        with self._lock:
            if generation in self._breaks_handled:
                return
            self._breaks_handled.add(generation)
            self._rebuild_locked(generation)
            procs = self._pool_processes.pop(generation, {})
            acts = [a for a in self._active.values() if a.generation == generation]
        codes: dict[int, int | None] = {}
        for pid, proc in procs.items():
            proc.join(timeout=10)  # the pool is terminating them: their files stay still
            codes[pid] = _exit_code(proc)
        for act in acts:
            fut = act.future
            if fut is not None and fut.done() and not fut.cancelled():
                if not isinstance(fut.exception(), BrokenProcessPool):
                    continue  # it finished before the break: its own event records it
            job_id = act.task.job_id
            p = read_progress(act.task.progress_path)
            pid = p.get("pid") if p and p.get("attempt") == act.task.attempt else None
            # A worker that died on its own has exited with its own code; one the pool
            # terminated ends with SIGTERM, or has not ended yet when the pool is slow to
            # stop it (no code): that job is innocent and reruns (MAX_RESTARTS bounds it).
            code = codes.get(pid)
            died = pid is not None and code is not None and code != -signal.SIGTERM
            if died:
                self._final(
                    job_id,
                    JobState.failed,
                    message="the worker process died",
                    error=f"BrokenProcessPool: worker process {pid} {_ending(codes.get(pid))}",
                )
            elif act.restarts >= MAX_RESTARTS:
                self._final(
                    job_id,
                    JobState.failed,
                    message="the worker process died",
                    error=f"BrokenProcessPool: the pool broke {act.restarts + 1} times while "
                    "this job ran",
                )
            else:
                self._restart(act)

    def _restart(self, act: _Active) -> None:
        """Run an innocent job of a broken pool again, from the start, in the new pool."""
        task = act.task
        artifacts.remove_dir(self.settings.artifacts_dir, task.rel_dir)
        Path(task.progress_path).unlink(missing_ok=True)
        if act.started:
            values = {
                "progress": 0.0,
                "message": "restarted: another job's worker process died",
                "updated_at": utcnow(),
            }
            with writing(self.engine) as session:
                n = session.exec(
                    update(Job).where(*self._mine(task.job_id)).values(**values)
                ).rowcount
            self.touch({task.job_id: values} if n else None)
        log.info("job %s resubmitted after a broken pool", task.job_id)
        self._dispatch(_Active(task=task, started=act.started, restarts=act.restarts + 1))

    def _succeed(self, job_id: int, act: _Active, outcome: Outcome) -> None:
        try:
            with writing(self.engine) as session:
                job = session.get(Job, job_id, with_for_update=self.shared)
                if job is None or job.state not in ACTIVE_STATES:
                    raise _Gone()
                if job.owner != self.server_id:
                    raise _Gone()
                if job.attempt != outcome.attempt:
                    raise _Gone()
                rows = {f.name: Artifact(job_id=job_id, **f.row_fields()) for f in outcome.files}
                for row in rows.values():
                    session.add(row)
                for key, value in outcome.metrics.items():
                    session.add(Metric(job_id=job_id, key=key, value=value))
                kind = KINDS.get(job.kind)
                if kind is not None and kind.record is not None:
                    session.flush()
                    summary = None
                    if "summary.json" in rows:
                        summary = artifacts.load_json(
                            self.settings.artifacts_dir, rows["summary.json"].path
                        )
                    kind.record(
                        RecordContext(
                            session=session,
                            job=job,
                            artifacts=rows,
                            metrics=outcome.metrics,
                            summary=summary,
                        )
                    )
                now = utcnow()
                job.state = JobState.succeeded
                job.progress = 100.0
                job.message = "succeeded"
                job.finished_at = now
                job.updated_at = now
                job.started_at = job.started_at or now
                session.add(job)
                fields = _row_fields(job)
            self.touch({job_id: fields})
        except _Gone:
            artifacts.remove_dir(self.settings.artifacts_dir, act.task.rel_dir)
            self._forget(job_id)
            return
        except Exception as e:
            log.exception("recording job %s", job_id)
            artifacts.remove_dir(self.settings.artifacts_dir, act.task.rel_dir)
            self._final(
                job_id, JobState.failed, message="could not record the result", error=repr(e)
            )
            return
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
        values = {
            "state": state,
            "message": message,
            "error": error,
            "traceback": traceback,
            "finished_at": utcnow(),
        }
        values["updated_at"] = values["finished_at"]
        with writing(self.engine) as session:
            n = session.exec(update(Job).where(*self._mine(job_id)).values(**values)).rowcount
        self.touch({job_id: values} if n else None)
        self._forget(job_id)

    def _forget(self, job_id: int) -> None:
        with self._lock:
            self._active.pop(job_id, None)
        shutil.rmtree(self.settings.jobs_dir / str(job_id), ignore_errors=True)

    def _clean_attempts(self, job_id: int) -> None:
        """Delete every attempt's partial files of a job about to run again."""
        shutil.rmtree(self.settings.artifacts_dir / "jobs" / str(job_id), ignore_errors=True)
        shutil.rmtree(self.settings.jobs_dir / str(job_id), ignore_errors=True)


def _requeue(job: Job, message: str) -> bool:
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


def _row_fields(job: Job) -> dict:
    """The columns of a job row that change while it runs, for :attr:`JobManager.events`."""
    names = ("state", "progress", "message", "error", "traceback", "attempt")
    return {n: getattr(job, n) for n in names} | {
        "cancel_requested": job.cancel_requested,
        "started_at": job.started_at,
        "finished_at": job.finished_at,
        "updated_at": job.updated_at,
    }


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


def _exit_code(proc, settle_s: float = 2.0) -> int | None:
    """The exit code of a pool process after ``join``, or None if it still runs.

    The pool's own threads wait for the same processes: when two threads reap one child,
    the loser's ``waitpid`` fails (ECHILD) and its ``join`` returns before the winner has
    stored the code. A process whose sentinel is ready has ended, so its code is read
    again until the winner has stored it (at most ``settle_s``)."""
    code = proc.exitcode
    deadline = time.monotonic() + settle_s
    while code is None and time.monotonic() < deadline:
        try:
            ended = bool(multiprocessing.connection.wait([proc.sentinel], timeout=0))
        except (ValueError, OSError):  # closed: nothing more to learn
            return None
        if not ended:
            return None  # still running: the pool is slow to stop it
        time.sleep(0.01)
        code = proc.exitcode
    return code


def _ending(code: int | None) -> str:
    """How a process ended, from its exit code."""
    if code is None:
        return "ended"
    if code < 0:
        try:
            return f"was killed by signal {-code} ({signal.Signals(-code).name})"
        except ValueError:
            return f"was killed by signal {-code}"
    return f"exited with code {code}"


class _Gone(Exception):
    """The job row changed under us (another attempt, or finished)."""


def _shutdown(ex: Executor) -> None:
    """Shut a pool down without waiting for running jobs; stop its worker processes."""
    proc_objs = list((getattr(ex, "_processes", None) or {}).values())
    try:
        ex.shutdown(wait=False, cancel_futures=True)
    except Exception:
        pass
    for p in proc_objs:
        try:
            p.terminate()
        except Exception:
            pass
    for p in proc_objs:
        try:
            p.join(timeout=5)
        except Exception:
            pass
