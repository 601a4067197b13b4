"""The job executor on a Dask ``distributed`` cluster (``RIPPLELAB_DASK_SCHEDULER``).

:class:`DaskExecutor` is a :class:`concurrent.futures.Executor` that the job manager uses
in place of its local process pool; nothing else in the manager changes. Each job attempt
is one task on the cluster (:func:`run_job`), and the large sweeps inside it are split into
tasks of one rig run or one rig draw each by :class:`DaskMapper`, the distributed mapper
of :mod:`sim.dispatch`: from inside the job's task it submits the pieces with
``distributed.get_client()``, leaves its worker thread (``secede``) while they run and
takes a thread back (``rejoin``) when they are all in — Dask's tasks-launching-tasks
pattern, so a job holds no worker thread while its pieces run.

Nothing needs a disk shared between the API process and the workers:

- **progress** — the job's task sends its reports as Dask events
  (``Worker.log_event``) on a topic of this executor; the API process subscribes
  (``Client.subscribe_topic``) and writes each report to the attempt's progress file on
  its own disk, which the manager polls as for the local pool;
- **cancel** — the manager's ``future.cancel()`` sets a ``distributed.Event`` of the
  attempt; the job's progress calls and the mapper look at it, raise
  :class:`~server.jobs.base.JobCancelled` and cancel the pieces still queued or running;
- **input files** (an uploaded log, a stored motor's tables) travel with the task as
  bytes; **outputs** (arrays, texts, summary) come back with the result and are stored
  in the API process's artifact directory.

Failures: a worker lost mid-job makes the scheduler run its tasks again on the others
(each piece carries its seed, so the job's result does not change); a task whose workers
die :data:`ALLOWED_FAILURES` + 1 times fails the job (``KilledWorker``). A scheduler lost
fails every job it was running with a message that says so; the next submission connects
again, so the job can be resubmitted once the scheduler is back.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import os
import tempfile
import threading
import time
import uuid
from concurrent.futures import Executor, Future
from pathlib import Path
from typing import Any

from ripplelab.sim.dispatch import Done, use_mapper

from .base import JobCancelled, JobOutput
from .worker import Outcome, ProgressReporter, Task, _store, execute, write_progress

log = logging.getLogger("ripplelab.jobs.dask")

CONNECT_TIMEOUT_S = 10.0
"""How long the API process waits for the scheduler (connecting, and reconnecting after
the connection broke before the client gives up)."""
CANCEL_POLL_S = 0.25
"""How often a job's task asks the scheduler whether the job was cancelled."""
ALLOWED_FAILURES = 3
"""Workers a task may lose before it fails (``distributed.scheduler.allowed-failures``)."""
WORKER_ENV = {
    # Dask's advice for numpy work ("Memory not released back to the OS"): glibc returns
    # freed memory above 64 KiB to the OS at once. Set before the worker process starts.
    "MALLOC_TRIM_THRESHOLD_": "65536",
    # one task per worker thread: the compiled kernel runs on one core inside a task
    "NUMBA_NUM_THREADS": "1",
    # and so do numpy's BLAS/LAPACK calls (as a Dask nanny sets for the workers it starts;
    # a worker started without one has OpenBLAS's spinning threads take the kernel's core)
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
}
"""Environment of every Dask worker process (:func:`local_cluster`, compose.yaml)."""


def _cancel_event_name(task: Task, run_id: str) -> str:
    return f"ripplelab-cancel-{run_id}-{task.job_id}-{task.attempt}"


# ------------------------------------------------------------------------ worker side


class _RemoteReporter(ProgressReporter):
    """Progress as Dask events; cancel as a ``distributed.Event`` (no shared disk)."""

    def __init__(self, task: Task, *, topic: str, cancel_name: str) -> None:
        super().__init__(task)
        self.topic = topic
        self.cancel_name = cancel_name
        self._checked = -float("inf")
        self._cancelled = False

    def cancelled(self) -> bool:
        if self._cancelled:
            return True
        now = time.monotonic()
        if now - self._checked >= CANCEL_POLL_S:
            from distributed import Event

            self._checked = now
            try:
                self._cancelled = bool(Event(self.cancel_name).is_set())
            except Exception:  # the scheduler is gone: the API side fails the job
                pass
        return self._cancelled

    def write(self, **fields: Any) -> None:
        from distributed import get_worker

        msg = {"job_id": self.task.job_id, "attempt": self.task.attempt, **fields}
        try:
            get_worker().log_event(self.topic, msg)
        except ValueError:  # not in a worker (a test calling run_job directly)
            pass


class DaskMapper:
    """The distributed mapper of :mod:`sim.dispatch`: one Dask task per piece.

    Parameters
    ----------
    cancelled : callable, optional
        Asked after each finished piece; True cancels the pieces left and raises
        :class:`~server.jobs.base.JobCancelled`.
    """

    distributed = True

    def __init__(self, cancelled=None) -> None:
        self.cancelled = cancelled
        self.tasks_done = 0
        """Pieces finished so far (every map of this mapper)."""

    def map(self, fn, items, *, on_done: Done | None = None) -> list:
        from distributed import as_completed, get_client, rejoin, secede

        items = list(items)
        if not items:
            return []
        client = get_client()
        call, parts, shared = _shared_once(client, fn, items)
        futures = client.map(call, parts, pure=False, **shared)
        index = {f.key: k for k, f in enumerate(futures)}
        pending = {f.key: f for f in futures}
        results: list[Any] = [None] * len(items)
        in_task = _in_task()
        if in_task:
            secede()  # free this worker's thread for the pieces
        try:
            # results gathered as they come in, by the client's event loop, handed over
            # in batches (no round trip per piece from this thread)
            n = 0
            done = as_completed(futures, with_results=True)
            del futures  # each piece's result is released on the cluster once it is here
            for batch in done.batches():
                for fut, value in batch:
                    results[index[fut.key]] = value
                    del pending[fut.key]
                    n += 1
                    self.tasks_done += 1
                    if on_done is not None:
                        on_done(n, len(items))
                if self.cancelled is not None and self.cancelled():
                    raise JobCancelled()
        except BaseException:
            client.cancel(list(pending.values()))
            raise
        finally:
            if in_task:
                rejoin()
        return results


def _shared_once(client, fn, items: list) -> tuple:
    """``(fn, items, kwargs)`` for ``client.map``, with what every item shares sent once.

    Items that are tuples holding the same object at a position (the motor and the rig of
    every point of a ``run_many`` call) get it sent to the cluster once, as the result of
    a task, and each piece receives that result instead of its own copy.
    """
    first = items[0]
    if not isinstance(first, tuple) or len(items) < 2:
        return fn, items, {}
    if any(not isinstance(x, tuple) or len(x) != len(first) for x in items):
        return fn, items, {}
    shared = [
        j
        for j, v in enumerate(first)
        if v is not None and not isinstance(v, int | float | str) and all(x[j] is v for x in items)
    ]
    if not shared:
        return fn, items, {}
    # a task that returns the value, not a scatter: lost with a worker, it runs again
    stored = [client.submit(_value, first[j], pure=False) for j in shared]
    rest = [tuple(v for j, v in enumerate(x) if j not in shared) for x in items]
    call = functools.partial(_with_shared, fn, tuple(shared), len(first))
    return call, rest, {"values": stored}  # futures in kwargs arrive as their values


def _value(v):
    return v


def _with_shared(fn, positions: tuple, n: int, part: tuple, *, values: list):
    """Rebuild an item from its own part and the shared values, then run ``fn`` on it."""
    own = iter(part)
    by_pos = dict(zip(positions, values, strict=True))
    return fn(tuple(by_pos[j] if j in by_pos else next(own) for j in range(n)))


def _in_task() -> bool:
    try:
        from distributed import get_worker

        get_worker()
    except ValueError:
        return False
    return True


def run_job(task: Task, topic: str, cancel_name: str, blobs: dict[str, bytes]):
    """One job attempt as a Dask task: :func:`~server.jobs.worker.execute` with remote
    progress, input files from ``blobs`` and the output returned instead of stored.

    Returns ``(Outcome, JobOutput | None)``.
    """
    reporter = _RemoteReporter(task, topic=topic, cancel_name=cancel_name)
    kept: dict[str, JobOutput] = {}

    def keep(_task: Task, output: JobOutput) -> list:
        kept["output"] = output
        return []

    with tempfile.TemporaryDirectory(prefix="ripplelab-job-") as tmp:
        files = dict(task.files)
        for k, (name, data) in enumerate(blobs.items()):
            path = Path(tmp) / f"{k}{Path(files[name]).suffix}"
            path.write_bytes(data)
            files[name] = str(path)
        task = dataclasses.replace(task, files=files)
        with use_mapper(DaskMapper(cancelled=reporter.cancelled)):
            outcome = execute(task, progress=reporter, store=keep)
    return outcome, kept.get("output")


def worker_state() -> dict:
    """What a worker process holds: its pid, environment of interest and how many times the
    rig kernel was compiled in it (numba keeps compiled code per process)."""
    from ripplelab.sim.rig import kernel

    return {
        "pid": os.getpid(),
        "env": {k: os.environ.get(k) for k in WORKER_ENV},
        "compiled": {
            "simulate_batch": len(kernel.simulate_batch.overloads),
            "simulate_batch_parallel": len(kernel.simulate_batch_parallel.overloads),
        },
    }


# ------------------------------------------------------------------------ API side


class _JobFuture(Future):
    """The manager's future of one job attempt on the cluster."""

    def __init__(self, executor: DaskExecutor, task: Task) -> None:
        super().__init__()
        self.executor = executor
        self.task = task
        self.dask_future = None
        self._state_lock = threading.Lock()

    def mark_running(self) -> bool:
        """Move to running once (from a progress report or the result); False when the
        future was cancelled first."""
        with self._state_lock:
            if self.running():
                return True
            if self.done():
                return False
            return self.set_running_or_notify_cancel()

    def cancel(self) -> bool:
        self.executor._signal_cancel(self)
        with self._state_lock:
            cancelled = super().cancel()
        if not cancelled:
            return False  # running: its task stops at its next progress call
        if self.dask_future is not None:
            self.dask_future.cancel()
        return True


class DaskExecutor(Executor):
    """Runs job attempts on a Dask cluster.

    Parameters
    ----------
    address : str
        The scheduler, ``tcp://HOST:PORT`` (or a cluster's ``scheduler_address``).
    cluster : optional
        A cluster this executor owns (``LocalCluster``), closed at :meth:`shutdown`.
    """

    def __init__(self, address: str, *, cluster: Any = None) -> None:
        self.address = address
        self.cluster = cluster
        self.run_id = uuid.uuid4().hex[:12]
        self.topic = f"ripplelab-progress-{self.run_id}"
        self._client = None
        self._lock = threading.RLock()
        self._active: dict[tuple[int, int], _JobFuture] = {}
        self._closed = False

    # -- the client

    def _connect(self):
        from distributed import Client

        c = self._client
        if c is not None and c.status == "connecting":
            deadline = time.monotonic() + CONNECT_TIMEOUT_S
            while c.status == "connecting" and time.monotonic() < deadline:
                time.sleep(0.1)
        if c is None or c.status != "running":
            if c is not None:
                try:
                    c.close(timeout=2)
                except Exception:
                    pass
            c = self._client = Client(self.address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
        c.subscribe_topic(self.topic, self._on_progress)
        return c

    @property
    def client(self):
        """The connected client (connects when needed)."""
        with self._lock:
            return self._connect()

    # -- Executor

    def submit(self, fn, /, *args, **kwargs) -> Future:
        if fn is not execute or len(args) != 1 or kwargs:
            raise TypeError("DaskExecutor runs job attempts: submit(execute, task)")
        task: Task = args[0]
        with self._lock:
            if self._closed:
                raise RuntimeError("cannot submit after shutdown")
            fut = _JobFuture(self, task)
            try:
                client = self._connect()
            except Exception as e:  # unreachable scheduler: the job fails, clearly
                fut.set_result(
                    self._failed(
                        task,
                        f"the Dask scheduler at {self.address} "
                        f"cannot be reached ({type(e).__name__}: {e})",
                    )
                )
                return fut
            try:
                blobs = {
                    name: Path(path).read_bytes()
                    for name, path in task.files.items()
                    if os.path.isabs(path) and os.path.isfile(path)
                }
            except OSError as e:
                fut.set_result(self._failed(task, f"an input file cannot be read: {e}"))
                return fut
            self._active[(task.job_id, task.attempt)] = fut
            dfut = client.submit(
                run_job,
                task,
                self.topic,
                _cancel_event_name(task, self.run_id),
                blobs,
                key=f"ripplelab-job-{task.job_id}-{task.attempt}-{uuid.uuid4().hex[:8]}",
                pure=False,
            )
            fut.dask_future = dfut
        dfut.add_done_callback(lambda f, fut=fut: self._settle(fut, f))
        return fut

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            self._closed = True
            futs = list(self._active.values())
            client, self._client = self._client, None
        if cancel_futures and client is not None and client.status == "running":
            for fut in futs:
                self._signal_cancel(fut, client)
        if client is not None:
            try:
                client.close(timeout=5)
            except Exception:
                pass
        if self.cluster is not None:
            try:
                self.cluster.close(timeout=10)
            except Exception:
                pass

    # -- internals

    @staticmethod
    def _failed(task: Task, error: str) -> Outcome:
        return Outcome(job_id=task.job_id, attempt=task.attempt, status="failed", error=error)

    def _signal_cancel(self, fut: _JobFuture, client=None) -> None:
        from distributed import Event

        try:
            client = client or self.client
            Event(_cancel_event_name(fut.task, self.run_id), client=client).set()
        except Exception:
            log.warning("could not signal the cancel of job %s", fut.task.job_id)

    def _on_progress(self, event) -> None:
        _, msg = event
        try:
            key = (int(msg.pop("job_id")), int(msg["attempt"]))
        except (KeyError, TypeError, ValueError):
            return
        fut = self._active.get(key)
        if fut is None:
            return
        if not fut.mark_running():
            return
        try:
            write_progress(fut.task.progress_path, **msg)
        except OSError:
            pass

    def _settle(self, fut: _JobFuture, dfut) -> None:
        """The cluster's answer for one attempt, as the manager's :class:`Outcome`."""
        task = fut.task
        self._active.pop((task.job_id, task.attempt), None)
        if fut.cancelled():
            return
        try:
            outcome = self._outcome(task, dfut)
        except Exception as e:  # never leave the manager's future pending
            outcome = self._failed(task, f"{type(e).__name__}: {e}")
        if fut.mark_running():
            fut.set_result(outcome)

    def _outcome(self, task: Task, dfut) -> Outcome:
        status = dfut.status
        if status == "finished":
            outcome, output = dfut.result()
            if outcome.status == "succeeded" and output is not None:
                outcome = dataclasses.replace(outcome, files=_store(task, output))
            return outcome
        if status == "cancelled":
            return self._failed(
                task,
                f"the connection to the Dask scheduler at {self.address} was lost while "
                "the job ran; resubmit the job when the scheduler is back",
            )
        exc = dfut.exception()
        if type(exc).__name__ == "KilledWorker":
            return self._failed(
                task,
                f"KilledWorker: the job's task was running on {ALLOWED_FAILURES + 1} Dask "
                f"workers that died ({exc})",
            )
        return self._failed(task, f"{type(exc).__name__}: {exc}")


def local_cluster(n_workers: int):
    """A ``LocalCluster`` of ``n_workers`` worker processes, one thread each, with
    :data:`WORKER_ENV` set before each worker process starts."""
    import dask
    from distributed import LocalCluster

    env = {f"distributed.nanny.pre-spawn-environ.{k}": v for k, v in WORKER_ENV.items()}
    with dask.config.set(env):
        return LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
        )


def dask_executor_factory(address: str | None, *, local_workers: int | None = None):
    """The manager's executor factory: a :class:`DaskExecutor` on the scheduler at
    ``address``, or on a new :func:`local_cluster` of ``local_workers`` workers."""

    def make() -> DaskExecutor:
        if local_workers:
            cluster = local_cluster(local_workers)
            return DaskExecutor(cluster.scheduler_address, cluster=cluster)
        return DaskExecutor(str(address))

    return make
