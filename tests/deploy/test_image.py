"""The image: what it declares, what its layers hold, and a server that keeps its jobs.

Built with podman from the local Debian base (``.ci/containers-setup``); see podkit.
"""

from __future__ import annotations

import hashlib
import json
import sqlite3
from pathlib import Path

import podkit
import pytest
from numpy.testing import assert_allclose

from ripplelab.sim.studies import run_study


def test_image_declares_user_volume_ports_command_and_a_get_health_check(image):
    """A non-root user, /data as the volume, the API and viser ports, the serve command on
    0.0.0.0, and a HEALTHCHECK that GETs the health route."""
    cfg = podkit.image_inspect(image.tag)["Config"]
    assert cfg["User"] == "ripplelab"
    assert "/data" in cfg["Volumes"]
    assert {"8000/tcp", "8080/tcp"} <= set(cfg["ExposedPorts"])
    env = dict(e.split("=", 1) for e in cfg["Env"])
    assert env["RIPPLELAB_DATA"] == "/data"
    assert env["RIPPLELAB_VISER_PORT"] == "8080"
    assert cfg["Cmd"] == ["ripplelab", "serve", "--host", "0.0.0.0"]
    test = podkit.healthcheck_test(image.tag)
    assert test[0] == "CMD" and "/api/v1/health" in test[-1]
    assert "urlopen" in test[-1] and "HEAD" not in test[-1]  # urllib's urlopen is a GET


def test_no_ca_certificate_or_token_in_any_layer(image, tmp_path):
    """The proxy's CAs (handed to pip as a build secret) and the decoy token planted in the
    build context (.env, pip.conf, a data directory) are in no file of any layer, nor in the
    image configuration and history."""
    control = {"control": b"def token_warning("}  # in the installed serve.py: the scan reads
    hits = podkit.find_needles(podkit.image_files(image.tag, tmp_path), image.decoys | control)
    found = [h for h in hits if h[0] == "control"]
    assert any(path.endswith("ripplelab/commands/serve.py") for _, _, path in found), found
    assert [h for h in hits if h[0] != "control"] == []
    meta = json.dumps(podkit.image_inspect(image.tag))
    meta += podkit.podman("history", "--no-trunc", "--format", "json", image.tag).stdout
    assert "RIPPLELAB_TOKEN" not in meta
    for name, needle in image.decoys.items():
        assert needle.decode("latin-1") not in meta, name


@pytest.fixture
def volume(machine):
    name = podkit.unique("rl-data")
    podkit.podman("volume", "create", name)
    yield name
    podkit.podman("volume", "rm", "-f", name, check=False)


def _run_server(image, volume: str, name: str, port: int) -> podkit.Api:
    podkit.podman(
        "run", "-d", "--name", name, "-p", f"127.0.0.1:{port}:8000",
        "-v", f"{volume}:/data", "-e", "RIPPLELAB_WORKERS=2", image.tag,
    )  # fmt: skip
    return podkit.Api(port)


def _volume_contents(volume: str) -> tuple[list[tuple], dict[str, str]]:
    """(job rows, artifact path -> sha256 of the file) read on the host from the volume."""
    mount = Path(
        podkit.podman("volume", "inspect", "--format", "{{.Mountpoint}}", volume).stdout.strip()
    )
    db = sqlite3.connect(f"file:{mount / 'ripplelab.sqlite'}?mode=ro", uri=True)
    try:
        jobs = db.execute("SELECT id, kind, state FROM job").fetchall()
        paths = [p for (p,) in db.execute("SELECT path FROM artifact")]
    finally:
        db.close()
    files = {p: hashlib.sha256((mount / "artifacts" / p).read_bytes()).hexdigest() for p in paths}
    return jobs, files


def test_container_runs_a_study_and_keeps_it_across_a_restart(image, volume):
    """The containerised server answers health (the route and the image's HEALTHCHECK),
    runs Table 4.2 as a job with the host's numbers, still has the job and its artifacts
    after the container is restarted, and keeps them in the named volume (read on the host
    once the container is gone)."""
    name = podkit.unique("rl-srv")
    api = _run_server(image, volume, name, podkit.free_port())
    try:
        health = api.wait_healthy(logs=lambda: podkit.container_logs(name))
        assert health["status"] == "ok" and health["executor"] == "process"
        assert health["workers"] == 2 and "study" in health["kinds"]
        # the image's HEALTHCHECK command: healthy now, and it fails when nothing answers
        hc = podkit.podman("healthcheck", "run", name, check=False)
        assert hc.returncode == 0, hc.stdout + hc.stderr
        test = podkit.healthcheck_test(image.tag)
        closed = podkit.podman("exec", "-e", "RIPPLELAB_PORT=9", name, *test[1:], check=False)
        assert closed.returncode != 0
        assert podkit.podman("exec", name, "id", "-u").stdout.strip() != "0"
        assert "without RIPPLELAB_TOKEN" in podkit.container_logs(name)

        job = api.submit("study", {"name": "table-4.2"})
        done = api.wait_job(job["id"])
        assert done["state"] == "succeeded", done
        res = api.http.get(f"{podkit.API}/results/{job['id']}").json()
        ref = run_study("table-4.2")
        assert_allclose(
            res["metrics"]["% pulsating torque/SIN"],
            ref.cell("% pulsating torque", "SIN"),
            rtol=1e-9,
        )
        arts = api.artifacts_of(job["id"])
        assert {"theta_e_deg.npy", "i_a_tdm.npy", "summary.json"} <= set(arts)

        podkit.podman("restart", name, timeout=120)
        api.wait_healthy(logs=lambda: podkit.container_logs(name))
        again = api.http.get(f"{podkit.API}/jobs/{job['id']}").json()
        assert again["state"] == "succeeded" and again["finished_at"] == done["finished_at"]
        assert api.artifacts_of(job["id"]) == arts
    finally:
        api.close()
        podkit.podman("rm", "-f", "-t", "5", name, check=False)
    jobs, files = _volume_contents(volume)
    assert jobs == [(job["id"], "study", "succeeded")]
    assert sorted(files.values()) == sorted(arts.values())
