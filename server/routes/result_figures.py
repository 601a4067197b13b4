"""Figures of stored results under ``/api/v1/figures``: a succeeded job's (drawn by its
kind's ``figures`` function, as the registry declares), a calibration's, and two or more
results overlaid (``/figures/compare``). The response format is
:mod:`ripplelab.server.routes.figures`'s."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query, Request
from fastapi.responses import Response

from ripplelab.figures.calibration import (
    CALIBRATION_ARRAYS,
    calibration_compare_item,
    calibration_figures,
    log_run_labels,
)
from ripplelab.figures.compare import compare_figures

from .. import artifacts, crud
from ..deps import MotorStoreDep, SessionDep, SettingsDep
from ..errors import not_found, unprocessable
from ..jobs.kinds import KINDS
from ..models import Calibration, Job, JobState
from ..stored import StoredJobFiles, StoredResultError
from ._responses import IdPath, errors
from .figure_view import FigureViewDep, encode, json_body, send
from .figures import FigureSetPublic, conflict

router = APIRouter(prefix="/figures", tags=["figures"], responses=errors(400, 404, 409, 413))

MAX_COMPARE = 12


def _stored_job(session, settings, motors, job_id: int) -> StoredJobFiles:
    """A succeeded job's stored results; 404 an unknown job, 409 one not succeeded."""
    job = crud.get_job(session=session, job_id=job_id)
    if job is None:
        raise not_found("job", job_id)
    if job.state != JobState.succeeded:
        raise conflict(
            f"job {job_id} is {job.state}: figures are drawn from a succeeded job's results"
        )
    files, _ = crud.list_artifacts(session=session, job_id=job_id, limit=10_000)
    byname = {a.name: a for a in files}
    return StoredJobFiles(job, byname, session=session, settings=settings, motors=motors)


def _drawable() -> list[str]:
    return [k.name for k in KINDS.values() if k.figures is not None]


@router.get("/jobs/{job_id:int}", response_model=FigureSetPublic)
def job_figures(
    job_id: IdPath,
    request: Request,
    session: SessionDep,
    settings: SettingsDep,
    motors: MotorStoreDep,
    view: FigureViewDep,
) -> Response:
    """The figures of a succeeded job, drawn by its kind (``GET /jobs/kinds`` says which
    kinds have figures); kept built while its files stay unchanged (``server.figurecache``)."""
    stored = _stored_job(session, settings, motors, job_id)
    kind = KINDS.get(stored.job.kind)
    draw = kind.resolve("figures") if kind is not None else None
    if draw is None:
        raise unprocessable(
            f"job {job_id} is a {stored.job.kind!r} job, which has no figures; figures "
            "exist for " + ", ".join(_drawable()),
            ("path", "job_id"),
        )

    def build():
        try:
            return draw(stored)
        except StoredResultError as e:
            raise conflict(str(e)) from None
        except ValueError as e:  # stored results the builders cannot read
            raise conflict(f"job {job_id}: {e}") from None

    cache = request.app.state.figure_sets
    return json_body(cache.body(("job", job_id), stored.files.values(), build, view, encode))


# ----------------------------------------------------------------------------------------
# Calibrations


def _cogging_row(session, c: Calibration) -> Any:
    cog = crud.get_artifact(session=session, artifact_id=c.cogging_artifact_id or 0)
    if cog is None:
        raise conflict(f"calibration {c.id} has no stored cogging estimate")
    return cog


def _job_files(session, c: Calibration) -> dict[str, Any]:
    """The artifact rows of the calibration's job by file name (none without a job)."""
    if c.job_id is None:
        return {}
    files, _ = crud.list_artifacts(session=session, job_id=c.job_id, limit=10_000)
    return {a.name: a for a in files}


def _cogging_estimate(session, settings, c: Calibration) -> Any:
    cog = _cogging_row(session, c)
    try:
        return artifacts.verified_array(settings.artifacts_dir, cog)  # DamagedArtifact: 409
    except (OSError, ValueError):
        raise conflict(f"calibration {c.id}: its cogging estimate cannot be read") from None


def _job_parts(
    session, settings, motors, c: Calibration, metrics: dict, files: dict[str, Any] | None = None
) -> tuple[dict, list, Any]:
    """What the calibration's job stored beside it: arrays, set-point labels and the pole
    pairs of its summary; the decoupling and gain metrics of a job that computed them
    (added to ``metrics``). ``files``: the job's artifact rows (read when not given)."""
    job = session.get(Job, c.job_id)
    if files is None:
        files = _job_files(session, c)
    stored = StoredJobFiles(job, files, session=session, settings=settings, motors=motors)
    try:
        extra = stored.arrays(("cogging_runs", "speeds_hz", "torques") + CALIBRATION_ARRAYS)
    except StoredResultError as e:
        raise conflict(str(e)) from None
    arrays = {k: v for k, v in extra.items() if k not in ("speeds_hz", "torques")}
    labels: list[str] = []
    pole_pairs = None
    if "speeds_hz" in extra and "torques" in extra:  # a job's grid of set-points
        labels = [f"{t:g} Nm, {f:g} Hz" for f in extra["speeds_hz"] for t in extra["torques"]]
    elif isinstance(metrics.get("runs"), list):  # an uploaded log's runs
        labels = log_run_labels(metrics["runs"])
    if c.source != "upload" and "summary.json" in stored.files:
        try:
            s = stored.summary()
        except StoredResultError:
            s = {}
        metrics.update(s.get("decoupling") or {})
        metrics.update({f"gain_{k}": v for k, v in (s.get("gain") or {}).items()})
        pole_pairs = s.get("P")
    return arrays, labels, pole_pairs


def _calibration_parts(
    session, settings, motors, c: Calibration, files: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The calibration as ``calibration_figures`` takes it, with the arrays it carries
    (``files``: its job's artifact rows, read when not given)."""
    arrays: dict[str, Any] = {"tau_cog": _cogging_estimate(session, settings, c)}
    metrics = dict(c.metrics or {})
    labels: list[str] = []
    pole_pairs = metrics.get("P")
    if c.job_id is not None:
        extra, labels, job_P = _job_parts(session, settings, motors, c, metrics, files)
        arrays.update(extra)
        pole_pairs = pole_pairs or job_P
    return {
        "calibration": {"alpha": c.alpha, "beta": c.beta, "epsilon": c.epsilon, "metrics": metrics},
        "arrays": arrays,
        "labels": labels,
        "pole_pairs": pole_pairs if isinstance(pole_pairs, int) else None,
    }


@router.get("/calibrations/{calibration_id:int}", response_model=FigureSetPublic)
def calibration_figure_set(
    calibration_id: IdPath,
    request: Request,
    session: SessionDep,
    settings: SettingsDep,
    motors: MotorStoreDep,
    view: FigureViewDep,
) -> Response:
    """alpha, beta, epsilon and the cogging estimate of a calibration, with what its job
    stored: the cogging of every set-point (figs 7.21, 7.22), the decoupled torque (figs
    7.19, 7.20), H1 and its coherence (figs 7.17, 7.18). Kept built while its files stay
    unchanged (``server.figurecache``)."""
    c = session.get(Calibration, calibration_id)
    if c is None:
        raise not_found("calibration", calibration_id)
    files = _job_files(session, c)

    def build():
        p = _calibration_parts(session, settings, motors, c, files)
        try:
            return calibration_figures(
                p["calibration"],
                p["arrays"],
                pole_pairs=p["pole_pairs"],
                run_labels=p["labels"],
                name=c.name,
            )
        except ValueError as e:
            raise conflict(f"calibration {calibration_id}: {e}") from None

    read = [_cogging_row(session, c), *files.values()]
    cache = request.app.state.figure_sets
    return json_body(cache.body(("calibration", calibration_id), read, build, view, encode))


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


def _job_item(stored: StoredJobFiles) -> dict[str, Any]:
    """A job in the Compare view: what its kind's ``compare`` gives, or else its label,
    kind and metrics (:mod:`ripplelab.figures.compare`'s item)."""
    kind = KINDS.get(stored.job.kind)
    item = kind.resolve("compare") if kind is not None else None
    if item is None:
        return {
            "label": f"job {stored.id} ({stored.job.kind})",
            "kind": stored.job.kind,
            "metrics": stored.metrics(),
        }
    try:
        return item(stored)
    except StoredResultError as e:
        raise conflict(str(e)) from None


def _calibration_item(session, settings, motors, cid: int) -> dict[str, Any]:
    """A stored calibration in the Compare view."""
    c = session.get(Calibration, cid)
    if c is None:
        raise not_found("calibration", cid)
    p = _calibration_parts(session, settings, motors, c)
    label = f"calibration {cid} ({c.name})"
    return calibration_compare_item(label, p["calibration"], p["arrays"]["tau_cog"])


@router.get("/compare", response_model=FigureSetPublic)
def compare(
    session: SessionDep,
    settings: SettingsDep,
    motors: MotorStoreDep,
    view: FigureViewDep,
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
    items = [_job_item(_stored_job(session, settings, motors, j)) for j in job_ids]
    items += [_calibration_item(session, settings, motors, c) for c in cal_ids]
    try:
        fs = compare_figures(items)
    except ValueError as e:
        raise unprocessable(str(e), ("query",)) from None
    return send(fs, view)


__all__ = ["router"]
