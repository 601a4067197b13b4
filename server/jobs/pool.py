"""The pool that runs job attempts, rebuilt when a dying worker breaks it.

A worker process that dies (``os._exit``, SIGKILL, a crash in compiled code) breaks a
``concurrent.futures`` process pool: every future of it fails with ``BrokenProcessPool``
and the pool terminates its other workers (SIGTERM). :class:`Pool` then builds a new
executor (one *generation* per executor) and hands the manager the broken one's worker
processes once, so that their exit codes tell the job whose worker died on its own
(:func:`died_on_its_own`) from those the pool took down with it.

The worker processes are known without reading the pool's private table:
:class:`WorkerPool` passes the pool its own multiprocessing context (the pool's public
``mp_context``, with which it launches its workers), and that context keeps every
process it starts, ended ones included.
"""

from __future__ import annotations

import logging
import multiprocessing.connection
import multiprocessing.context
import os
import signal
import threading
import time
from collections.abc import Callable
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from multiprocessing.process import BaseProcess

from ..config import Settings
from .worker import init_worker, warm_up

log = logging.getLogger("ripplelab.jobs")

ExecutorFactory = Callable[[], Executor]

MAX_RESTARTS = 3
"""How often a job is resubmitted after other jobs' workers broke its pool."""


class _Launcher(multiprocessing.context.SpawnContext):
    """A spawn context that keeps every process it starts (a pool's workers)."""

    def __init__(self) -> None:
        super().__init__()
        self._started: list[BaseProcess] = []
        self._started_lock = threading.Lock()

    def Process(self, *args, **kwargs) -> BaseProcess:  # noqa: N802  (the context's API)
        proc = multiprocessing.context.SpawnProcess(*args, **kwargs)
        with self._started_lock:
            self._started.append(proc)
        return proc

    def processes(self) -> dict[int, BaseProcess]:
        with self._started_lock:
            return {p.pid: p for p in self._started if p.pid is not None}


class WorkerPool(ProcessPoolExecutor):
    """A spawn-context process pool that knows every worker process it started."""

    def __init__(self, max_workers: int, *, initializer=None, initargs: tuple = ()) -> None:
        self._launcher = _Launcher()
        super().__init__(
            max_workers, mp_context=self._launcher, initializer=initializer, initargs=initargs
        )

    def worker_processes(self) -> dict[int, BaseProcess]:
        """Every worker process this pool started, by pid, ended ones included."""
        return self._launcher.processes()


def default_executor_factory(settings: Settings) -> ExecutorFactory:
    """The pool of the settings: a Dask cluster (``dask_scheduler``, ``dask_local``), a
    spawn-context process pool, or threads."""
    if settings.dask_scheduler or settings.dask_local:
        from .dask import dask_executor_factory

        return dask_executor_factory(settings.dask_scheduler, local_workers=settings.dask_local)
    if settings.executor == "thread":
        return lambda: ThreadPoolExecutor(settings.workers, thread_name_prefix="job")
    parent = os.getpid()
    return lambda: WorkerPool(settings.workers, initializer=init_worker, initargs=(parent,))


def worker_processes(ex: Executor) -> dict[int, BaseProcess]:
    """The worker processes of a :class:`WorkerPool` by pid; none for other executors."""
    return ex.worker_processes() if isinstance(ex, WorkerPool) else {}


class Pool:
    """The executor of the job attempts, one generation per executor built."""

    def __init__(self, factory: ExecutorFactory, *, workers: int) -> None:
        self._factory = factory
        self._workers = workers
        self._executor: Executor | None = None
        self.generation = 0
        self._lock = threading.RLock()
        self._retired: dict[int, dict[int, BaseProcess]] = {}  # broken generations' workers
        self._breaks_handled: set[int] = set()

    def open(self) -> None:
        """Build the first executor; a process pool starts its workers at once."""
        with self._lock:
            self._executor = self._factory()
            self.generation += 1
            ex = self._executor
        if isinstance(ex, ProcessPoolExecutor):
            for _ in range(self._workers):
                ex.submit(warm_up)

    def submit(self, fn: Callable, *args) -> tuple[Future, int] | None:
        """Submit to the current executor, rebuilt first if it is broken: the future and
        its generation; None once the pool is closed."""
        with self._lock:
            if self._executor is None:
                return None
            try:
                return self._executor.submit(fn, *args), self.generation
            except (BrokenProcessPool, RuntimeError):
                self._rebuild_locked(self.generation)
                return self._executor.submit(fn, *args), self.generation

    def take_broken(self, generation: int) -> dict[int, BaseProcess] | None:
        """Once per broken generation: rebuild the pool if that generation is the current
        one, and return its worker processes by pid; None when already taken."""
        with self._lock:
            if generation in self._breaks_handled:
                return None
            self._breaks_handled.add(generation)
            self._rebuild_locked(generation)
            return self._retired.pop(generation, {})

    def _rebuild_locked(self, generation: int) -> None:
        if generation != self.generation or self._executor is None:
            return
        log.warning("job pool broken: building a new one")
        old = self._executor
        self._retired[generation] = worker_processes(old)  # to tell how each one ended
        self._executor = self._factory()
        self.generation += 1
        threading.Thread(target=shutdown, args=(old,), daemon=True).start()

    def detach(self) -> Executor | None:
        """Close the pool to new work; the executor, for :func:`shutdown`."""
        with self._lock:
            ex, self._executor = self._executor, None
        return ex


def shutdown(ex: Executor) -> None:
    """Shut a pool down without waiting for running jobs; stop its worker processes."""
    procs = list(worker_processes(ex).values())
    try:
        ex.shutdown(wait=False, cancel_futures=True)
    except Exception:
        pass
    for p in procs:
        try:
            p.terminate()
        except Exception:
            pass
    for p in procs:
        try:
            p.join(timeout=5)
        except Exception:
            pass


# ----------------------------------------------------------------------------------------
# How the workers of a broken pool ended


def exit_codes(procs: dict[int, BaseProcess]) -> dict[int, int | None]:
    """The exit codes of a broken pool's workers by pid (None: still running), once the
    pool has stopped them (their progress files then stay still)."""
    codes: dict[int, int | None] = {}
    for pid, proc in procs.items():
        proc.join(timeout=10)
        codes[pid] = exit_code(proc)
    return codes


def exit_code(proc, settle_s: float = 2.0) -> int | None:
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


def died_on_its_own(pid: int | None, codes: dict[int, int | None]) -> str | None:
    """How the worker ``pid`` of a broken pool died, if it died on its own; None when
    its job is innocent.

    A worker that died on its own ended with its own exit code (70 for ``os._exit(70)``,
    -9 for SIGKILL). One the pool terminated ends with SIGTERM, or has not ended yet when
    the pool is slow to stop it (no code): that job reruns (:data:`MAX_RESTARTS` bounds
    it). A job that never reported a pid has no worker to blame.
    """
    code = codes.get(pid)
    if pid is None or code is None or code == -signal.SIGTERM:
        return None
    return f"worker process {pid} {ending(code)}"


def ending(code: int | None) -> str:
    """How a process ended, from its exit code."""
    if code is None:
        return "ended"
    if code < 0:
        try:
            return f"was killed by signal {-code} ({signal.Signals(-code).name})"
        except ValueError:
            return f"was killed by signal {-code}"
    return f"exited with code {code}"
