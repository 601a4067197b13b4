"""Fixtures of the server tests: an app on a temporary data directory, live servers, and
the store on either backend (SQLite, or the session's PostgreSQL 15: tests/server/pgkit.py)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pgkit
import pytest
from fastapi.testclient import TestClient
from srvkit import LiveServer, make_settings

from ripplelab.server.config import Settings
from ripplelab.server.main import create_app


@pytest.fixture
def settings(tmp_path: Path) -> Settings:
    return make_settings(tmp_path / "data")


@pytest.fixture
def client(settings: Settings) -> Iterator[TestClient]:
    with TestClient(create_app(settings)) as c:
        yield c


@pytest.fixture
def live_server(tmp_path: Path) -> Iterator[LiveServer]:
    servers: list[LiveServer] = []

    def factory(**kw) -> LiveServer:
        s = LiveServer(tmp_path / "data", **kw)
        servers.append(s)
        return s

    yield factory
    for s in servers:
        s.stop()


# ----------------------------------------------------------------------------------------
# The store on both backends


@pytest.fixture(scope="session")
def postgres() -> Iterator[pgkit.PostgresServer]:
    """A PostgreSQL 15 cluster for the session (skipped only off CI with
    RIPPLELAB_SKIP_POSTGRES=1)."""
    reason = pgkit.skip_reason()
    if reason:
        pytest.skip(reason)
    server = pgkit.PostgresServer().start()
    yield server
    server.stop()


@pytest.fixture(params=["sqlite", "postgresql"])
def database_url(request) -> str | None:
    """None (the SQLite file of the data directory) or a new empty PostgreSQL database."""
    if request.param == "sqlite":
        return None
    return request.getfixturevalue("postgres").create_database()


@pytest.fixture
def db_settings(tmp_path: Path, database_url: str | None) -> Settings:
    return make_settings(tmp_path / "data", database_url=database_url)


@pytest.fixture
def db_client(db_settings: Settings) -> Iterator[TestClient]:
    """A client of an app on SQLite, then on PostgreSQL."""
    with TestClient(create_app(db_settings)) as c:
        yield c


@pytest.fixture
def db_live_server(tmp_path: Path, database_url: str | None) -> Iterator[LiveServer]:
    """Live servers on one data directory and one store (SQLite, then PostgreSQL)."""
    servers: list[LiveServer] = []

    def factory(**kw) -> LiveServer:
        env = dict(kw.pop("env", None) or {})
        if database_url:
            env["RIPPLELAB_DATABASE_URL"] = database_url
        s = LiveServer(tmp_path / "data", env=env, **kw)
        servers.append(s)
        return s

    yield factory
    for s in servers:
        s.stop()
