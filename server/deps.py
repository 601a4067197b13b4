"""Dependencies as typed aliases (FastAPI full-stack template)."""

from __future__ import annotations

import secrets
from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, HTTPException, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.engine import Engine
from sqlmodel import Session

from .config import Settings
from .db import read_session, write_session
from .jobs.manager import JobManager
from .motors import MotorStore


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


def get_engine(request: Request) -> Engine:
    return request.app.state.engine


def get_session(request: Request) -> Iterator[Session]:
    """A read session (deferred transaction: never blocks on writers in WAL mode)."""
    with read_session(request.app.state.engine) as session:
        yield session


def get_write_session(request: Request) -> Iterator[Session]:
    """A session whose transactions take the write lock first (``BEGIN IMMEDIATE``)."""
    with write_session(request.app.state.engine) as session:
        yield session


def get_manager(request: Request) -> JobManager:
    return request.app.state.manager


def get_motor_store(request: Request) -> MotorStore:
    return request.app.state.motors


SettingsDep = Annotated[Settings, Depends(get_settings)]
EngineDep = Annotated[Engine, Depends(get_engine)]
SessionDep = Annotated[Session, Depends(get_session)]
WriteSessionDep = Annotated[Session, Depends(get_write_session)]
ManagerDep = Annotated[JobManager, Depends(get_manager)]
MotorStoreDep = Annotated[MotorStore, Depends(get_motor_store)]

_bearer = HTTPBearer(auto_error=False, description="RIPPLELAB_TOKEN, when it is set.")


def require_token(
    settings: SettingsDep,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
) -> None:
    """Mutating requests carry ``Authorization: Bearer <RIPPLELAB_TOKEN>`` when it is set."""
    if not settings.token:
        return
    given = credentials.credentials if credentials is not None else ""
    if not secrets.compare_digest(given.encode(), settings.token.encode()):
        raise HTTPException(
            status_code=401,
            detail="this request changes data: it needs the API token",
            headers={"WWW-Authenticate": "Bearer"},
        )


Mutating = [Depends(require_token)]
"""``dependencies=Mutating`` on every route that changes the database or the disk."""
