"""Jobs on a real Dask cluster: a `dask scheduler` and two `dask worker` processes on
loopback, the server pointed at it by RIPPLELAB_DASK_SCHEDULER.

What is checked: a campaign and a tolerance study split into tasks on the cluster give the
local pool's results bit for bit (every piece carries its seed); a worker SIGKILLed mid-job
has its tasks run again elsewhere and the job's result does not change; the scheduler lost
fails the job with a message that says so, and the job can be resubmitted once a scheduler
is back. The tests share one cluster and run in order (the kill tests come last).
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from srvkit import API, ROOT, free_port, make_settings, wait_job

from ripplelab.server.jobs import dask as jobs_dask
from ripplelab.server.main import create_app

CAMPAIGN = {
    "speeds_hz": [1.0, 2.0],
    "torques": [1.0, 3.0],
    "configurations": ["SIN", "TDM"],
    "revs": 1,
    "induced": False,
    "name": "dask campaign",
}
TOLERANCE = {
    "draws": 3,
    "speeds_hz": [0.8, 1.0],
    "torques": [1.0, 5.0],
    "configurations": ["SIN", "TDM"],
    "revs": 1,
}
BIN = Path(sys.executable).parent


class Cluster:
    """A scheduler and workers as subprocesses (one thread each, no nanny: a SIGKILL ends
    the worker itself), stopped by pid."""

    def __init__(self, port: int | None = None) -> None:
        self.port = port or free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.env = {
            **os.environ,
            **jobs_dask.WORKER_ENV,
            "PYTHONPATH": str(ROOT),
            "DASK_DISTRIBUTED__WORKER__DAEMON": "False",
        }
        self.scheduler: subprocess.Popen | None = None
        self.workers: list[subprocess.Popen] = []

    def _spawn(self, args: list[str]) -> subprocess.Popen:
        return subprocess.Popen(
            [str(BIN / "dask"), *args],
            env=self.env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )

    def start(self, n_workers: int) -> Cluster:
        self.scheduler = self._spawn(
            [
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                str(self.port),
                "--dashboard-address",
                ":0",
                "--no-show",
            ]
        )
        for _ in range(n_workers):
            self.workers.append(
                self._spawn(
                    [
                        "worker",
                        self.address,
                        "--nthreads",
                        "1",
                        "--no-nanny",
                        "--host",
                        "127.0.0.1",
                        "--no-dashboard",
                    ]
                )
            )
        self.wait_workers(n_workers)
        return self

    def wait_workers(self, n: int, timeout: float = 60.0) -> None:
        from distributed import Client

        deadline = time.monotonic() + timeout
        while True:
            try:
                with Client(self.address, timeout=5) as c:
                    c.wait_for_workers(n, timeout=max(1.0, deadline - time.monotonic()))
                return
            except (OSError, TimeoutError):
                if time.monotonic() > deadline:
                    raise

    def kill(self, proc: subprocess.Popen) -> None:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)

    def stop(self) -> None:
        for p in [*self.workers, self.scheduler]:
            if p is not None and p.poll() is None:
                os.kill(p.pid, signal.SIGTERM)
        for p in [*self.workers, self.scheduler]:
            if p is None:
                continue
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.kill(p)


@pytest.fixture(scope="module")
def cluster():
    c = Cluster().start(2)
    yield c
    c.stop()


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    """The reference: the same jobs on the local pool."""
    settings = make_settings(tmp_path_factory.mktemp("local") / "data")
    with TestClient(create_app(settings)) as c:
        yield {
            "campaign": run(c, "campaign", CAMPAIGN, seed=3),
            "tolerance": run(c, "tolerance", TOLERANCE, seed=12345),
        }


@pytest.fixture(scope="module")
def dask_client(cluster, tmp_path_factory):
    settings = make_settings(
        tmp_path_factory.mktemp("dask") / "data", dask_scheduler=cluster.address
    )
    with TestClient(create_app(settings)) as c:
        yield c


@pytest.fixture(scope="module")
def dask_campaign(dask_client):
    """The campaign on the cluster, with every progress report the API process received
    from the job's task (``(percent, message)`` in order)."""
    seen: list[tuple[float, str]] = []
    write = jobs_dask.write_progress

    def record(path, **fields):
        seen.append((float(fields["progress"]), str(fields["message"])))
        write(path, **fields)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(jobs_dask, "write_progress", record)
        res = run(dask_client, "campaign", CAMPAIGN, seed=3)
    return res, seen


def run(client, kind: str, params: dict, *, seed: int, timeout: float = 240) -> dict:
    r = client.post(f"{API}/jobs", json={"kind": kind, "params": params, "seed": seed})
    assert r.status_code == 201, r.text
    job = wait_job(client, r.json()["id"], timeout=timeout)
    return result(client, job)


def result(client, job: dict) -> dict:
    res = client.get(f"{API}/results/{job['id']}").json() if job["state"] == "succeeded" else {}
    return {
        "job": job,
        "metrics": {k: v for k, v in res.get("metrics", {}).items() if k != "wall_s"},
        "arrays": {
            a["name"]: a["sha256"] for a in res.get("artifacts", []) if a["name"].endswith(".npy")
        },
    }


def same(a: dict, b: dict) -> None:
    assert a["job"]["state"] == b["job"]["state"] == "succeeded", (a["job"], b["job"])
    assert a["arrays"] and a["arrays"] == b["arrays"]  # every .npy byte for byte
    assert a["metrics"] and a["metrics"] == b["metrics"]  # every metric exactly


def test_campaign_and_tolerance_on_dask_equal_the_local_pool_bit_for_bit(
    local, dask_client, dask_campaign, cluster
):
    assert dask_client.get(f"{API}/health").json()["executor"] == "dask"
    same(dask_campaign[0], local["campaign"])
    same(run(dask_client, "tolerance", TOLERANCE, seed=12345), local["tolerance"])
    # the pieces spread over both workers, each compiled the rig kernel once for all its
    # tasks (numba keeps it per process), and each runs with Dask's malloc trim threshold
    from distributed import Client

    with Client(cluster.address, timeout=10) as c:
        states = c.run(jobs_dask.worker_state)
    assert len(states) == 2
    for st in states.values():
        assert st["compiled"]["simulate_batch"] == 1, st
        assert st["env"]["MALLOC_TRIM_THRESHOLD_"] == "65536"


def test_a_campaign_job_on_dask_counts_its_finished_rig_runs(dask_campaign):
    """The campaign's progress counts finished rig runs over the whole campaign (2
    open-circuit runs, 8 injection tables, 2 stages x 2 configurations x 4 set-points:
    26), one task per run: the counts seen rise one task at a time, never go back, take
    more distinct values than there are series (4), and the job ends at 100 %."""
    res, seen = dask_campaign
    assert res["job"]["state"] == "succeeded" and res["job"]["progress"] == 100.0
    counts = [
        (int(m[1]), int(m[2])) for _, msg in seen if (m := re.search(r"rig run (\d+)/(\d+)", msg))
    ]
    assert counts and {n for _, n in counts} == {26}, seen
    ks = [k for k, _ in counts]
    assert ks == sorted(ks) and ks[-1] > 18, ks  # into the calibrated series
    assert len(set(ks)) > 4, ks
    percents = [p for p, _ in seen]
    assert percents == sorted(percents), percents


def test_cancelling_a_job_cancels_its_tasks(dask_client, cluster):
    from distributed import Client

    r = dask_client.post(
        f"{API}/jobs", json={"kind": "tolerance", "params": {**TOLERANCE, "draws": 40}}
    )
    job_id = r.json()["id"]
    wait_job(dask_client, job_id, timeout=120, states=("running",))
    assert dask_client.post(f"{API}/jobs/{job_id}/cancel").status_code == 202
    job = wait_job(dask_client, job_id, timeout=60)
    assert job["state"] == "cancelled", job
    # nothing of the job is left on the cluster: its task and its pieces are gone
    with Client(cluster.address, timeout=10) as c:
        deadline = time.monotonic() + 30
        while (left := sum(len(v) for v in c.processing().values())) > 0:
            assert time.monotonic() < deadline, f"{left} task(s) still running"
            time.sleep(0.1)


def test_a_worker_killed_mid_job_reruns_its_tasks_and_the_result_is_unchanged(
    local, dask_client, cluster
):
    r = dask_client.post(
        f"{API}/jobs", json={"kind": "tolerance", "params": TOLERANCE, "seed": 12345}
    )
    job_id = r.json()["id"]
    # a piece finished: the job is running with tasks on both workers
    deadline = time.monotonic() + 120
    while dask_client.get(f"{API}/jobs/{job_id}").json()["progress"] <= 0:
        assert time.monotonic() < deadline, "the job did not start"
        time.sleep(0.05)
    cluster.kill(cluster.workers[1])  # SIGKILL
    job = wait_job(dask_client, job_id, timeout=240)
    same(result(dask_client, job), local["tolerance"])


def test_the_scheduler_lost_fails_the_job_clearly_and_it_can_be_resubmitted(
    local, dask_client, cluster
):
    r = dask_client.post(f"{API}/jobs", json={"kind": "campaign", "params": CAMPAIGN, "seed": 3})
    job_id = r.json()["id"]
    wait_job(dask_client, job_id, timeout=120, states=("running",))
    cluster.kill(cluster.scheduler)
    job = wait_job(dask_client, job_id, timeout=60)
    assert job["state"] == "failed"
    assert "connection to the Dask scheduler" in job["error"] and "resubmit" in job["error"]
    # a scheduler and a worker back on the same address: the same job again succeeds
    cluster.stop()
    again = Cluster(cluster.port).start(1)
    try:
        same(run(dask_client, "campaign", CAMPAIGN, seed=3), local["campaign"])
    finally:
        again.stop()


def test_the_dask_settings_are_checked():
    """A scheduler address is tcp:// or tls:// with a port; a scheduler and a local cluster
    together are refused (one executor)."""
    from pydantic import ValidationError

    from ripplelab.server.config import Settings

    assert Settings(dask_scheduler="tcp://10.0.0.5:8786").dask_scheduler == "tcp://10.0.0.5:8786"
    for bad in ("10.0.0.5:8786", "tcp://host", "http://host:8786", "tcp://host:port"):
        with pytest.raises(ValidationError):
            Settings(dask_scheduler=bad)
    with pytest.raises(ValidationError, match="not both"):
        Settings(dask_scheduler="tcp://127.0.0.1:8786", dask_local=2)
