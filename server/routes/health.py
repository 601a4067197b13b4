from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse

from ..db import journal_mode
from ..deps import EngineDep, ManagerDep, SettingsDep
from ..jobs.kinds import KINDS
from ..outage import probe, retry_after, unavailable
from ..schemas import HealthPublic, HealthUnavailable, ViewerStatus

router = APIRouter(prefix="/health", tags=["health"])

MONITOR_STOPPED = "the job monitor has stopped: restart the server (its jobs then run again)"


@router.get(
    "",
    response_model=HealthPublic,
    responses={
        503: {
            "model": HealthUnavailable,
            "description": "The database does not answer (with Retry-After), or the job "
            "monitor stopped",
        }
    },
)
def health(
    request: Request, settings: SettingsDep, engine: EngineDep, manager: ManagerDep
) -> HealthPublic | JSONResponse:
    """Liveness and configuration summary (the container health check calls it).

    The database is checked with a cheap statement and a deadline of two seconds
    (:func:`server.outage.probe`): when it does not answer, or the job monitor that
    writes the jobs' rows has stopped, the answer is a 503 whose ``detail`` says which.
    """
    from .. import __version__

    problem = probe(engine)
    journal = None
    if problem is None:
        try:
            journal = journal_mode(engine)
        except Exception as e:
            problem = unavailable(e) or f"{type(e).__name__}: {e}"
    database_ok = problem is None
    if database_ok and not manager.monitoring():
        problem = MONITOR_STOPPED
    body = HealthPublic(
        status="ok" if problem is None else "unavailable",
        version=__version__,
        database=engine.dialect.name if database_ok else "unavailable",
        journal_mode=journal,
        executor="dask" if settings.dask_scheduler or settings.dask_local else settings.executor,
        workers=settings.workers,
        active_jobs=len(manager.active_ids()),
        kinds=sorted(KINDS),
        viewer=ViewerStatus(**request.app.state.viewer.status()),
    )
    if problem is None:
        return body
    content = HealthUnavailable(**body.model_dump(), detail=problem).model_dump(mode="json")
    headers = {} if database_ok else {"Retry-After": str(retry_after(problem))}
    return JSONResponse(status_code=503, content=content, headers=headers)
