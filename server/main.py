"""The FastAPI application: ``create_app(settings)``.

The lifespan opens the database (the SQLite file in WAL mode with a busy timeout, or the
PostgreSQL of ``RIPPLELAB_DATABASE_URL``), applies the Alembic migrations, starts the job
manager (which requeues jobs a killed server left behind) and stops it at shutdown.
The API lives under ``/api/v1``; the browser dashboard (``web/``) is served at ``/`` and the
API docs at ``/docs`` and ``/redoc``, all from local files (:mod:`server.webapp`).
"""

from __future__ import annotations

import asyncio
import re
from contextlib import asynccontextmanager

from fastapi import FastAPI, Request
from fastapi.exception_handlers import http_exception_handler
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.middleware.gzip import GZipMiddleware
from starlette.exceptions import HTTPException as StarletteHTTPException

from . import __version__
from .config import Settings
from .db import is_postgres, make_engine, upgrade, wait_reachable
from .errors import database_unavailable_handler, json_safe, validation_error_handler
from .figurecache import FigureCache
from .jobs.manager import ExecutorFactory, JobManager
from .limits import BodyLimitMiddleware
from .motors import MotorStore
from .outage import HANDLED as DATABASE_ERRORS
from .pagecache import PageCache
from .rig3d.service import start_service
from .routes import api_router
from .webapp import mount_web


def create_app(
    settings: Settings | None = None, *, executor_factory: ExecutorFactory | None = None
) -> FastAPI:
    """The application on ``settings`` (default: from the environment / ``.env``).

    ``executor_factory`` replaces the pool of the settings (any
    ``concurrent.futures.Executor``).
    """
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        engine = make_engine(settings.database, busy_timeout_ms=settings.busy_timeout_ms)
        if is_postgres(engine):
            wait_reachable(engine)
        upgrade(engine)
        manager = JobManager(engine=engine, settings=settings, executor_factory=executor_factory)
        app.state.engine = engine
        app.state.motors = MotorStore(engine=engine, root=settings.artifacts_dir)
        app.state.figure_sets = FigureCache(settings.artifacts_dir)
        app.state.manager = manager
        app.state.job_pages = PageCache()
        manager.events.bind(asyncio.get_running_loop())  # the event streams' loop
        manager.start()
        # The 3D rig viewer lives in this process only (never in a pool worker).
        app.state.viewer = start_service(
            engine=engine,
            artifacts_root=settings.artifacts_dir,
            host=settings.host,
            port=settings.viser_port,
            enabled=settings.viser,
        )
        try:
            yield
        finally:
            app.state.viewer.stop()
            manager.stop()
            manager.events.bind(None)
            engine.dispose()

    app = FastAPI(
        title="ripplelab",
        version=__version__,
        summary="Experiment server for smooth-torque control of PMAC motors (Heins 2008).",
        lifespan=lifespan,
        docs_url=None,  # Swagger UI and ReDoc from local assets: server.webapp
        redoc_url=None,
        openapi_url="/openapi.json",
    )
    app.state.settings = settings
    app.add_middleware(BodyLimitMiddleware, max_body_size=settings.max_upload_bytes)
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["GET", "POST"],
            allow_headers=["Authorization", "Content-Type", "Idempotency-Key"],
        )
    # gzip when the client accepts it (not an event stream: text/event-stream is excluded)
    app.add_middleware(GZipMiddleware, minimum_size=1024, compresslevel=6)
    app.include_router(api_router)
    mount_web(app)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(RequestValidationError, validation_error_handler)
    for db_error in DATABASE_ERRORS:  # an outage or a lock: 503 with Retry-After
        app.add_exception_handler(db_error, database_unavailable_handler)
    return app


async def _http_error(request: Request, exc: StarletteHTTPException):
    """FastAPI's JSON errors; a 405 lists every method the schema has for the path."""
    if not isinstance(exc.detail, str) or json_safe(exc.detail) != exc.detail:
        exc = StarletteHTTPException(exc.status_code, json_safe(exc.detail), exc.headers)
    if exc.status_code == 405:
        allowed = _allowed_methods(request.app, request.url.path)
        if allowed:
            exc = StarletteHTTPException(
                405, detail=exc.detail, headers={"Allow": ", ".join(allowed)}
            )
    return await http_exception_handler(request, exc)


def _allowed_methods(app: FastAPI, path: str) -> list[str]:
    table = getattr(app.state, "allowed_methods", None)
    if table is None:
        table = []
        for template, ops in app.openapi().get("paths", {}).items():
            pattern = re.sub(r"\\{[^}]+\\}", r"\\d+", re.escape(template))
            table.append((re.compile(f"^{pattern}$"), sorted(m.upper() for m in ops)))
        app.state.allowed_methods = table
    out: set[str] = set()
    for rx, methods in table:
        if rx.match(path):
            out.update(methods)
    return sorted(out)
