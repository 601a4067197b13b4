from __future__ import annotations

import asyncio
import json
import zlib
from typing import Annotated, Literal

import pydantic_core
from fastapi import APIRouter, Header, HTTPException, Query, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.exceptions import RequestValidationError
from fastapi.responses import StreamingResponse
from pydantic import ValidationError
from sqlmodel import select

from .. import artifacts, crud
from ..db import read_session
from ..deps import (
    EngineDep,
    ManagerDep,
    MotorStoreDep,
    Mutating,
    SessionDep,
    SettingsDep,
    WriteSessionDep,
)
from ..errors import from_validation_error, not_found, unprocessable
from ..jobs.base import JobKind
from ..jobs.kinds import KINDS, get_kind
from ..jobs.kinds.common import MethodRefusal, inline_motor
from ..models import FINAL_STATES, Artifact, Job, JobCreate, JobPublic, JobsPublic, JobState
from ..pagecache import PageCache
from ..schemas import KindPublic, KindsPublic
from ._responses import IdPath, Message, errors

router = APIRouter(prefix="/jobs", tags=["jobs"], responses=errors(400, 404, 413))

INSUFFICIENT_STORAGE = {
    507: {
        "model": Message,
        "description": "The data directory has less free space than the job needs",
    }
}


def disk_need(kind: JobKind, params: dict, inputs: dict[str, int]) -> int:
    """The most bytes a job of ``kind`` with ``params`` writes (``JobKind.disk_bytes``)."""
    need = kind.disk_bytes
    return int(need(params, inputs) if callable(need) else need)


def refuse_when_full(
    settings, kind: JobKind, params: dict, inputs: dict[str, int], *, upload: int = 0
) -> None:
    """A 507 naming the free and the needed space when the data directory has less free
    space than the kind's estimate for ``params`` (and the ``upload`` stored before)."""
    need = disk_need(kind, params, inputs) + upload
    free = artifacts.free_bytes(settings.artifacts_dir)
    if free < need:
        basis = f"the {kind.name} kind's estimate for these parameters"
        basis += ", and the upload" if upload else ""
        raise HTTPException(status_code=507, detail=artifacts.disk_full_message(free, need, basis))


@router.get("/kinds", response_model=KindsPublic)
def list_kinds() -> KindsPublic:
    """The registered job kinds and the JSON schema of their parameters."""
    return KindsPublic(
        data=[
            KindPublic(
                name=k.name,
                title=k.title,
                description=k.description,
                params_schema=k.params.model_json_schema(),
                page=k.page.name if k.page else None,
                figures=k.figures is not None,
            )
            for k in sorted(KINDS.values(), key=lambda k: k.name)
        ]
    )


@router.post(
    "",
    response_model=JobPublic,
    status_code=201,
    dependencies=Mutating,
    responses={200: {"model": JobPublic, "description": "Known idempotency key"}}
    | errors(401, 409)
    | INSUFFICIENT_STORAGE,
)
def submit_job(
    job_in: JobCreate,
    response: Response,
    session: WriteSessionDep,
    manager: ManagerDep,
    motors: MotorStoreDep,
    settings: SettingsDep,
    idempotency_key: Annotated[
        str | None, Header(alias="Idempotency-Key", min_length=1, max_length=200)
    ] = None,
) -> JobPublic:
    """Queue a job. With an idempotency key (body or header) a resubmission returns the
    first job (200) instead of creating another. A job is refused (507) when the data
    directory has less free space than its kind needs with these parameters; a stored
    motor whose tables are damaged is a 409 naming the artifact."""
    try:
        kind = get_kind(job_in.kind)
    except ValueError as e:
        raise unprocessable(str(e), ("body", "kind")) from None
    try:
        params = kind.params.model_validate(job_in.params).model_dump(mode="json")
    except ValidationError as e:
        raise from_validation_error(e, ("body", "params")) from None
    inputs = _job_inputs(kind, params, session, motors)
    session.rollback()  # end the read: create_job takes the write lock first
    if job_in.idempotency_key and idempotency_key and job_in.idempotency_key != idempotency_key:
        raise unprocessable(
            "the Idempotency-Key header and the body's idempotency_key differ; give one, "
            "or the same in both",
            ("body", "idempotency_key"),
        )
    key = job_in.idempotency_key or idempotency_key
    if not (key and session.exec(select(Job.id).where(Job.idempotency_key == key)).first()):
        refuse_when_full(settings, kind, params, inputs)  # a resubmission gets its job
    session.rollback()
    try:
        job, created = crud.create_job(
            session=session, kind=kind.name, params=params, seed=job_in.seed, idempotency_key=key
        )
    except crud.Conflict as e:
        raise HTTPException(status_code=409, detail=str(e)) from None
    if created:
        manager.submit(job.id)
    else:
        response.status_code = 200
    return JobPublic.model_validate(job)


def _job_inputs(kind, params: dict, session, motors) -> dict[str, int]:
    """What the disk estimate needs to know of a job's inputs (its motor's encoder states,
    its input files' sizes), checking them: a stored motor that does not exist, cannot
    be read or cannot run the job is a 422 (a damaged one the 409 naming the artifact),
    an input file that does not exist a 422. The session is rolled back on a refusal."""
    inputs: dict[str, int] = {}
    for name in kind.motor_params:  # a stored motor, named by id
        if params.get(name) is None:
            continue
        try:
            found = motors.load(session=session, motor_id=params[name])
        except artifacts.DamagedArtifact:
            session.rollback()
            raise
        except (AttributeError, OSError, ValueError):  # a row whose tables are gone
            session.rollback()
            raise unprocessable(
                f"the tables of motor {params[name]} cannot be read", ("body", "params", name)
            ) from None
        problem, where = None, ("body", "params", name)
        if found is None:
            problem = f"motor {params[name]} does not exist"
        elif kind.motor_check is not None:
            try:
                kind.motor_check(params, name, found[1])
            except MethodRefusal as e:  # the parameters with this motor, as an inline one
                problem, where = str(e), ("body", "params")
            except ValueError as e:
                problem = str(e)
        if problem:
            session.rollback()
            raise unprocessable(problem, where)
        inputs["n_enc"] = found[1].n_enc
    if "n_enc" not in inputs and isinstance(params.get("motor"), dict):  # validated: it builds
        inputs["n_enc"] = inline_motor(params["motor"]).n_enc
    for name in kind.file_params:  # input files are artifacts, named by id only
        art = session.get(Artifact, params[name])
        if art is None:
            session.rollback()
            raise unprocessable(f"artifact {params[name]} does not exist", ("body", "params", name))
        inputs[name] = int(art.size_bytes or 0)
    return inputs


def check_kind(kind: str | None, loc: tuple[str, ...] = ("query", "kind")) -> None:
    """A 422 in the shape of an enum query's (``state``) unless ``kind`` is ``None`` or a
    registered kind."""
    if kind is None or kind in KINDS:
        return
    names = [f"'{k}'" for k in sorted(KINDS)]
    expected = ", ".join(names[:-1]) + f" or {names[-1]}" if len(names) > 1 else names[0]
    raise RequestValidationError(
        [{"type": "enum", "loc": loc, "msg": f"Input should be {expected}", "input": kind}]
    )


def _jobs_page(engine, state, kind, offset, limit, newest_first) -> bytes:
    with read_session(engine) as session:
        rows, count = crud.list_jobs(
            session=session,
            state=state,
            kind=kind,
            offset=offset,
            limit=limit,
            newest_first=newest_first,
        )
    # the rows are the table's own columns: serialise them as they are (JobsPublic shape)
    return pydantic_core.to_json({"data": rows, "count": count})


@router.get(
    "",
    response_model=JobsPublic,
    responses={304: {"description": "Not modified since the ETag in If-None-Match"}},
)
async def list_jobs(
    request: Request,
    state: Annotated[list[JobState] | None, Query(max_length=5)] = None,
    kind: Annotated[str | None, Query(max_length=40)] = None,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
    order: Literal["newest", "oldest"] = "newest",
    if_none_match: Annotated[str | None, Header(max_length=200)] = None,
) -> Response:
    """Jobs, newest first, filtered by state(s) and kind, with the total count.

    The server counts the changes of job rows (its own, and on PostgreSQL those other
    servers on the database announce), so a page is served from memory until the next
    change, with an ``ETag``; a poller that sends it back in ``If-None-Match`` gets
    ``304 Not Modified`` while nothing changed.
    """
    check_kind(kind)
    manager = request.app.state.manager
    cache: PageCache = request.app.state.job_pages
    version = manager.version  # read before the query: a page is never newer-labelled
    key = (tuple(sorted(set(state or ()))), kind, offset, limit, order)
    etag = f'W/"{manager.boot_id}-{version}-{zlib.crc32(repr(key).encode()):08x}"'
    if if_none_match == etag:
        return Response(status_code=304, headers={"ETag": etag})
    engine = request.app.state.engine
    body = await cache.get(
        version,
        key,
        lambda: run_in_threadpool(
            _jobs_page, engine, list(key[0]), kind, offset, limit, order == "newest"
        ),
    )
    return Response(body, media_type="application/json", headers={"ETag": etag})


@router.get("/{job_id:int}", response_model=JobPublic)
def get_job(job_id: IdPath, session: SessionDep) -> JobPublic:
    job = crud.get_job(session=session, job_id=job_id)
    if job is None:
        raise not_found("job", job_id)
    return JobPublic.model_validate(job)


@router.post(
    "/{job_id:int}/cancel",
    response_model=JobPublic,
    status_code=202,
    dependencies=Mutating,
    responses=errors(401, 409),
)
def cancel_job(job_id: IdPath, engine: EngineDep, manager: ManagerDep) -> JobPublic:
    """Ask a queued or running job to stop (kinds check between progress reports)."""
    with read_session(engine) as session:
        job = crud.get_job(session=session, job_id=job_id)
        if job is None:
            raise not_found("job", job_id)
    if not manager.cancel(job_id):
        raise HTTPException(status_code=409, detail=f"job {job_id} has already finished")
    with read_session(engine) as session:
        return JobPublic.model_validate(crud.get_job(session=session, job_id=job_id))


def _snapshot(engine, job_id: int) -> JobPublic | None:
    with read_session(engine) as session:
        job = crud.get_job(session=session, job_id=job_id)
        return None if job is None else JobPublic.model_validate(job)


_ALWAYS = ("state", "progress", "message")
"""Fields every event after the first carries, changed or not."""
KEEP_ALIVE_S = 15.0
"""A comment line this often keeps idle connections (and proxies) open."""


def _delta(job: dict, fields: dict) -> dict | None:
    """Apply a change to the stream's copy of the job; the event to send, or None when
    nothing a client sees changed (``updated_at`` alone)."""
    changed = {k for k, v in fields.items() if k in job and job[k] != v and k != "updated_at"}
    job.update({k: v for k, v in fields.items() if k in job})
    if not changed:
        return None
    return {"id": job["id"], **{k: job[k] for k in (*_ALWAYS, *sorted(changed - set(_ALWAYS)))}}


@router.get(
    "/{job_id:int}/events",
    response_class=StreamingResponse,
    responses={200: {"content": {"text/event-stream": {}}, "description": "Progress events"}},
)
async def job_events(job_id: IdPath, request: Request, engine: EngineDep) -> StreamingResponse:
    """Server-sent events: a ``progress`` event with the whole job first, then one with
    ``id``, ``state``, ``progress``, ``message`` and whatever else changed at every change,
    then ``end`` when it is finished.

    The stream reads the job once; the changes come from the job manager (its own writes,
    and on PostgreSQL those other servers announce), shared by every stream."""
    manager = request.app.state.manager
    sub = manager.events.subscribe(job_id)
    changes = sub.__enter__()  # before the snapshot: no change is missed
    try:
        version = manager.version  # changes up to this one are in the snapshot
        first = await run_in_threadpool(_snapshot, engine, job_id)
    except BaseException:
        sub.__exit__(None, None, None)
        raise
    if first is None:
        sub.__exit__(None, None, None)
        raise not_found("job", job_id)

    async def stream():
        try:
            job = first.model_dump()
            yield f"event: progress\ndata: {first.model_dump_json()}\n\n"
            while job["state"] not in FINAL_STATES:
                try:
                    v, fields = await asyncio.wait_for(changes.get(), KEEP_ALIVE_S)
                except TimeoutError:
                    if await request.is_disconnected():
                        return
                    yield ": keep-alive\n\n"
                    continue
                if v <= version:
                    continue  # already in the snapshot
                event = _delta(job, fields)
                if event is not None:
                    data = pydantic_core.to_json(event).decode()
                    yield f"event: progress\ndata: {data}\n\n"
            yield f"event: end\ndata: {json.dumps({'state': job['state']})}\n\n"
        finally:
            sub.__exit__(None, None, None)

    return StreamingResponse(
        stream(), media_type="text/event-stream", headers={"Cache-Control": "no-cache"}
    )
