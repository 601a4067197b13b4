from __future__ import annotations

from fastapi import APIRouter, Request

from ..db import journal_mode
from ..deps import EngineDep, ManagerDep, SettingsDep
from ..jobs.kinds import KINDS
from ..schemas import HealthPublic, ViewerStatus

router = APIRouter(prefix="/health", tags=["health"])


@router.get("", response_model=HealthPublic)
def health(
    request: Request, settings: SettingsDep, engine: EngineDep, manager: ManagerDep
) -> HealthPublic:
    """Liveness and configuration summary (the container health check calls it)."""
    from .. import __version__

    return HealthPublic(
        status="ok",
        version=__version__,
        database=engine.dialect.name,
        journal_mode=journal_mode(engine),
        executor="dask" if settings.dask_scheduler or settings.dask_local else settings.executor,
        workers=settings.workers,
        active_jobs=len(manager.active_ids()),
        kinds=sorted(KINDS),
        viewer=ViewerStatus(**request.app.state.viewer.status()),
    )
