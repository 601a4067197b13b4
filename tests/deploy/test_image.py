"""The image: what it declares, what its layers hold, and a server that keeps its jobs.

Built with podman from the local Debian base (``.ci/containers-setup``); see podkit.
"""

from __future__ import annotations

import json

import podkit
import pytest
from numpy.testing import assert_allclose

from sim.studies import run_study


def test_image_declares_user_volume_ports_command_and_a_get_health_check(image):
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


def test_container_runs_a_study_and_keeps_it_across_restarts(image, volume):
    """The containerised server answers health (the route and the image's HEALTHCHECK),
    runs Table 4.2 as a job with the host's numbers, and after a restart of the container,
    and in a new container on the same volume, still has the job and its artifacts."""
    first, second = podkit.unique("rl-srv"), podkit.unique("rl-srv")
    port = podkit.free_port()
    api = _run_server(image, volume, first, port)
    try:
        health = api.wait_healthy(logs=lambda: podkit.container_logs(first))
        assert health["status"] == "ok" and health["executor"] == "process"
        assert health["workers"] == 2 and "study" in health["kinds"]
        # the image's HEALTHCHECK command: healthy now, and it fails when nothing answers
        hc = podkit.podman("healthcheck", "run", first, check=False)
        assert hc.returncode == 0, hc.stdout + hc.stderr
        test = podkit.healthcheck_test(image.tag)
        closed = podkit.podman("exec", "-e", "RIPPLELAB_PORT=9", first, *test[1:], check=False)
        assert closed.returncode != 0
        assert podkit.podman("exec", first, "id", "-u").stdout.strip() != "0"
        assert "without RIPPLELAB_TOKEN" in podkit.container_logs(first)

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

        podkit.podman("restart", first, timeout=120)
        api.wait_healthy(logs=lambda: podkit.container_logs(first))
        again = api.http.get(f"{podkit.API}/jobs/{job['id']}").json()
        assert again["state"] == "succeeded" and again["finished_at"] == done["finished_at"]
        assert api.artifacts_of(job["id"]) == arts

        podkit.podman("rm", "-f", first)
        api.close()
        api = _run_server(image, volume, second, port)
        api.wait_healthy(logs=lambda: podkit.container_logs(second))
        assert api.http.get(f"{podkit.API}/jobs").json()["count"] == 1
        assert api.artifacts_of(job["id"]) == arts
    finally:
        api.close()
        for name in (first, second):
            podkit.podman("rm", "-f", "-t", "2", name, check=False)
