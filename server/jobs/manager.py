"""The job manager: one ``concurrent.futures.Executor`` and the only writer of job rows.

Submission inserts a queued row (the route) and hands the job to :meth:`JobManager.submit`.
A single monitor thread in the API process then does every state change: it polls the
progress files of active jobs (queued -> running, progress %, message) and finishes jobs
whose futures are done (metrics and artifact rows in the same transaction as the final
state). Workers never write SQLite.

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
"""

from __future__ import annotations

import dataclasses
import logging
import multiprocessing
import os
import queue
import shutil
import signal
import threading
from collections.abc import Callable
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from sqlalchemy import update
from sqlalchemy.engine import Engine
from sqlmodel import select

from .. import artifacts
from ..config import Settings
from ..db import read_session, writing
from ..models import ACTIVE_STATES, Artifact, Job, JobState, Metric, Motor, utcnow
from .base import RecordContext
from .events import JobEvents
from .kinds import KINDS, get_kind
from .worker import Outcome, Task, execute, init_worker, read_progress, warm_up

log = logging.getLogger("ripplelab.jobs")

ExecutorFactory = Callable[[], Executor]

MAX_RESTARTS = 3
"""How often a job is resubmitted after other jobs' workers broke its pool."""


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
        self.boot_id = os.urandom(4).hex()

    # ------------------------------------------------------------------ change counter

    @property
    def version(self) -> int:
        """Bumped after every committed change of job rows (this process is the only
        writer), so a page of jobs read at one version stays valid until the next."""
        return self._version

    def touch(self, changes: dict[int, dict] | None = None) -> None:
        """Count a committed change and publish what was written, ``{job_id: fields}``."""
        with self._version_lock:
            self._version += 1
            version = self._version
        for job_id, fields in (changes or {}).items():
            self.events.publish(job_id, fields, version)

    # ------------------------------------------------------------------ lifecycle

    def start(self) -> None:
        """Create the pool, requeue jobs a dead server left behind, start the monitor."""
        self.settings.artifacts_dir.mkdir(parents=True, exist_ok=True)
        self.settings.jobs_dir.mkdir(parents=True, exist_ok=True)
        artifacts.remove_partial(self.settings.artifacts_dir)
        with self._lock:
            self._executor = self._factory()
            self._generation += 1
        if isinstance(self._executor, ProcessPoolExecutor):
            for _ in range(self.settings.workers):
                self._executor.submit(warm_up)
        for job_id in self.recover():
            self.submit(job_id)
        self._thread = threading.Thread(target=self._monitor, name="job-monitor", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the monitor and the pool; running jobs stay active and rerun at restart."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10)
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
        """Requeue every job left queued or running; returns their ids in order."""
        with writing(self.engine) as session:
            jobs = session.exec(
                select(Job).where(Job.state.in_(ACTIVE_STATES)).order_by(Job.id)
            ).all()
            ids, changes = [], {}
            for job in jobs:
                if job.cancel_requested:
                    job.state = JobState.cancelled
                    job.finished_at = utcnow()
                    job.message = "cancelled"
                else:
                    job.attempt += 1
                    job.state = JobState.queued
                    job.progress = 0.0
                    job.started_at = None
                    job.message = "requeued after a server restart"
                    ids.append(job.id)
                job.updated_at = utcnow()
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
        """Queue a job whose row exists (state queued)."""
        with read_session(self.engine) as session:
            job = session.get(Job, job_id)
            if job is None or job.state not in ACTIVE_STATES:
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
            except Exception:  # the monitor must outlive any one bad write
                log.exception("job monitor")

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
                n = session.exec(
                    update(Job)
                    .where(Job.id == job_id, Job.state.in_(ACTIVE_STATES))
                    .values(**values)
                ).rowcount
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
            codes[pid] = proc.exitcode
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
                    update(Job)
                    .where(Job.id == task.job_id, Job.state.in_(ACTIVE_STATES))
                    .values(**values)
                ).rowcount
            self.touch({task.job_id: values} if n else None)
        log.info("job %s resubmitted after a broken pool", task.job_id)
        self._dispatch(_Active(task=task, started=act.started, restarts=act.restarts + 1))

    def _succeed(self, job_id: int, act: _Active, outcome: Outcome) -> None:
        try:
            with writing(self.engine) as session:
                job = session.get(Job, job_id)
                if job is None or job.state not in ACTIVE_STATES:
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
            n = session.exec(
                update(Job).where(Job.id == job_id, Job.state.in_(ACTIVE_STATES)).values(**values)
            ).rowcount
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


def _row_fields(job: Job) -> dict:
    """The columns of a job row that change while it runs, for :attr:`JobManager.events`."""
    names = ("state", "progress", "message", "error", "traceback", "attempt")
    return {n: getattr(job, n) for n in names} | {
        "cancel_requested": job.cancel_requested,
        "started_at": job.started_at,
        "finished_at": job.finished_at,
        "updated_at": job.updated_at,
    }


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
