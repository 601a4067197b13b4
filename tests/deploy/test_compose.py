"""compose.yaml: the file passes every server setting through, and the default stack runs.

The stack test brings the default stack up with podman-compose on the test image, checks
that settings given in the environment reach the server (pool size, API token), runs a job,
and brings it down again.
"""

from __future__ import annotations

import secrets
import time

import httpx
import podkit
import pytest
import yaml

from server.config import Settings, env_name

COMPOSE = podkit.ROOT / "compose.yaml"
# fixed by the image: the data directory is its volume, the command binds 0.0.0.0
FIXED_BY_IMAGE = {"RIPPLELAB_DATA", "RIPPLELAB_HOST"}


def _server_service() -> dict:
    return yaml.safe_load(COMPOSE.read_text())["services"]["server"]


def test_compose_passes_every_server_setting_through_the_environment():
    """Each field of server.config.Settings except the two the image fixes is listed by
    name in the server's environment (passed from the caller's environment when set)."""
    env = _server_service()["environment"]
    assert isinstance(env, list) and all("=" not in e for e in env)
    settings = {env_name(f) for f in Settings.model_fields}
    assert set(env) == settings - FIXED_BY_IMAGE
    assert FIXED_BY_IMAGE <= settings


def test_default_stack_is_one_server_on_a_named_volume_published_on_loopback():
    doc = yaml.safe_load(COMPOSE.read_text())
    default = [n for n, svc in doc["services"].items() if not svc.get("profiles")]
    assert default == ["server"]
    server = doc["services"]["server"]
    assert server["volumes"] == ["data:/data"] and "data" in doc["volumes"]
    for p in server["ports"]:
        assert p.startswith("${RIPPLELAB_BIND:-127.0.0.1}:")


def _compose(project: str, *args: str, env: dict, timeout: float = 300):
    return podkit.run(
        ["podman-compose", "-p", project, "-f", str(COMPOSE), *args], env=env, timeout=timeout
    )


def test_podman_compose_up_serves_health_and_runs_a_job_then_down(image):
    project = podkit.unique("rlc").replace("-", "")
    port, viser_port = podkit.free_port(), podkit.free_port()
    token = secrets.token_hex(16)
    env = podkit.podman_env(
        RIPPLELAB_IMAGE=image.tag,
        RIPPLELAB_HTTP_PORT=str(port),
        RIPPLELAB_VISER_HTTP_PORT=str(viser_port),
        RIPPLELAB_TOKEN=token,
        RIPPLELAB_WORKERS="3",
    )
    api = podkit.Api(port, token=token)
    name = f"{project}_server_1"
    try:
        _compose(project, "up", "-d", "--no-build", env=env)
        health = api.wait_healthy(logs=lambda: podkit.container_logs(name))
        assert health["workers"] == 3  # RIPPLELAB_WORKERS from the caller's environment
        anonymous = api.http.post(
            f"{podkit.API}/jobs",
            json={"kind": "selftest", "params": {}},
            headers={"Authorization": ""},
        )
        assert anonymous.status_code == 401  # RIPPLELAB_TOKEN reached the server
        job = api.submit("study", {"name": "table-4.1"})
        assert api.wait_job(job["id"])["state"] == "succeeded"
        assert "summary.json" in api.artifacts_of(job["id"])
        assert "without RIPPLELAB_TOKEN" not in podkit.container_logs(name)
        volumes = podkit.podman("volume", "ls", "--format", "{{.Name}}").stdout.split()
        assert f"{project}_data" in volumes
    finally:
        api.close()
        down = _compose(project, "down", "-v", env=env, timeout=180)
        # podman-compose 1.0.3 leaves the project's network behind
        podkit.podman("network", "rm", "-f", f"{project}_default", check=False)
    left = podkit.podman(
        "ps", "-a", "--filter", f"label=io.podman.compose.project={project}", "-q"
    ).stdout.split()
    assert left == [], down.stdout
    assert f"{project}_data" not in podkit.podman("volume", "ls", "--format", "{{.Name}}").stdout
    time.sleep(0.2)
    with pytest.raises(httpx.TransportError):  # nothing listens on the port any more
        httpx.get(f"http://127.0.0.1:{port}{podkit.API}/health", timeout=2)


def test_dask_profile_is_a_scheduler_and_workers_from_the_server_image():
    """``--profile dask``: the scheduler and scalable workers run the server's image, the
    workers reach the scheduler by its service name with one thread each and Dask's malloc
    trim threshold, and the scheduler address the docs give matches the one it listens on."""
    from server.jobs.dask import WORKER_ENV

    doc = yaml.safe_load(COMPOSE.read_text())
    sch, wk = doc["services"]["scheduler"], doc["services"]["worker"]
    image = doc["services"]["server"]["image"]
    for svc in (sch, wk):
        assert svc["profiles"] == ["dask"] and svc["image"] == image
        assert "ports" not in svc and "container_name" not in svc  # --scale worker=N works
    cmd = sch["command"]
    assert cmd[:2] == ["dask", "scheduler"] and cmd[cmd.index("--port") + 1] == "8786"
    assert wk["command"][:3] == ["dask", "worker", "tcp://scheduler:8786"]
    assert wk["command"][wk["command"].index("--nthreads") + 1] == "1"
    assert wk["environment"] == WORKER_ENV
    assert "RIPPLELAB_DASK_SCHEDULER=tcp://scheduler:8786" in COMPOSE.read_text()
    Settings(dask_scheduler="tcp://scheduler:8786")  # the address the docs give is valid
