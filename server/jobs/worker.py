"""What runs inside a pool worker: one job attempt, from parameters to stored files.

The worker never touches SQLite. It reports progress through a small JSON file that the
API process polls, looks for a cancel file, writes its arrays into the attempt's own
artifact directory (temporary file + rename) and returns an :class:`Outcome` with the
metrics and file descriptors; the API process records them in one transaction.
"""

from __future__ import annotations

import json
import math
import os
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import artifacts
from .base import JobCancelled, JobOutput
from .kinds import get_kind
from .kinds.common import inline_motor


@dataclass(frozen=True, kw_only=True, slots=True)
class Task:
    """One attempt of a job, as sent to a worker (picklable)."""

    job_id: int
    attempt: int
    kind: str
    params: dict[str, Any]
    seed: int
    artifacts_root: str
    rel_dir: str  # the attempt's artifact directory, relative to artifacts_root
    progress_path: str
    cancel_path: str
    files: dict[str, str] = field(default_factory=dict)  # input files: param -> abs path


@dataclass(frozen=True, kw_only=True, slots=True)
class Outcome:
    """The result of an attempt, as returned to the API process."""

    job_id: int
    attempt: int
    status: str  # succeeded, failed or cancelled
    metrics: dict[str, float | None] = field(default_factory=dict)
    files: list[artifacts.StoredFile] = field(default_factory=list)
    error: str | None = None
    traceback: str | None = None


def write_progress(path: str | Path, **fields: Any) -> None:
    """Replace the progress file atomically (the API process may read it at any time)."""
    p = Path(path)
    tmp = p.with_name(f".{p.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    tmp.write_text(json.dumps(fields))
    os.replace(tmp, p)


def read_progress(path: str | Path) -> dict[str, Any] | None:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


class ProgressReporter:
    """The ``progress(fraction, message)`` callable handed to a kind."""

    def __init__(self, task: Task, *, min_interval_s: float = 0.05) -> None:
        self.task = task
        self.min_interval_s = min_interval_s
        self.started = time.time()
        self._last = 0.0
        self._fraction = 0.0

    def cancelled(self) -> bool:
        return os.path.exists(self.task.cancel_path)

    def __call__(self, fraction: float, message: str = "") -> None:
        if self.cancelled():
            raise JobCancelled()
        try:
            f = float(fraction)
        except (TypeError, ValueError):
            f = self._fraction
        f = min(1.0, max(0.0, f)) if math.isfinite(f) else self._fraction
        self._fraction = f
        now = time.monotonic()
        if f < 1.0 and now - self._last < self.min_interval_s:
            return
        self._last = now
        self.write(
            attempt=self.task.attempt,
            pid=os.getpid(),
            started=self.started,
            progress=100.0 * f,
            message=str(message)[:500],
        )

    def write(self, **fields: Any) -> None:
        """Hand a progress report to the API process (here: the progress file)."""
        write_progress(self.task.progress_path, **fields)


def _metrics(raw: Any) -> dict[str, float | None]:
    out: dict[str, float | None] = {}
    for k, v in dict(raw or {}).items():
        key = str(k)[:200]
        try:
            x = float(v)
        except (TypeError, ValueError):
            continue
        out[key] = x if math.isfinite(x) else None
    return out


def _store(task: Task, output: JobOutput) -> list[artifacts.StoredFile]:
    root = Path(task.artifacts_root)
    files = [
        artifacts.write_array(root, task.rel_dir, str(name), array)
        for name, array in dict(output.arrays or {}).items()
    ]
    for name, text in dict(output.files or {}).items():
        media = "application/json" if str(name).endswith(".json") else "text/plain"
        files.append(artifacts.write_text(root, task.rel_dir, str(name), str(text), media))
    if output.summary is not None:
        files.append(artifacts.write_json(root, task.rel_dir, "summary.json", output.summary))
    return files


Store = Callable[[Task, JobOutput], list[artifacts.StoredFile]]
"""Keeps a kind's output (default: files in the attempt's artifact directory)."""


def execute(
    task: Task, *, progress: ProgressReporter | None = None, store: Store | None = None
) -> Outcome:
    """Run one attempt; never raises (errors come back as a failed outcome).

    ``progress`` and ``store`` default to the shared-disk ones (progress and cancel files,
    artifacts written here); a worker without the API's disk passes its own
    (:mod:`server.jobs.dask`).
    """
    progress = ProgressReporter(task) if progress is None else progress
    store = _store if store is None else store
    root = Path(task.artifacts_root)
    try:
        progress(0.0, "running")
        kind = get_kind(task.kind)
        params = {**task.params, "seed": task.seed}
        if kind.file_params or kind.motor_params:
            params["files"] = dict(task.files)
        output = kind.run(params, progress)
        if isinstance(output, dict):
            output = JobOutput(**output)
        if not isinstance(output, JobOutput):
            raise TypeError(f"kind {task.kind!r} returned {type(output).__name__}, not JobOutput")
        if progress.cancelled():
            raise JobCancelled()
        files = store(task, output)
        return Outcome(
            job_id=task.job_id,
            attempt=task.attempt,
            status="succeeded",
            metrics=_metrics(output.metrics),
            files=files,
        )
    except JobCancelled:
        artifacts.remove_dir(root, task.rel_dir)
        return Outcome(job_id=task.job_id, attempt=task.attempt, status="cancelled")
    except BaseException as e:  # noqa: BLE001  (a job's error is data, the worker lives on)
        written = artifacts.dir_bytes(root, task.rel_dir) if artifacts.disk_full(e) else 0
        artifacts.remove_dir(root, task.rel_dir)
        if isinstance(e, KeyboardInterrupt | SystemExit):
            raise
        return Outcome(
            job_id=task.job_id,
            attempt=task.attempt,
            status="failed",
            error=_error_text(e, task, written)[:2000],
            traceback=traceback.format_exc()[-20000:],
        )


def _error_text(e: BaseException, task: Task, written: int) -> str:
    """A failure in words; a full disk says how much is free (the attempt's files
    removed) and needed: what the attempt had written and was writing when the store
    refused a file, else the kind's estimate (``JobKind.disk_bytes``)."""
    full = artifacts.disk_full(e)
    if full is None:
        return f"{type(e).__name__}: {e}"
    free = artifacts.free_bytes(Path(task.artifacts_root))
    estimate = _disk_estimate(task)
    if isinstance(full, artifacts.DiskFull):
        basis = "at least: what this attempt had written and the file it was writing"
        if estimate is not None:
            basis += f"; the {task.kind} kind's estimate is {artifacts.megabytes(estimate)}"
        return artifacts.disk_full_message(free, written + full.writing, basis)
    if estimate is None:
        return f"the data directory is full: {artifacts.megabytes(free)} free ({full})"
    basis = f"the {task.kind} kind's estimate for these parameters"
    return artifacts.disk_full_message(free, estimate, basis)


def _disk_estimate(task: Task) -> int | None:
    """The kind's ``disk_bytes`` for this attempt, from its input files (their sizes, its
    motor's encoder states); None when it cannot be made."""
    try:
        kind = get_kind(task.kind)
        need = kind.disk_bytes
        if not callable(need):
            return int(need)
        inputs = {n: os.path.getsize(task.files[n]) for n in kind.file_params if n in task.files}
        tables = [task.files[f"{n}.K"] for n in kind.motor_params if f"{n}.K" in task.files]
        if tables:
            inputs["n_enc"] = int(np.load(tables[0], mmap_mode="r").shape[0])
        elif isinstance(task.params.get("motor"), dict):
            inputs["n_enc"] = inline_motor(task.params["motor"]).n_enc
        return int(need({**task.params, "seed": task.seed}, inputs))
    except Exception:  # noqa: BLE001  (the message then goes without it)
        return None


def warm_up() -> int:
    """A no-op that makes the pool start its processes and import the kinds."""
    return os.getpid()


def init_worker(parent_pid: int) -> None:
    """Pool-process initializer: exit when the API process is gone (SIGKILL included)."""

    def watch() -> None:
        while True:
            if os.getppid() != parent_pid:
                os._exit(1)
            time.sleep(0.25)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()
