"""compose.yaml: the file passes every server setting through, and both stacks run.

The stack tests bring the default stack, and the `postgres` profile (PostgreSQL 15 and a
server on it), up with podman-compose on the test image, check that settings given in the
environment reach the server (pool size, API token), run a job, and bring them down again.
"""

from __future__ import annotations

import json
import secrets
import time

import httpx
import podkit
import pytest
import yaml

from ripplelab.server.config import Settings, env_name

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


def test_postgres_profile_points_a_server_at_postgresql_15():
    doc = yaml.safe_load(COMPOSE.read_text())
    services = doc["services"]
    assert {n for n, s in services.items() if "postgres" in s.get("profiles", [])} == {
        "postgres",
        "server-postgres",
    }
    assert services["postgres"]["image"].endswith("postgres:15}")
    server = services["server-postgres"]
    url = [e for e in server["environment"] if e.startswith("RIPPLELAB_DATABASE_URL=")]
    assert len(url) == 1 and "postgresql+psycopg://" in url[0] and "@postgres:5432/" in url[0]
    passed = {e for e in server["environment"] if "=" not in e}
    settings = {env_name(f) for f in Settings.model_fields}
    assert passed == settings - FIXED_BY_IMAGE - {"RIPPLELAB_DATABASE_URL"}
    assert server["image"] == services["server"]["image"]
    assert {"pgdata", "data-postgres"} <= set(doc["volumes"])


def test_podman_compose_postgres_profile_serves_health_and_runs_a_job_then_down(image):
    project = podkit.unique("rlp").replace("-", "")
    port = podkit.free_port()
    env = podkit.podman_env(
        RIPPLELAB_IMAGE=image.tag,
        RIPPLELAB_POSTGRES_IMAGE=podkit.postgres_image(),
        RIPPLELAB_POSTGRES_PASSWORD=secrets.token_hex(12),
        RIPPLELAB_PG_HTTP_PORT=str(port),
        RIPPLELAB_PG_VISER_HTTP_PORT=str(podkit.free_port()),
        RIPPLELAB_WORKERS="2",
    )
    cmd = [*podkit.compose_command(), "-p", project, "-f", str(COMPOSE), "--profile", "postgres"]
    api = podkit.Api(port)
    name = f"{project}_server-postgres_1"
    try:
        podkit.run([*cmd, "up", "-d", "--no-build", "server-postgres"], env=env, timeout=300)
        health = api.wait_healthy(logs=lambda: podkit.container_logs(name))
        assert health["database"] == "postgresql"
        job = api.submit("study", {"name": "table-4.1"})
        assert api.wait_job(job["id"])["state"] == "succeeded"
        assert "summary.json" in api.artifacts_of(job["id"])
        tables = podkit.podman(
            "exec",
            "-e",
            f"PGPASSWORD={env['RIPPLELAB_POSTGRES_PASSWORD']}",
            f"{project}_postgres_1",
            "psql",
            "-h",
            "127.0.0.1",
            "-U",
            "ripplelab",
            "-d",
            "ripplelab",
            "-Atc",
            "SELECT version_num FROM alembic_version",
        )
        assert tables.stdout.strip() == "0002"  # the server migrated the database at start
    finally:
        api.close()
        down = podkit.run([*cmd, "down", "-v"], env=env, timeout=180, check=False)
        podkit.podman("network", "rm", "-f", f"{project}_default", check=False)
    left = podkit.podman(
        "ps", "-a", "--filter", f"label=io.podman.compose.project={project}", "-q"
    ).stdout.split()
    assert left == [], down.stdout
    volumes = podkit.podman("volume", "ls", "--format", "{{.Name}}").stdout.split()
    assert f"{project}_pgdata" not in volumes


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
    from ripplelab.server.jobs.dask import WORKER_ENV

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


# what the scheduler saw, asked from inside its container: its workers, their environment
# and kernel, and the job attempts (task prefix "ripplelab-job") and rig runs ("with_shared",
# one task per run) it ran
_ASK_SCHEDULER = """
import json
from distributed import Client
from ripplelab.server.jobs.dask import worker_state
def prefixes(dask_scheduler):
    return {k: dict(p.state_counts) for k, p in dask_scheduler.task_prefixes.items()}
with Client("tcp://127.0.0.1:8786", timeout=10) as c:
    print(json.dumps({
        "workers": c.run(worker_state),
        "prefixes": c.run_on_scheduler(prefixes),
    }))
"""

DASK_CAMPAIGN = {
    "speeds_hz": [1.0, 2.0],
    "torques": [1.0, 3.0],
    "configurations": ["SIN", "TDM"],
    "revs": 1,
    "induced": False,
    "name": "compose dask",
}
"""A campaign of 26 one-revolution rig runs: 2 open-circuit, 8 injected, 16 in series."""


def test_podman_compose_dask_profile_runs_a_campaign_on_two_workers_then_down(image):
    """``--profile dask`` with 2 workers (RIPPLELAB_DASK_WORKERS) and
    RIPPLELAB_DASK_SCHEDULER at the scheduler's service name: the server reports the Dask
    executor, a small campaign succeeds, the scheduler ran its attempt as one task and its
    rig runs as tasks of their own on the two workers (each with Dask's malloc trim
    threshold, the kernel compiled once), the scheduler and workers hold no volume, and
    ``down -v`` leaves no container, network or volume of the project."""
    project = podkit.unique("rld").replace("-", "")
    port = podkit.free_port()
    env = podkit.podman_env(
        RIPPLELAB_IMAGE=image.tag,
        RIPPLELAB_HTTP_PORT=str(port),
        RIPPLELAB_VISER_HTTP_PORT=str(podkit.free_port()),
        RIPPLELAB_DASK_SCHEDULER="tcp://scheduler:8786",
        RIPPLELAB_DASK_WORKERS="2",
    )
    cmd = [*podkit.compose_command(), "-p", project, "-f", str(COMPOSE), "--profile", "dask"]
    api = podkit.Api(port)
    name = f"{project}_server_1"
    try:
        podkit.run([*cmd, "up", "-d", "--no-build"], env=env, timeout=300)
        health = api.wait_healthy(logs=lambda: podkit.container_logs(name))
        assert health["executor"] == "dask"
        job = api.submit("campaign", DASK_CAMPAIGN)
        done = api.wait_job(job["id"], timeout=300)
        assert done["state"] == "succeeded", (done, podkit.container_logs(name))
        assert "summary.json" in api.artifacts_of(job["id"])
        seen = json.loads(
            podkit.podman("exec", f"{project}_scheduler_1", "python", "-c", _ASK_SCHEDULER)
            .stdout.strip()
            .splitlines()[-1]
        )
        assert len(seen["workers"]) == 2
        for st in seen["workers"].values():
            assert st["env"]["MALLOC_TRIM_THRESHOLD_"] == "65536"
            assert st["compiled"]["simulate_batch"] == 1  # each ran rig runs, compiled once
        prefixes = seen["prefixes"]
        # (the counts of tasks that reached each state) the attempt was one task, and every
        # rig run the campaign split off one task (the 2 open-circuit runs are one batch)
        assert prefixes["ripplelab-job"]["memory"] == 1
        assert prefixes["with_shared"]["memory"] == 8 + 16, prefixes  # key_split drops the _
        for svc in ("scheduler_1", "worker_1", "worker_2"):
            mounts = json.loads(podkit.podman("inspect", f"{project}_{svc}").stdout)[0]["Mounts"]
            assert not [m for m in mounts if m.get("Type") == "volume"], (svc, mounts)
    finally:
        api.close()
        down = podkit.run([*cmd, "down", "-v"], env=env, timeout=180, check=False)
    left = podkit.podman(
        "ps", "-a", "--filter", f"label=io.podman.compose.project={project}", "-q"
    ).stdout.split()
    assert left == [], down.stdout
    volumes = podkit.podman("volume", "ls", "--format", "{{.Name}}").stdout.split()
    assert not [v for v in volumes if v.startswith(f"{project}_")], volumes
    networks = podkit.podman("network", "ls", "--format", "{{.Name}}").stdout.split()
    left_nets = [n for n in networks if n.startswith(project)]
    for n in left_nets:
        podkit.podman("network", "rm", "-f", n, check=False)
    assert left_nets == [], down.stdout
