from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, HTTPException, Query
from sqlmodel import col, select

from .. import artifacts, crud
from ..deps import SessionDep, SettingsDep
from ..errors import not_found
from ..models import (
    ComparisonPublic,
    Job,
    JobPublic,
    MetricPublic,
    MetricsPublic,
    ResultPublic,
    artifact_public,
)
from ._responses import IdItem, IdPath, errors
from .jobs import check_kind

router = APIRouter(prefix="/results", tags=["results"], responses=errors(400, 404, 413))


@router.get("", response_model=MetricsPublic)
def list_results(
    session: SessionDep,
    job_id: Annotated[list[IdItem] | None, Query(max_length=1000)] = None,
    kind: Annotated[str | None, Query(max_length=40)] = None,
    key: Annotated[str | None, Query(max_length=200)] = None,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
    limit: Annotated[int, Query(ge=1, le=10_000)] = 1000,
) -> MetricsPublic:
    """Scalar metrics in rows (job, kind, key, value), for comparison tables."""
    check_kind(kind)
    rows, count = crud.list_metrics(
        session=session, job_id=job_id, kind=kind, key=key, offset=offset, limit=limit
    )
    return MetricsPublic(
        data=[MetricPublic(job_id=m.job_id, kind=k, key=m.key, value=m.value) for m, k in rows],
        count=count,
    )


@router.get("/compare", response_model=ComparisonPublic)
def compare(
    session: SessionDep,
    job_id: Annotated[list[IdItem], Query(min_length=1, max_length=100)],
    key: Annotated[list[str] | None, Query(max_length=200)] = None,
) -> ComparisonPublic:
    """Metrics of several jobs side by side: a row per job (with its kind, also for a job
    without metrics, a failed one), a column per metric key; 404 naming the jobs that do
    not exist."""
    ids = list(dict.fromkeys(job_id))
    kinds = dict(session.exec(select(Job.id, Job.kind).where(col(Job.id).in_(ids))).all())
    missing = [j for j in ids if j not in kinds]
    if missing:
        names = ", ".join(map(str, missing))
        raise HTTPException(
            status_code=404, detail=f"job{'s' if len(missing) > 1 else ''} {names} not found"
        )
    rows, _ = crud.list_metrics(session=session, job_id=ids, limit=100_000)
    keys = list(dict.fromkeys(m.key for m, _ in rows))
    if key:
        keys = [k for k in keys if k in set(key)]
    table: dict[int, dict] = {j: {"job_id": j, "kind": kinds[j]} for j in ids}
    for m, _kind in rows:
        r = table[m.job_id]
        if m.key in keys:
            r[m.key] = m.value
    return ComparisonPublic(columns=["job_id", "kind", *keys], rows=list(table.values()))


@router.get("/{job_id:int}", response_model=ResultPublic)
def job_result(job_id: IdPath, session: SessionDep, settings: SettingsDep) -> ResultPublic:
    """One job's metrics, artifacts and summary document."""
    job = crud.get_job(session=session, job_id=job_id)
    if job is None:
        raise not_found("job", job_id)
    files, _ = crud.list_artifacts(session=session, job_id=job_id, limit=10_000)
    summary = None
    for a in files:
        if a.name == "summary.json":
            try:  # a damaged or missing file: DamagedArtifact, a 409 naming it
                summary = artifacts.verified_json(settings.artifacts_dir, a)
            except (OSError, ValueError):
                summary = None
    return ResultPublic(
        job=JobPublic.model_validate(job),
        metrics=crud.job_metrics(session=session, job_id=job_id),
        artifacts=[artifact_public(a) for a in files],
        summary=summary,
    )
