"""Figures of results for the dashboard, under ``/api/v1/figures`` (the router ``router``).

Every response is a FigureSet (``server.figures.FigureSet.to_dict()``)::

    {"figures": [{"key", "title", "thesis", "figure": {"data": [...], "layout": {...}}}],
     "tables":  [{"key", "title", "thesis", "columns": [...], "rows": [[...], ...]}]}

``figure`` is a plotly figure as JSON. Trace arrays are plotly typed arrays
``{"dtype": "f4" | "i4", "bdata": <base64 little-endian>, "shape": "n,m" (2-D only)}``,
which ``Plotly.react`` takes as they are; to read one in JavaScript (a CSV download):
``new Float32Array(Uint8Array.from(atob(bdata), c => c.charCodeAt(0)).buffer)`` (``i4``:
``Int32Array``). Plain lists appear where the data are labels (categories).

Endpoints:

- ``POST /figures/motor`` ``{"motor": <a motor description, as POST /motors takes>}`` —
  back EMF per phase and cogging against electrical and mechanical angle, their spectra
  (figs 7.3, 7.10, 7.12, 7.13, 7.16).
- ``GET /figures/motors/{motor_id}`` — the same for a stored motor.
- ``POST /figures/waveform`` — the body of ``POST /waveforms`` plus ``"overlay": ["SIN",
  "TDM*", ...]``: per-phase current (figs 4.1, 4.2, 4.6), torque output, metrics table.
- ``GET /figures/studies[?name=table-4.2]`` — Tables 4.1–4.3 with the thesis's numbers
  beside, figs 4.1–4.7 (computed once per process).
- ``GET /figures/jobs/{job_id}`` — a succeeded job's figures by kind: ``rig``,
  ``campaign``, ``tolerance``, ``sensitivity``, ``study``, ``calibration``, ``production``.
- ``GET /figures/calibrations/{calibration_id}`` — alpha, beta, epsilon and the cogging
  estimate; the cogging per set-point (figs 7.21, 7.22), the decoupled torque (figs 7.19,
  7.20) and, where epsilon was estimated, H1 and its coherence (figs 7.17, 7.18).
- ``GET /figures/compare?jobs=1,2[,...]&calibrations=3[,...]`` — at least two results
  overlaid, their metrics side by side.

Errors: 404 an unknown motor, job or calibration; 409 a job that has not succeeded (or
whose stored results are incomplete); 422 bad input, with a message naming it.
"""

from __future__ import annotations

import json
import logging
import threading
from typing import Annotated, Any, Literal

from fastapi import APIRouter, HTTPException, Query
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Field, field_validator

from ripplelab.sim.evaluate import waveform
from ripplelab.sim.methods import METHODS

from .. import artifacts, crud
from ..deps import MotorStoreDep, SessionDep, SettingsDep
from ..errors import not_found, unprocessable
from ..figures import FigureSet
from ..figures.calibration import calibration_figures
from ..figures.campaign import campaign_figures, tolerance_figures
from ..figures.compare import compare_figures
from ..figures.explorer import label, waveform_figures
from ..figures.motor import motor_figures
from ..figures.production import production_figures
from ..figures.run import run_figures, run_label
from ..figures.sensitivity import sensitivity_figures
from ..figures.studies import THESIS_REF, study_figures
from ..models import Calibration, JobState
from ..models import Motor as MotorRow
from ..schemas import (
    MotorCreate,
    MotorFromHarmonics,
    MotorFromPreset,
    WaveformRequest,
    spec_dict,
)
from ._responses import IdPath, errors

log = logging.getLogger("ripplelab.figures")

router = APIRouter(prefix="/figures", tags=["figures"], responses=errors(400, 404, 409, 413))

MAX_OVERLAY = 8
MAX_COMPARE = 12
JOB_KINDS = ("rig", "campaign", "tolerance", "sensitivity", "study", "calibration", "production")
REPLAY_PREFIX = "replay_"
"""A campaign's runs kept for the 3D replay (``server.jobs.kinds.campaign``): not figures."""
CALIBRATION_ARRAYS = (
    "gain_order",
    "gain_H_real",
    "gain_H_imag",
    "gain_coherence",
    "gain_kept",
    "gain_powered",
    "tau_meas",
    "z",
    "rest",
    "offset",
)
"""The H1 estimate (figs 7.17, 7.18) and the decoupled torque (figs 7.19, 7.20) a
calibration or campaign job stores: drawn on the Calibration page."""


# ----------------------------------------------------------------------------------------
# Response and request models


class FigurePublic(BaseModel):
    key: str
    title: str
    thesis: str = Field(description="The thesis figure or table the chart corresponds to.")
    figure: dict[str, Any] = Field(description="A plotly figure (data, layout) as JSON.")
    wide: bool = Field(False, description="Drawn across the page's width (3D surfaces).")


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


def _send(fs: FigureSet) -> Response:
    return Response(json.dumps(fs.to_dict(), allow_nan=False), media_type="application/json")


def _conflict(msg: str) -> HTTPException:
    return HTTPException(status_code=409, detail=msg)


# ----------------------------------------------------------------------------------------
# Motor


def _motor_set(m, name: str) -> Response:
    try:
        return _send(motor_figures(m.P, m.K, m.tau_cog, name=name))
    except ValueError as e:
        raise unprocessable(str(e)) from None


@router.post("/motor", response_model=FigureSetPublic)
def motor_description_figures(
    req: MotorFigureRequest, motors: MotorStoreDep, settings: SettingsDep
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
    return _motor_set(m, name or m.name)


@router.get("/motors/{motor_id:int}", response_model=FigureSetPublic)
def stored_motor_figures(motor_id: IdPath, session: SessionDep, motors: MotorStoreDep) -> Response:
    """The motor figures of a stored motor."""
    found = motors.load(session=session, motor_id=motor_id)
    if found is None:
        raise not_found("motor", motor_id)
    row, m = found
    return _motor_set(m, row.name)


# ----------------------------------------------------------------------------------------
# Waveform (the explorer's hot path)


@router.post("/waveform", response_model=FigureSetPublic)
def waveform_figure_set(
    req: WaveformFigureRequest, session: SessionDep, motors: MotorStoreDep, settings: SettingsDep
) -> Response:
    """Per-phase current (figs 4.1, 4.2, 4.6), torque output (eq. 2.3) and metrics of a
    method, with other methods overlaid; the same computation as ``POST /waveforms``
    (whose ``tables`` flag has no effect here: the figures carry the tables)."""
    if req.motor_id is not None:
        found = motors.load(session=session, motor_id=req.motor_id)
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
        found = motors.load(session=session, motor_id=req.estimate_id)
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
    return _send(fs)


# ----------------------------------------------------------------------------------------
# Studies (chapter 4), computed once per process

_studies: dict[str, bytes] = {}
_studies_lock = threading.Lock()


def _study_doc(name: str) -> dict[str, Any]:
    from ripplelab.sim.studies import run_study

    return run_study(name).to_dict(series=True)


StudyName = Literal[tuple(THESIS_REF)]  # type: ignore[valid-type]


@router.get("/studies", response_model=FigureSetPublic)
def studies(name: StudyName | None = None) -> Response:
    """Tables 4.1–4.3 with the thesis's numbers beside and figs 4.1–4.7 (one study with
    ``name``). The studies are deterministic: computed at the first request, then served
    from memory."""
    key = name or "*"
    with _studies_lock:
        body = _studies.get(key)
        if body is None:
            fs = FigureSet()
            for n in [name] if name else list(THESIS_REF):
                fs.extend(study_figures(_study_doc(n)))
            body = json.dumps(fs.to_dict(), allow_nan=False).encode()
            _studies[key] = body
    return Response(body, media_type="application/json")


# ----------------------------------------------------------------------------------------
# Jobs


def _job_files(session, settings, job_id: int) -> tuple[Any, dict[str, Any]]:
    job = crud.get_job(session=session, job_id=job_id)
    if job is None:
        raise not_found("job", job_id)
    if job.state != JobState.succeeded:
        raise _conflict(
            f"job {job_id} is {job.state}: figures are drawn from a succeeded job's results"
        )
    files, _ = crud.list_artifacts(session=session, job_id=job_id, limit=10_000)
    return job, {a.name: a for a in files}


def _load(settings, files: dict[str, Any], job_id: int, names, *, required=()) -> dict:
    out: dict[str, Any] = {}
    for n in names:
        a = files.get(f"{n}.npy")
        if a is None:
            if n in required:
                raise _conflict(f"job {job_id} has no stored array {n!r}")
            continue
        try:
            out[n] = artifacts.load_array(settings.artifacts_dir, a.path)
        except (OSError, ValueError, PermissionError):
            raise _conflict(f"job {job_id}: the stored array {n!r} cannot be read") from None
    return out


def _summary(settings, files: dict[str, Any], job_id: int) -> dict[str, Any]:
    a = files.get("summary.json")
    if a is None:
        raise _conflict(f"job {job_id} has no stored summary")
    try:
        return artifacts.load_json(settings.artifacts_dir, a.path)
    except (OSError, ValueError, PermissionError):
        raise _conflict(f"job {job_id}: the stored summary cannot be read") from None


def _all_arrays(settings, files, job_id, *, skip: tuple[str, ...] = ()) -> dict[str, Any]:
    """Every stored array of a job but those whose names start with one of ``skip``."""
    names = [n[:-4] for n in files if n.endswith(".npy") and not n.startswith(skip)]
    return _load(settings, files, job_id, names)


def _pole_pairs(session, motors, params: dict[str, Any]) -> int:
    """The pole pairs of a job's motor: a stored one (``motor_id``) or its inline
    description (``motor``, default the cdu preset, as the rig kind takes it)."""
    if params.get("motor_id") is not None:
        row = session.get(MotorRow, params["motor_id"])
        if row is not None:
            return int(row.pole_pairs)
    d = params.get("motor") or {"preset": "cdu"}
    try:
        model = MotorFromPreset if "preset" in d else MotorFromHarmonics
        spec = model.model_validate(d)
        m = motors.build_cached(spec_dict(spec), spec.model_dump_json())
    except (ValueError, TypeError) as e:
        raise _conflict(f"the job's motor cannot be rebuilt: {e}") from None
    return int(m.P)


def _job_set(job, files, session, settings, motors) -> FigureSet:
    jid = job.id
    if job.kind == "rig":
        arrays = _load(
            settings,
            files,
            jid,
            ("tau_meas", "tau_true", "i_ref", "i_fb", "i_true", "omega"),
            required=("tau_meas", "tau_true", "i_ref", "i_fb", "i_true"),
        )
        metrics = crud.job_metrics(session=session, job_id=jid)
        P = _pole_pairs(session, motors, job.params)
        return run_figures(
            arrays, metrics, pole_pairs=P, title=f"job {jid}, {run_label(job.params)}"
        )
    if job.kind == "campaign":
        return campaign_figures(
            _summary(settings, files, jid),
            _all_arrays(settings, files, jid, skip=(REPLAY_PREFIX, *CALIBRATION_ARRAYS)),
        )
    if job.kind == "tolerance":
        return tolerance_figures(_summary(settings, files, jid), _all_arrays(settings, files, jid))
    if job.kind == "production":
        return production_figures(_summary(settings, files, jid), _all_arrays(settings, files, jid))
    if job.kind == "sensitivity":
        return sensitivity_figures(
            _summary(settings, files, jid), _all_arrays(settings, files, jid)
        )
    if job.kind == "study":
        doc = dict(_summary(settings, files, jid))
        doc["series"] = {k: v.tolist() for k, v in _all_arrays(settings, files, jid).items()}
        return study_figures(doc)
    if job.kind == "calibration":
        s = _summary(settings, files, jid)
        arrays = _load(
            settings,
            files,
            jid,
            ("tau_cog", "cogging_runs", *CALIBRATION_ARRAYS),
            required=("tau_cog",),
        )
        return calibration_figures(
            {
                "alpha": s.get("alpha"),
                "beta": s.get("beta"),
                "epsilon": s.get("epsilon"),
                "metrics": s,
            },
            arrays,
            pole_pairs=s.get("P"),
            run_labels=_log_run_labels(s.get("runs") or []),
            name=str(job.params.get("name") or f"job {jid}"),
        )
    raise unprocessable(
        f"job {jid} is a {job.kind!r} job, which has no figures; figures exist for "
        + ", ".join(JOB_KINDS),
        ("path", "job_id"),
    )


@router.get("/jobs/{job_id:int}", response_model=FigureSetPublic)
def job_figures(
    job_id: IdPath, session: SessionDep, settings: SettingsDep, motors: MotorStoreDep
) -> Response:
    """The figures of a succeeded job, by its kind (see the module docstring)."""
    job, files = _job_files(session, settings, job_id)
    try:
        fs = _job_set(job, files, session, settings, motors)
    except ValueError as e:  # stored results the builders cannot read
        raise _conflict(f"job {job_id}: {e}") from None
    return _send(fs)


# ----------------------------------------------------------------------------------------
# Calibrations


def _log_run_labels(runs) -> list[str]:
    """An uploaded log's run names (its ``run`` column) as the figures' set-point labels:
    ``run 1``, ``run tdm-3Nm``."""
    return [f"run {r}" for r in runs]


def _calibration_parts(session, settings, c: Calibration) -> dict[str, Any]:
    """The calibration as ``calibration_figures`` takes it, with the arrays it carries."""
    arrays: dict[str, Any] = {}
    cog = crud.get_artifact(session=session, artifact_id=c.cogging_artifact_id or 0)
    if cog is not None:
        try:
            arrays["tau_cog"] = artifacts.load_array(settings.artifacts_dir, cog.path)
        except (OSError, ValueError, PermissionError):
            raise _conflict(f"calibration {c.id}: its cogging estimate cannot be read") from None
    if "tau_cog" not in arrays:
        raise _conflict(f"calibration {c.id} has no stored cogging estimate")
    metrics = dict(c.metrics or {})
    labels: list[str] = []
    pole_pairs = metrics.get("P")
    if c.job_id is not None:
        files, _ = crud.list_artifacts(session=session, job_id=c.job_id, limit=10_000)
        byname = {a.name: a for a in files}
        extra = _load(
            settings,
            byname,
            c.job_id,
            ("cogging_runs", "speeds_hz", "torques") + CALIBRATION_ARRAYS,
        )
        arrays.update({k: v for k, v in extra.items() if k not in ("speeds_hz", "torques")})
        if "speeds_hz" in extra and "torques" in extra:  # a campaign's set-points
            labels = [f"{t:g} Nm, {f:g} Hz" for f in extra["speeds_hz"] for t in extra["torques"]]
        elif isinstance(metrics.get("runs"), list):  # an uploaded log's runs
            labels = _log_run_labels(metrics["runs"])
        if c.source == "campaign" and "summary.json" in byname:
            try:
                s = artifacts.load_json(settings.artifacts_dir, byname["summary.json"].path)
            except (OSError, ValueError, PermissionError):
                s = {}
            metrics.update(s.get("decoupling") or {})
            metrics.update({f"gain_{k}": v for k, v in (s.get("gain") or {}).items()})
            pole_pairs = pole_pairs or s.get("P")
    return {
        "calibration": {"alpha": c.alpha, "beta": c.beta, "epsilon": c.epsilon, "metrics": metrics},
        "arrays": arrays,
        "labels": labels,
        "pole_pairs": pole_pairs if isinstance(pole_pairs, int) else None,
    }


@router.get("/calibrations/{calibration_id:int}", response_model=FigureSetPublic)
def calibration_figure_set(
    calibration_id: IdPath, session: SessionDep, settings: SettingsDep
) -> Response:
    """alpha, beta, epsilon and the cogging estimate of a calibration, with what its job
    stored: the cogging of every set-point (figs 7.21, 7.22), the decoupled torque (figs
    7.19, 7.20), H1 and its coherence (figs 7.17, 7.18)."""
    c = session.get(Calibration, calibration_id)
    if c is None:
        raise not_found("calibration", calibration_id)
    p = _calibration_parts(session, settings, c)
    try:
        fs = calibration_figures(
            p["calibration"],
            p["arrays"],
            pole_pairs=p["pole_pairs"],
            run_labels=p["labels"],
            name=c.name,
        )
    except ValueError as e:
        raise _conflict(f"calibration {calibration_id}: {e}") from None
    return _send(fs)


# ----------------------------------------------------------------------------------------
# Compare

IdList = Annotated[
    str | None,
    Query(
        max_length=400,
        pattern=r"^\s*\d{1,19}\s*(,\s*\d{1,19}\s*)*$",
        description="Comma-separated ids, e.g. 1,2,3.",
    ),
]


def _ids(text: str | None, what: str) -> list[int]:
    if not text:
        return []
    ids = [int(t) for t in text.split(",")]
    for i in ids:
        if not 1 <= i <= 2**63 - 1:
            raise unprocessable(f"{what}: {i} is not an id", ("query", what))
    return list(dict.fromkeys(ids))


@router.get("/compare", response_model=FigureSetPublic)
def compare(
    session: SessionDep,
    settings: SettingsDep,
    jobs: IdList = None,
    calibrations: IdList = None,
) -> Response:
    """Two or more succeeded jobs and/or calibrations overlaid (rig runs' torque and
    current, campaigns' fig. 7.23 means, cogging estimates), their metrics side by side."""
    job_ids, cal_ids = _ids(jobs, "jobs"), _ids(calibrations, "calibrations")
    if len(job_ids) + len(cal_ids) < 2:
        raise unprocessable(
            "compare needs at least two results: give jobs=1,2 and/or calibrations=3,4",
            ("query", "jobs"),
        )
    if len(job_ids) + len(cal_ids) > MAX_COMPARE:
        raise unprocessable(f"compare takes at most {MAX_COMPARE} results", ("query", "jobs"))
    items = []
    for jid in job_ids:
        job, files = _job_files(session, settings, jid)
        item: dict[str, Any] = {
            "label": f"job {jid} ({job.kind})",
            "kind": job.kind,
            "metrics": crud.job_metrics(session=session, job_id=jid),
            "arrays": {},
        }
        if job.kind == "rig":
            item["label"] = f"job {jid} ({run_label(job.params)})"
            item["arrays"] = _load(settings, files, jid, ("tau_meas", "tau_true", "i_ref"))
        elif job.kind in ("campaign", "calibration"):
            item["arrays"] = _load(settings, files, jid, ("tau_cog",))
            if job.kind == "campaign":
                item["summary"] = _summary(settings, files, jid)
                item["alpha"] = item["summary"].get("alpha")
                item["beta"] = item["summary"].get("beta")
                item["epsilon"] = item["summary"].get("epsilon")
        items.append(item)
    for cid in cal_ids:
        c = session.get(Calibration, cid)
        if c is None:
            raise not_found("calibration", cid)
        p = _calibration_parts(session, settings, c)
        items.append(
            {
                "label": f"calibration {cid} ({c.name})",
                "kind": "calibration",
                "metrics": {
                    k: v
                    for k, v in p["calibration"]["metrics"].items()
                    if isinstance(v, int | float) and not isinstance(v, bool)
                },
                "arrays": {"tau_cog": p["arrays"]["tau_cog"]},
                "alpha": list(c.alpha),
                "beta": list(c.beta),
                "epsilon": c.epsilon,
            }
        )
    try:
        fs = compare_figures(items)
    except ValueError as e:
        raise unprocessable(str(e), ("query",)) from None
    return _send(fs)


__all__ = ["router"]
