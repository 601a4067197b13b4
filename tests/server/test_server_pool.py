"""The process pool when a worker process dies: only that job fails, the others finish.

A worker that dies breaks a ``concurrent.futures`` process pool, and the pool terminates
every other worker with it. The manager rebuilds the pool, fails the job whose worker
died (its exit code says so) and reruns the jobs the pool took down with it, with their
stored seeds, so their results are those of an undisturbed run.
"""

from __future__ import annotations

import json
import os
import signal
import time

import numpy as np
import pytest
from fastapi.testclient import TestClient
from numpy.testing import assert_allclose
from srvkit import API, make_settings, submit, wait_job

from ripplelab.server.main import create_app


@pytest.fixture
def pool(tmp_path):
    s = make_settings(tmp_path / "pdata", executor="process", workers=2)
    with TestClient(create_app(s)) as c:
        yield c, s


def _worker_pid(settings, job: dict, timeout: float = 120.0) -> int:
    """The pid of the pool process running ``job`` (from its progress file)."""
    path = settings.jobs_dir / str(job["id"]) / str(job["attempt"]) / "progress.json"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            return int(json.loads(path.read_text())["pid"])
        except (OSError, ValueError, KeyError):
            time.sleep(0.05)
    raise AssertionError(f"job {job['id']} never reported progress")


def _noise_mean(c, job_id: int, seed: int, n: int) -> None:
    """The job's result is that of its seed (selftest: mean of seeded normal noise)."""
    res = c.get(f"{API}/results/{job_id}").json()
    assert_allclose(res["metrics"]["mean"], np.random.default_rng(seed).normal(size=n).mean())


def test_a_job_that_exits_its_worker_fails_alone_and_the_running_one_finishes(pool):
    c, _ = pool
    long = submit(c, params={"n": 50, "duration_s": 12.0, "steps": 120}, seed=3)
    wait_job(c, long["id"], timeout=120, states=("running",))
    crash = submit(c, params={"duration_s": 0.5, "steps": 2, "crash": True})
    done = wait_job(c, crash["id"], timeout=120)
    # the crash broke the pool while the other job ran (else this test proves nothing)
    assert c.get(f"{API}/jobs/{long['id']}").json()["state"] == "running"
    other = wait_job(c, long["id"], timeout=120)
    assert other["state"] == "succeeded", other  # rerun in the rebuilt pool
    assert other["attempt"] == long["attempt"]
    _noise_mean(c, long["id"], seed=3, n=50)
    assert done["state"] == "failed" and "died" in done["message"]
    assert "exited with code 70" in done["error"]  # selftest's os._exit(70)
    after = [submit(c, params={"n": 3}) for _ in range(2)]
    assert [wait_job(c, j["id"], timeout=120)["state"] for j in after] == ["succeeded"] * 2


def test_a_sigkilled_worker_fails_its_job_only(pool):
    c, settings = pool
    victim = submit(c, params={"duration_s": 60.0, "steps": 600})
    other = submit(c, params={"n": 20, "duration_s": 8.0, "steps": 80}, seed=9)
    for j in (victim, other):
        wait_job(c, j["id"], timeout=120, states=("running",))
    pid = _worker_pid(settings, victim)
    assert pid != os.getpid()
    os.kill(pid, signal.SIGKILL)
    assert c.get(f"{API}/jobs/{other['id']}").json()["state"] == "running"
    done = wait_job(c, victim["id"], timeout=60)
    finished = wait_job(c, other["id"], timeout=120)
    assert finished["state"] == "succeeded", finished
    assert done["state"] == "failed" and "signal 9" in done["error"], done
    _noise_mean(c, other["id"], seed=9, n=20)


class _Reaped:
    """A pool process that has ended (its sentinel is ready) but whose exit code another
    thread stores only a moment later, as when two threads reap one child."""

    def __init__(self, code: int, after_s: float) -> None:
        r, w = os.pipe()
        os.close(w)  # a closed pipe reads at once: the process has ended
        self.sentinel = r
        self._code, self._at = code, time.monotonic() + after_s

    @property
    def exitcode(self):
        return self._code if time.monotonic() >= self._at else None


def test_an_ended_worker_s_exit_code_is_awaited_not_taken_as_running():
    from ripplelab.server.jobs.pool import exit_code

    dead = _Reaped(-signal.SIGKILL, after_s=0.1)
    try:
        assert exit_code(dead) == -signal.SIGKILL  # not None: its job is not innocent
    finally:
        os.close(dead.sentinel)
    r, w = os.pipe()  # a sentinel not ready: the process still runs

    class _Running:
        sentinel = r
        exitcode = None

    try:
        t0 = time.monotonic()
        assert exit_code(_Running()) is None
        assert time.monotonic() - t0 < 0.5
    finally:
        os.close(r)
        os.close(w)
