from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, HTTPException, Query
from fastapi.responses import FileResponse

from .. import artifacts, crud
from ..deps import SessionDep, SettingsDep
from ..errors import not_found
from ..models import Artifact, ArtifactPublic, ArtifactsPublic, artifact_public
from ..schemas import ArrayJson
from ._responses import IdPath, IdQuery, errors

router = APIRouter(prefix="/artifacts", tags=["artifacts"], responses=errors(400, 404, 413))

_FILE_TYPES = {
    "application/x-npy": {},
    "application/json": {},
    "text/csv": {},
    "text/plain": {},
    "application/octet-stream": {},
}


def _get(session, artifact_id: int) -> Artifact:
    a = crud.get_artifact(session=session, artifact_id=artifact_id)
    if a is None:
        raise not_found("artifact", artifact_id)
    return a


@router.get("", response_model=ArtifactsPublic)
def list_artifacts(
    session: SessionDep,
    job_id: IdQuery = None,
    motor_id: IdQuery = None,
    calibration_id: IdQuery = None,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
) -> ArtifactsPublic:
    rows, count = crud.list_artifacts(
        session=session,
        job_id=job_id,
        motor_id=motor_id,
        calibration_id=calibration_id,
        offset=offset,
        limit=limit,
    )
    return ArtifactsPublic(data=[artifact_public(a) for a in rows], count=count)


@router.get(
    "/{artifact_id:int}",
    response_class=FileResponse,
    responses={200: {"content": _FILE_TYPES, "description": "The file"}} | errors(409),
)
def download_artifact(artifact_id: IdPath, session: SessionDep, settings: SettingsDep):
    """The file of an artifact, by id only (never by a client-given path).

    A file that is missing or not of its recorded size is a 409 naming the artifact; one
    up to 64 MiB is also checked against its sha256 before it is sent, a larger one only
    by the client (``X-Checksum-SHA256``)."""
    a = _get(session, artifact_id)
    whole = artifacts.within_hash_bound(a)  # larger: the client checks X-Checksum-SHA256
    path = artifacts.verified_path(settings.artifacts_dir, a, whole=whole)
    return FileResponse(
        path,
        media_type=a.media_type,
        filename=a.name,
        headers={"ETag": f'"{a.sha256}"', "X-Checksum-SHA256": a.sha256},
    )


@router.get("/{artifact_id:int}/info", response_model=ArtifactPublic)
def artifact_info(artifact_id: IdPath, session: SessionDep) -> ArtifactPublic:
    return artifact_public(_get(session, artifact_id))


@router.get("/{artifact_id:int}/json", response_model=ArrayJson, responses=errors(400, 409))
def artifact_json(artifact_id: IdPath, session: SessionDep, settings: SettingsDep) -> ArrayJson:
    """An ``.npy`` artifact as JSON (for the dashboard's plots); a file that is missing or
    does not match its size and sha256 is a 409 naming the artifact."""
    a = _get(session, artifact_id)
    if a.media_type != "application/x-npy":
        raise HTTPException(status_code=400, detail=f"artifact {artifact_id} is not an array")
    try:
        x = artifacts.verified_array(settings.artifacts_dir, a)
    except ValueError:  # verified, yet not an array numpy reads
        raise HTTPException(
            status_code=409, detail=f"artifact {artifact_id} ({a.name}) is not a readable array"
        ) from None
    return ArrayJson.model_construct(
        artifact_id=artifact_id,
        dtype=x.dtype.str,
        shape=list(x.shape),
        data=artifacts.jsonable(x),
    )
