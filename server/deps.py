"""Dependencies as typed aliases (FastAPI full-stack template).

The dependencies that only read the application's state are ``async def``: FastAPI calls
them on the event loop, where a plain ``def`` would be sent to its thread pool and back
(a hop each, on every request). The sessions stay plain functions: opening and closing one
may wait on the database."""

from __future__ import annotations

import secrets
from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, HTTPException, Path, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.engine import Engine
from sqlmodel import Session

from ripplelab.sim.motor import Motor as SimMotor

from .config import Settings
from .db import read_session, write_session
from .errors import not_found
from .jobs.manager import JobManager
from .models import Motor
from .motors import MotorStore


async def get_settings(request: Request) -> Settings:
    return request.app.state.settings


async def get_engine(request: Request) -> Engine:
    return request.app.state.engine


def get_session(request: Request) -> Iterator[Session]:
    """A read session (deferred transaction: never blocks on writers in WAL mode)."""
    with read_session(request.app.state.engine) as session:
        yield session


def get_write_session(request: Request) -> Iterator[Session]:
    """A session whose transactions take the write lock first (``BEGIN IMMEDIATE``)."""
    with write_session(request.app.state.engine) as session:
        yield session


async def get_manager(request: Request) -> JobManager:
    return request.app.state.manager


async def get_motor_store(request: Request) -> MotorStore:
    return request.app.state.motors


def stored_motor(*, session: Session, motors: MotorStore, motor_id: int) -> tuple[Motor, SimMotor]:
    """The row and the ``sim`` motor of stored motor ``motor_id``; 404 if there is none."""
    found = motors.load(session=session, motor_id=motor_id)
    if found is None:
        raise not_found("motor", motor_id)
    return found


def get_stored_motor(
    motor_id: Annotated[int, Path(ge=1, le=2**63 - 1)],  # routes._responses.IdPath
    session: Annotated[Session, Depends(get_session)],
    motors: Annotated[MotorStore, Depends(get_motor_store)],
) -> tuple[Motor, SimMotor]:
    """The motor of the path's ``motor_id`` (:func:`stored_motor`)."""
    return stored_motor(session=session, motors=motors, motor_id=motor_id)


SettingsDep = Annotated[Settings, Depends(get_settings)]
EngineDep = Annotated[Engine, Depends(get_engine)]
SessionDep = Annotated[Session, Depends(get_session)]
WriteSessionDep = Annotated[Session, Depends(get_write_session)]
ManagerDep = Annotated[JobManager, Depends(get_manager)]
MotorStoreDep = Annotated[MotorStore, Depends(get_motor_store)]
StoredMotorDep = Annotated[tuple[Motor, SimMotor], Depends(get_stored_motor)]
"""``(row, sim motor)`` of the stored motor named by the path's ``motor_id``."""

_bearer = HTTPBearer(auto_error=False, description="RIPPLELAB_TOKEN, when it is set.")


async def require_token(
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
