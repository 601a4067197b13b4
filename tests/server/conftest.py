"""Fixtures of the server tests: an app on a temporary data directory, live servers."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from srvkit import LiveServer, make_settings

from server.config import Settings
from server.main import create_app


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
