"""What a job kind is: its parameter model, its run function and its recording hook.

A kind is a :class:`JobKind`: a pydantic model that validates its parameters at
submission (a bad parameter is a 422 before any row is written) and a function
``run(params: dict, progress: Progress) -> JobOutput`` that runs headless in a worker.
``params`` are the validated parameters plus ``params["seed"]``, the job's seed (always
present: the server draws one when the client gives none, so a rerun repeats the run).
``progress(fraction, message)`` reports 0 <= fraction <= 1 and raises
:class:`JobCancelled` when the job was cancelled; call it now and then.

The function returns scalar ``metrics`` (stored as rows), named numpy ``arrays`` (stored
as ``.npy`` artifacts), text ``files`` (a calibration file, an export) and an optional
JSON-able ``summary`` (stored as ``summary.json``). It must not know the database or the
request: kinds are thin adapters over ``sim``.

Inputs that are files (an uploaded log) are named by artifact id in the parameters
listed in ``file_params``; the API process resolves them and the kind finds the paths in
``params["files"][name]`` — a client never names a path. A kind may also ``record``
domain rows (a calibration) from its output, in the API process, in the transaction that
marks the job succeeded.

A kind is declared once, in its module of :mod:`ripplelab.server.jobs.kinds` (listed in
``BUILTIN``): besides its parameters, ``run`` and ``record``, where its results are shown
(``page``: the dashboard page a job links to, and its entry in the navigation), how they
are drawn (``figures``: ``"module:function"`` of :mod:`ripplelab.figures`, taking a
:class:`ripplelab.figures.stored.StoredJob`), what the Compare view takes from a job
(``compare``) and whether the 3D rig replays it (``replay``). Routes, ``/jobs/kinds``, the
navigation, the result pages, the 3D catalog and the tests' lists are derived from the
registry.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict

Progress = Callable[[float, str], None]
"""``progress(fraction 0..1, message)``; raises :class:`JobCancelled` on cancel."""


class JobCancelled(Exception):
    """Raised by ``progress`` inside a kind when its job was cancelled."""


@dataclass(frozen=True, kw_only=True, slots=True)
class JobOutput:
    """What a kind returns.

    Parameters
    ----------
    metrics : mapping str -> float
        Scalar metrics, one row each (NaN and infinities are stored as null).
    arrays : mapping str -> ndarray
        Named arrays, each stored as ``<name>.npy`` with its sha256, dtype and shape.
    summary : mapping, optional
        A small JSON-able document (a study's table), stored as ``summary.json``.
    """

    metrics: Mapping[str, float] = field(default_factory=dict)
    arrays: Mapping[str, np.ndarray] = field(default_factory=dict)
    summary: Mapping[str, Any] | None = None
    files: Mapping[str, str] = field(default_factory=dict)
    """Text files by name (``"calibration.json"``), stored as artifacts."""


@dataclass(frozen=True, kw_only=True, slots=True)
class RecordContext:
    """What a kind's ``record`` hook gets (API process, inside the job's transaction).

    ``artifacts`` are the job's artifact rows by file name, flushed (they have ids).
    """

    session: Any
    job: Any
    artifacts: Mapping[str, Any]
    metrics: Mapping[str, float | None]
    summary: Mapping[str, Any] | None


@dataclass(frozen=True, kw_only=True, slots=True)
class Page:
    """A page of the dashboard that shows a kind's results: ``web/<name>.html`` at
    ``/<name>``, listed in the navigation as ``title``. Kinds may share a page."""

    name: str
    title: str


@dataclass(frozen=True, kw_only=True, slots=True)
class JobKind:
    """A registered job kind."""

    name: str
    title: str
    params: type[BaseModel]
    run: Callable[[dict[str, Any], Progress], JobOutput]
    description: str = ""
    file_params: tuple[str, ...] = ()
    """Parameters that hold artifact ids of input files."""
    motor_params: tuple[str, ...] = ()
    """Parameters that may hold the id of a stored motor; the API process resolves it to
    ``params["files"]["<name>.K"]``, ``["<name>.tau_cog"]`` (``.npy`` paths) and
    ``["<name>.P"]`` (the pole pairs)."""
    motor_check: Callable[[Mapping[str, Any], str, Any], None] | None = None
    """``motor_check(params, name, motor)``: raises ValueError when the stored motor
    ``motor`` (a ``sim.motor.Motor``) named by parameter ``name`` cannot run with
    ``params``; checked at submission (422 naming the parameter)."""
    record: Callable[[RecordContext], None] | None = None
    """Creates domain rows from a succeeded job's output (API process)."""
    page: Page | None = None
    """The dashboard page that shows a succeeded job of this kind (None: the Jobs page)."""
    figures: str | None = None
    """``"module:function"``: ``function(job: StoredJob) -> FigureSet``, the figures of a
    succeeded job (``GET /figures/jobs/{id}``); None: the kind has no figures. Named, not
    imported, so that a worker never loads plotly."""
    compare: str | None = None
    """``"module:function"``: ``function(job: StoredJob) -> dict``, what the Compare view
    overlays of a job of this kind; None: its metrics only."""
    replay: str | None = None
    """What the 3D rig replays of a job of this kind: ``"run"`` (the job is one rig run
    and stores its logs) or ``"runs"`` (the job keeps several runs' last revolutions, as
    a campaign does); None: nothing."""
    disk_bytes: Callable[[Mapping[str, Any], Mapping[str, int]], int] | int = 0
    """The most bytes a job's artifacts take: a constant, or ``disk_bytes(params,
    inputs)`` of its validated parameters and what the API process knows of its inputs
    (``inputs["n_enc"]``: the encoder states of its motor, stored or inline; per file
    parameter, its file's size in bytes). A job is refused at submission when the data
    directory has less free space; a full disk's message names it. Measured per kind
    (docs/server.md#a-full-disk)."""

    def resolve(self, attr: str) -> Callable[..., Any] | None:
        """The function named by ``figures`` or ``compare``, imported (None if unset)."""
        ref = getattr(self, attr)
        if ref is None:
            return None
        module, _, name = ref.partition(":")
        return getattr(importlib.import_module(module), name)


class Params(BaseModel):
    """Base of the parameter models: unknown keys and coercions are errors."""

    model_config = ConfigDict(extra="forbid", strict=True)
