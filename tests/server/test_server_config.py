"""Configuration, the command line and the database's durability settings."""

from __future__ import annotations

import subprocess
import sys

from srvkit import API, ROOT

from ripplelab.server.config import Settings
from ripplelab.server.db import make_engine, pragma


def test_defaults_bind_loopback_with_embedded_paths(monkeypatch, tmp_path):
    for k in list(__import__("os").environ):
        if k.startswith("RIPPLELAB_"):
            monkeypatch.delenv(k)
    monkeypatch.chdir(tmp_path)  # no .env here
    s = Settings()
    assert s.host == "127.0.0.1"
    assert s.port == 8000
    assert str(s.data_dir) == "ripplelab-data"
    assert s.token is None
    assert s.cors_origins == []
    assert s.executor == "process"


def test_environment_and_dotenv_override(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    (tmp_path / ".env").write_text("RIPPLELAB_PORT=9123\nRIPPLELAB_VISER_PORT=9124\n")
    monkeypatch.setenv("RIPPLELAB_DATA", str(tmp_path / "d"))
    monkeypatch.setenv("RIPPLELAB_TOKEN", "s3cret")
    s = Settings()
    assert (s.port, s.viser_port) == (9123, 9124)
    assert s.data_dir == tmp_path / "d"
    assert s.token == "s3cret"


def test_sqlite_runs_in_wal_mode_with_a_busy_timeout(tmp_path):
    engine = make_engine(tmp_path / "x.sqlite", busy_timeout_ms=4321)
    try:
        assert pragma(engine, "journal_mode") == "wal"
        assert pragma(engine, "busy_timeout") == 4321
    finally:
        engine.dispose()


def test_health_reports_wal(client):
    r = client.get(f"{API}/health")
    assert r.status_code == 200
    body = r.json()
    assert body["status"] == "ok"
    assert body["journal_mode"] == "wal"
    assert "selftest" in body["kinds"]


def test_serve_help_lists_the_configuration():
    out = subprocess.run(
        [sys.executable, "-m", "ripplelab.cli", "serve", "--help"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=True,
    ).stdout
    for name in (
        "RIPPLELAB_PORT",
        "RIPPLELAB_VISER_PORT",
        "RIPPLELAB_DATA",
        "RIPPLELAB_TOKEN",
        "RIPPLELAB_MAX_UPLOAD_BYTES",
        "--host",
        "--port",
    ):
        assert name in out
    assert "127.0.0.1" in out and "8000" in out and "ripplelab-data" in out


def test_openapi_and_docs_are_served(client):
    schema = client.get("/openapi.json").json()
    for path in (
        "/api/v1/health",
        "/api/v1/motors",
        "/api/v1/waveforms",
        "/api/v1/jobs",
        "/api/v1/results",
        "/api/v1/calibrations",
        "/api/v1/artifacts/{artifact_id}",
    ):
        assert path in schema["paths"]
    assert client.get("/docs").status_code == 200
