"""The 3D rig viewer in the API process: started by the lifespan, its real port in health,
stored rig jobs listed and replayed, and a viewer that cannot start leaves the API working."""

from __future__ import annotations

import socket
from pathlib import Path

import numpy as np
from fastapi.testclient import TestClient
from srvkit import API, make_settings, wait_job

from ripplelab.server.main import create_app
from ripplelab.server.rig3d import service as rig3d_service


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_health_reports_the_port_viser_really_got(tmp_path: Path):
    """With its configured port taken, viser moves on; health and the URL say where."""
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        settings = make_settings(tmp_path / "data", viser=True, viser_port=port)
        with TestClient(create_app(settings)) as c:
            v = c.get(f"{API}/health").json()["viewer"]
            app_viewer = c.app.state.viewer.viewer
            assert v["running"] is True and v["error"] is None
            assert v["port"] == app_viewer.port != port
            assert f":{v['port']}/" in v["url"]


def test_stored_rig_jobs_are_listed_and_replayed(tmp_path: Path):
    settings = make_settings(tmp_path / "data", viser=True, viser_port=free_port())
    with TestClient(create_app(settings)) as c:
        params = {"method": "tdm", "tau_ref": 2.0, "f_hz": 1.0, "revs": 1}
        job = c.post(f"{API}/jobs", json={"kind": "rig", "params": params, "seed": 3}).json()
        done = wait_job(c, job["id"], timeout=300)
        assert done["state"] == "succeeded", done
        catalog = c.app.state.viewer.viewer.catalog
        runs = dict(catalog.runs())
        assert runs[job["id"]] == "TDM 2 Nm 1 Hz"
        rp = catalog.load(job["id"])
        stored = c.get(f"{API}/artifacts", params={"job_id": job["id"]}).json()["data"]
        assert {"t.npy", "tau_meas.npy", "i_ref.npy"} <= {a["name"] for a in stored}
        # The replay spans the logged revolution at the logged speed (1 Hz: about 1 s).
        assert rp.revs == 1 and rp.n_enc == 4096
        assert 0.9 < rp.duration < 1.1
        assert np.isfinite(rp.frame(0.5).tau_meas)


def test_a_viewer_that_cannot_start_leaves_the_api_working(tmp_path: Path, monkeypatch):
    monkeypatch.setattr(rig3d_service, "start_viewer", lambda *a, **k: (None, "OSError: boom"))
    settings = make_settings(tmp_path / "data", viser=True, viser_port=free_port())
    with TestClient(create_app(settings)) as c:
        h = c.get(f"{API}/health")
        assert h.status_code == 200
        assert h.json()["viewer"] == {
            "running": False,
            "port": None,
            "url": None,
            "error": "OSError: boom",
        }
        assert c.get(f"{API}/jobs").status_code == 200


def test_switched_off_by_setting(tmp_path: Path):
    with TestClient(create_app(make_settings(tmp_path / "data"))) as c:
        v = c.get(f"{API}/health").json()["viewer"]
        assert v["running"] is False and "RIPPLELAB_VISER" in v["error"]
