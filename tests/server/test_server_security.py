"""Security: the API token, artifacts by id only, CORS closed by default, body limits."""

from __future__ import annotations

import os

import pytest
from fastapi.testclient import TestClient
from srvkit import API, make_settings, wait_job

from ripplelab.server import artifacts
from ripplelab.server.db import make_engine, writing
from ripplelab.server.main import create_app
from ripplelab.server.models import Artifact


@pytest.fixture
def token_client(tmp_path):
    with TestClient(create_app(make_settings(tmp_path / "d", token="t0ken"))) as c:
        yield c


def test_mutating_requests_need_the_token_when_it_is_set(token_client):
    c = token_client
    good = {"Authorization": "Bearer t0ken"}
    for headers in ({}, {"Authorization": "Bearer wrong"}, {"Authorization": "t0ken"}):
        assert c.post(f"{API}/motors", json={"preset": "cdu"}, headers=headers).status_code == 401
        r = c.post(f"{API}/jobs", json={"kind": "selftest"}, headers=headers)
        assert r.status_code == 401
        r = c.post(
            f"{API}/motors/upload",
            files={"emf": ("a.csv", b"x", "text/csv")},
            data={"pole_pairs": "1"},
            headers=headers,
        )
        assert r.status_code == 401
    assert c.get(f"{API}/motors").json()["count"] == 0
    assert c.get(f"{API}/jobs").json()["count"] == 0
    mid = c.post(f"{API}/motors", json={"preset": "cdu"}, headers=good).json()["id"]
    job = c.post(f"{API}/jobs", json={"kind": "selftest"}, headers=good).json()
    wait_job(c, job["id"])
    assert c.post(f"{API}/jobs/{job['id']}/cancel").status_code == 401
    # reading and the (side-effect free) waveform endpoint need no token
    assert c.get(f"{API}/motors/{mid}").status_code == 200
    r = c.post(f"{API}/waveforms", json={"motor_id": mid, "method": "sin", "tau_ref": 1.0})
    assert r.status_code == 200


def test_artifacts_are_served_by_id_never_by_path(client, settings):
    secret = settings.data_dir / "ripplelab.sqlite"
    for path in (
        f"{API}/artifacts/../../ripplelab.sqlite",
        f"{API}/artifacts/..%2F..%2Fripplelab.sqlite",
        f"{API}/artifacts/%2e%2e%2f%2e%2e%2fetc%2fpasswd",
        f"{API}/artifacts/1%2F..%2F..%2F..%2Fetc%2Fpasswd",
        f"{API}/artifacts/-1",
        f"{API}/artifacts/etc/passwd",
    ):
        r = client.get(path)
        assert r.status_code in (404, 422), (path, r.status_code)
        assert b"SQLite" not in r.content and b"root:" not in r.content
    assert secret.exists()


def test_a_row_pointing_outside_the_store_is_not_served(client, settings, tmp_path):
    outside = tmp_path / "outside.txt"
    outside.write_text("secret")
    link_dir = settings.artifacts_dir / "evil"
    link_dir.mkdir(parents=True)
    os.symlink(outside, link_dir / "link.npy")
    engine = make_engine(settings.db_path)
    try:
        with writing(engine) as s:
            for p in ("../../outside.txt", str(outside), "evil/link.npy"):
                s.add(Artifact(name="x", path=p, media_type="text/plain", sha256="0", size_bytes=1))
    finally:
        engine.dispose()
    for i in (1, 2, 3):
        r = client.get(f"{API}/artifacts/{i}")
        assert r.status_code == 404
        assert b"secret" not in r.content
    with pytest.raises(PermissionError):
        artifacts.resolve(settings.artifacts_dir, "evil/link.npy")


def test_cors_is_closed_by_default(client):
    r = client.options(
        f"{API}/jobs",
        headers={"Origin": "http://evil.example", "Access-Control-Request-Method": "POST"},
    )
    assert "access-control-allow-origin" not in r.headers
    r = client.get(f"{API}/health", headers={"Origin": "http://evil.example"})
    assert "access-control-allow-origin" not in r.headers


def test_cors_opens_only_for_configured_origins(tmp_path):
    s = make_settings(tmp_path / "d", cors_origins=["http://dash.local"])
    with TestClient(create_app(s)) as c:
        ok = c.get(f"{API}/health", headers={"Origin": "http://dash.local"})
        assert ok.headers["access-control-allow-origin"] == "http://dash.local"
        other = c.get(f"{API}/health", headers={"Origin": "http://evil.example"})
        assert "access-control-allow-origin" not in other.headers


def test_a_streamed_body_over_the_limit_is_413(tmp_path):
    s = make_settings(tmp_path / "d", max_upload_bytes=2048)

    def chunks():
        yield b'{"kind": "selftest", "params": {}, "x": "'
        for _ in range(10):
            yield b"a" * 1000
        yield b'"}'

    with TestClient(create_app(s)) as c:
        r = c.post(f"{API}/jobs", content=chunks(), headers={"Content-Type": "application/json"})
        assert r.status_code == 413
        assert "limit" in r.json()["detail"]
        assert c.get(f"{API}/jobs").json()["count"] == 0
