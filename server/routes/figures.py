"""Figures of results for the dashboard, under ``/api/v1/figures`` (the router ``router``).

Every response is a FigureSet (``server.figures.FigureSet.to_dict()``)::

    {"figures": [{"key", "title", "thesis", "figure": {"data": [...], "layout": {...}}}],
     "tables":  [{"key", "title", "thesis", "columns": [...], "rows": [[...], ...]}]}

``figure`` is a plotly figure as JSON. Trace arrays are plotly typed arrays
``{"dtype": "f4" | "i4", "bdata": <base64 little-endian>, "shape": "n,m" (2-D only)}``,
which ``Plotly.react`` takes as they are; to read one in JavaScript (a CSV download):
``new Float32Array(Uint8Array.from(atob(bdata), c => c.charCodeAt(0)).buffer)`` (``i4``:
``Int32Array``). Plain lists appear where the data are labels (categories).

Endpoints (the stored results' in :mod:`ripplelab.server.routes.result_figures`):

- ``POST /figures/motor`` ``{"motor": <a motor description, as POST /motors takes>}`` —
  back EMF per phase and cogging against electrical and mechanical angle, their spectra
  (figs 7.3, 7.10, 7.12, 7.13, 7.16).
- ``GET /figures/motors/{motor_id}`` — the same for a stored motor.
- ``POST /figures/waveform`` — the body of ``POST /waveforms`` plus ``"overlay": ["SIN",
  "TDM*", ...]``: per-phase current (figs 4.1, 4.2, 4.6), torque output, metrics table.
- ``GET /figures/studies[?name=table-4.2]`` — Tables 4.1–4.3 with the thesis's numbers
  beside, figs 4.1–4.7 (computed once per process).
- ``GET /figures/jobs/{job_id}`` — a succeeded job's figures, drawn by its kind's
  ``figures`` function (``GET /jobs/kinds`` lists which kinds have figures).
- ``GET /figures/calibrations/{calibration_id}`` — alpha, beta, epsilon and the cogging
  estimate; the cogging per set-point (figs 7.21, 7.22), the decoupled torque (figs 7.19,
  7.20) and, where epsilon was estimated, H1 and its coherence (figs 7.17, 7.18).
- ``GET /figures/compare?jobs=1,2[,...]&calibrations=3[,...]`` — at least two results
  overlaid, their metrics side by side.

Every endpoint takes the query of :mod:`ripplelab.server.routes.figure_view`: ``width``
(the charts' width in CSS pixels, default 1200; line traces are sent with at most two
points a pixel column, the smallest and the largest of each), ``full=true`` (every point),
``keys=a,b`` (only these figures), ``first=N`` (the rest as stubs) and ``x0``, ``x1`` (a
zoomed x range).

Errors: 404 an unknown motor, job, calibration or figure key; 409 a job that has not
succeeded (or whose stored results are incomplete); 422 bad input, with a message naming it.
"""

from __future__ import annotations

import logging
import threading
from typing import Annotated, Any, Literal

from fastapi import APIRouter, HTTPException
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Field, field_validator

from ripplelab.figures import FigureSet
from ripplelab.figures.explorer import label, waveform_figures
from ripplelab.figures.motor import motor_figures
from ripplelab.figures.studies import THESIS_REF, study_figures
from ripplelab.sim.evaluate import waveform
from ripplelab.sim.methods import METHODS

from ..db import read_session
from ..deps import EngineDep, MotorStoreDep, SessionDep, SettingsDep
from ..errors import not_found, unprocessable
from ..schemas import (
    MotorCreate,
    MotorFromPreset,
    WaveformRequest,
    spec_dict,
)
from ._responses import IdPath, errors
from .figure_view import FigureViewDep, send

log = logging.getLogger("ripplelab.figures")

router = APIRouter(prefix="/figures", tags=["figures"], responses=errors(400, 404, 409, 413))

MAX_OVERLAY = 8


# ----------------------------------------------------------------------------------------
# Response and request models


class FigurePublic(BaseModel):
    key: str
    title: str
    thesis: str = Field(description="The thesis figure or table the chart corresponds to.")
    figure: dict[str, Any] | None = Field(
        None, description="A plotly figure (data, layout) as JSON; none in a stub."
    )
    wide: bool = Field(False, description="Drawn across the page's width (3D surfaces).")
    alt: dict[str, str] | None = Field(
        None,
        description="Another figure of the set that draws the same data another way "
        "(``key``; ``label``, its button's words: a map's 3D surface), drawn in this "
        "figure's card on demand.",
    )
    decimated: bool = Field(
        False,
        description="Its line traces are cut to the chart's width: the smallest and the "
        "largest point of every pixel column (full=true sends every point).",
    )
    resolution: dict[str, int] | None = Field(
        None,
        description="What the traces were cut to: the plot area's pixel columns, the "
        "points of the longest trace, the most points a trace was sent with.",
    )
    x_range: list[float] | None = Field(None, description="The x range asked for (x0, x1).")
    stub: bool = Field(False, description="Only the card (first=N): ask for it with keys=.")
    height: int | None = Field(None, description="A stub's chart height in pixels.")


class TablePublic(BaseModel):
    key: str
    title: str
    thesis: str
    columns: list[str]
    rows: list[list[Any]]


class FigureSetPublic(BaseModel):
    """Figures and tables of one view."""

    figures: list[FigurePublic]
    tables: list[TablePublic]


class MotorFigureRequest(BaseModel):
    """A motor to draw, described inline (nothing is stored)."""

    model_config = ConfigDict(extra="forbid", strict=True)

    motor: MotorCreate = Field(description="A motor description (as POST /motors takes).")


OverlayName = Annotated[str, Field(min_length=2, max_length=5)]


class WaveformFigureRequest(WaveformRequest):
    """``POST /waveforms``'s body and the methods to overlay."""

    overlay: list[OverlayName] = Field(
        default_factory=list,
        max_length=MAX_OVERLAY,
        description="Methods drawn beside the selected one (" + ", ".join(METHODS) + "; a "
        "trailing * imposes the star constraint), computed with the same motor, estimate, "
        "torque and cogging compensation.",
    )

    @field_validator("overlay")
    @classmethod
    def _known_methods(cls, v: list[str]) -> list[str]:
        for name in v:
            if name.lower().rstrip("*") not in METHODS:
                raise ValueError(f"overlay: unknown method {name!r}; known: {', '.join(METHODS)}")
        return v


def conflict(msg: str) -> HTTPException:
    return HTTPException(status_code=409, detail=msg)


# ----------------------------------------------------------------------------------------
# Motor


def _motor_set(m, name: str, view) -> Response:
    try:
        fs = motor_figures(m.P, m.K, m.tau_cog, name=name)
    except ValueError as e:
        raise unprocessable(str(e)) from None
    return send(fs, view)


@router.post("/motor", response_model=FigureSetPublic)
def motor_description_figures(
    req: MotorFigureRequest, motors: MotorStoreDep, settings: SettingsDep, view: FigureViewDep
) -> Response:
    """Back EMF and cogging of a described motor against electrical and mechanical angle,
    and their spectra (figs 7.3, 7.10, 7.12, 7.13, 7.16). Stores nothing."""
    spec = spec_dict(req.motor)
    try:
        m = motors.build_cached(spec, req.motor.model_dump_json())
    except ValueError as e:
        raise unprocessable(str(e), ("body", "motor")) from None
    if m.n_enc > settings.max_encoder_states:
        raise unprocessable("encoder_states above the server's limit", ("body", "motor"))
    name = req.motor.name or (req.motor.preset if isinstance(req.motor, MotorFromPreset) else "")
    return _motor_set(m, name or m.name, view)


@router.get("/motors/{motor_id:int}", response_model=FigureSetPublic)
def stored_motor_figures(
    motor_id: IdPath, session: SessionDep, motors: MotorStoreDep, view: FigureViewDep
) -> Response:
    """The motor figures of a stored motor."""
    found = motors.load(session=session, motor_id=motor_id)
    if found is None:
        raise not_found("motor", motor_id)
    row, m = found
    return _motor_set(m, row.name, view)


# ----------------------------------------------------------------------------------------
# Waveform (the explorer's hot path)


def _stored(engine, motors, motor_id: int):
    """A stored motor's row and sim motor, read in a session of its own."""
    with read_session(engine) as session:
        return motors.load(session=session, motor_id=motor_id)


@router.post("/waveform", response_model=FigureSetPublic)
def waveform_figure_set(
    req: WaveformFigureRequest,
    engine: EngineDep,
    motors: MotorStoreDep,
    settings: SettingsDep,
    view: FigureViewDep,
) -> Response:
    """Per-phase current (figs 4.1, 4.2, 4.6), torque output (eq. 2.3) and metrics of a
    method, with other methods overlaid; the same computation as ``POST /waveforms``
    (whose ``tables`` flag has no effect here: the figures carry the tables). The
    explorer's hot path: the database is read only for a stored motor or estimate."""
    if req.motor_id is not None:
        found = _stored(engine, motors, req.motor_id)
        if found is None:
            raise not_found("motor", req.motor_id)
        motor = found[1]
        name = found[0].name
    else:
        try:
            motor = motors.build_cached(spec_dict(req.motor), req.motor.model_dump_json())
        except ValueError as e:
            raise unprocessable(str(e), ("body", "motor")) from None
        name = motor.name
    if motor.n_enc > settings.max_encoder_states:
        raise unprocessable("encoder_states above the server's limit", ("body", "motor"))
    estimate = None
    if req.estimate_id is not None:
        found = _stored(engine, motors, req.estimate_id)
        if found is None:
            raise not_found("motor", req.estimate_id)
        estimate = found[1]
        if estimate.n_enc != motor.n_enc or estimate.P != motor.P:
            raise unprocessable(
                "the estimate must have the motor's pole pairs and encoder states",
                ("body", "estimate_id"),
            )
    wanted = [(req.method, req.star)]
    for o in req.overlay:
        key = (o.lower().rstrip("*"), o.endswith("*"))
        if key not in wanted:
            wanted.append(key)
    out = []
    for method, star in wanted:
        options = {}
        if method == "fdm":
            options = {k: v for k, v in (("L", req.L), ("N", req.N)) if v is not None}
        try:
            w = waveform(
                motor,
                method,
                req.tau_ref,
                star=star,
                cogging=req.cogging,
                estimate=estimate,
                full_scale=req.full_scale,
                **options,
            )
        except ValueError as e:
            raise unprocessable(f"{label(method, star)}: {e}") from None
        except Exception as e:  # a (motor, method) pair sim cannot compute: say so, log it
            log.exception("waveform figure %s on motor %r", method, motor.name)
            raise unprocessable(
                f"method {method!r} cannot be computed for this motor and torque "
                f"({type(e).__name__}: {e})"
            ) from None
        out.append(
            {
                "method": w.method,
                "star": w.star,
                "I_ref": w.I_ref,
                "tau": w.tau,
                "metrics": w.metrics(),
            }
        )
    fs = waveform_figures(out, pole_pairs=motor.P, motor_name=name, validate=False)
    return send(fs, view)


# ----------------------------------------------------------------------------------------
# Studies (chapter 4), computed once per process

_studies: dict[str, FigureSet] = {}
_studies_lock = threading.Lock()


def _study_doc(name: str) -> dict[str, Any]:
    from ripplelab.sim.studies import run_study

    return run_study(name).to_dict(series=True)


StudyName = Literal[tuple(THESIS_REF)]  # type: ignore[valid-type]


@router.get("/studies", response_model=FigureSetPublic)
def studies(view: FigureViewDep, name: StudyName | None = None) -> Response:
    """Tables 4.1–4.3 with the thesis's numbers beside and figs 4.1–4.7 (one study with
    ``name``). The studies are deterministic: computed at the first request, then kept in
    memory."""
    key = name or "*"
    with _studies_lock:
        fs = _studies.get(key)
        if fs is None:
            fs = FigureSet()
            for n in [name] if name else list(THESIS_REF):
                fs.extend(study_figures(_study_doc(n)))
            _studies[key] = fs
    return send(fs, view)


__all__ = ["router"]
