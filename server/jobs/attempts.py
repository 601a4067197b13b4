"""A job attempt this server runs: its :class:`~server.jobs.worker.Task`, its files on
disk and the progress reports its worker writes.

Each attempt has a scratch directory ``jobs_dir/<job>/<attempt>`` (the progress file the
worker replaces, the cancel file the API process touches) and an artifact directory
``artifacts_dir/jobs/<job>/<attempt>`` (:func:`job_artifact_dir`).
"""

from __future__ import annotations

import dataclasses
import os
import shutil
from concurrent.futures import Future
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy.engine import Engine
from sqlmodel import Session

from .. import artifacts
from ..config import Settings
from ..db import read_session
from ..models import ACTIVE_STATES, Job
from . import store
from .kinds import get_kind
from .worker import Task, read_progress


def job_artifact_dir(job_id: int, attempt: int) -> str:
    """An attempt's artifact directory, relative to the artifact root."""
    return f"jobs/{job_id}/{attempt}"


@dataclass(frozen=True, slots=True)
class Report:
    """A progress report of a worker: its fields, whether it is the attempt's first, and
    the progress file's modification time it was read at."""

    fields: dict[str, Any]
    first: bool
    mtime: int


@dataclass(slots=True)
class ActiveJob:
    """An attempt handed to the pool, and what the monitor has seen of it."""

    task: Task
    future: Future | None = None
    generation: int = 0  # of the pool it was submitted to
    progress_mtime: int = 0
    started: bool = False
    restarts: int = 0  # resubmissions after a broken pool

    def new_report(self) -> Report | None:
        """The worker's progress report if it changed since the last one written
        (:meth:`written`); None when there is nothing new."""
        try:
            mtime = os.stat(self.task.progress_path).st_mtime_ns
        except OSError:
            return None
        if mtime == self.progress_mtime:
            return None
        p = read_progress(self.task.progress_path)
        if not p or p.get("attempt") != self.task.attempt:
            return None
        return Report(fields=p, first=not self.started, mtime=mtime)

    def written(self, report: Report) -> None:
        """``report`` is in the job's row: the next one is newer, and the attempt started.
        A report the database did not take stays new, and the worker's latest one is
        written at the next try."""
        self.progress_mtime = max(self.progress_mtime, report.mtime)
        self.started = True

    def worker_pid(self) -> int | None:
        """The pid of the process that reported this attempt's progress, if any did."""
        p = read_progress(self.task.progress_path)
        return p.get("pid") if p and p.get("attempt") == self.task.attempt else None

    def request_stop(self) -> None:
        """Touch the cancel file the worker looks for."""
        Path(self.task.cancel_path).parent.mkdir(parents=True, exist_ok=True)
        Path(self.task.cancel_path).touch()


class MissingInput(Exception):
    """An input file of a job (a motor's table, an uploaded artifact) is gone."""


def load_task(*, engine: Engine, settings: Settings, job_id: int, owner: str) -> Task | None:
    """The task of a job's current attempt, its input files resolved; None when the job
    is not active or is not ``owner``'s. Raises :class:`MissingInput`."""
    with read_session(engine) as session:
        job = store.get_job(session=session, job_id=job_id)
        if job is None or job.state not in ACTIVE_STATES or job.owner != owner:
            return None
        task = new_task(job, settings)
        try:
            files = input_files(session=session, job=job, root=settings.artifacts_dir)
        except ValueError as e:
            raise MissingInput(str(e)) from None
    return dataclasses.replace(task, files=files)


def new_task(job: Job, settings: Settings) -> Task:
    """The task of a job row's current attempt (input files not yet resolved), with its
    scratch directory made and, if a cancel was asked for, its cancel file touched."""
    scratch = settings.jobs_dir / str(job.id) / str(job.attempt)
    scratch.mkdir(parents=True, exist_ok=True)
    task = Task(
        job_id=job.id,
        attempt=job.attempt,
        kind=job.kind,
        params=dict(job.params),
        seed=int(job.seed or 0),
        artifacts_root=str(settings.artifacts_dir),
        rel_dir=job_artifact_dir(job.id, job.attempt),
        progress_path=str(scratch / "progress.json"),
        cancel_path=str(scratch / "cancel"),
    )
    if job.cancel_requested:
        Path(task.cancel_path).touch()
    return task


def input_files(*, session: Session, job: Job, root: Path) -> dict[str, str]:
    """Absolute paths of a job's input artifacts (``JobKind.motor_params`` and
    ``file_params``); a ValueError names a missing one."""
    try:
        kind = get_kind(job.kind)
    except ValueError:
        return {}  # the worker reports the unknown kind
    out = {}
    for name in kind.motor_params:
        motor_id = job.params.get(name)
        if motor_id is not None:
            out |= _motor_files(session=session, name=name, motor_id=motor_id, root=root)
    for name in kind.file_params:
        art = store.get_artifact(session=session, artifact_id=job.params.get(name))
        if art is None:
            raise ValueError(f"{name}: artifact {job.params.get(name)} does not exist")
        try:
            out[name] = str(artifacts.resolve(root, art.path))
        except (PermissionError, FileNotFoundError):
            raise ValueError(f"{name}: the file of artifact {art.id} is gone") from None
    return out


def _motor_files(*, session: Session, name: str, motor_id: Any, root: Path) -> dict[str, str]:
    """A motor parameter's tables (``<name>.K``, ``<name>.tau_cog``) and pole pairs."""
    motor = store.get_motor(session=session, motor_id=motor_id)
    if motor is None:
        raise ValueError(f"{name}: motor {motor_id} does not exist")
    out = {}
    for part, art_id in (("K", motor.emf_artifact_id), ("tau_cog", motor.cogging_artifact_id)):
        art = store.get_artifact(session=session, artifact_id=art_id)
        try:
            out[f"{name}.{part}"] = str(artifacts.resolve(root, art.path))
        except (AttributeError, PermissionError, FileNotFoundError):
            raise ValueError(f"{name}: the {part} table of motor {motor_id} is gone") from None
    out[f"{name}.P"] = str(motor.pole_pairs)
    return out


def remove_scratch(settings: Settings, job_id: int) -> None:
    """Delete a job's scratch directories (progress and cancel files of every attempt)."""
    shutil.rmtree(settings.jobs_dir / str(job_id), ignore_errors=True)


def clean_attempts(settings: Settings, job_id: int) -> None:
    """Delete every attempt's partial files of a job about to run again."""
    shutil.rmtree(settings.artifacts_dir / "jobs" / str(job_id), ignore_errors=True)
    remove_scratch(settings, job_id)
