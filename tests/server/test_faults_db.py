"""Database faults: PostgreSQL stopped and started mid-job, SQLite locked beyond its busy
timeout. Nothing is lost, nothing stays stuck, and every client is told what is wrong.

The outages are real: the PostgreSQL 15 of this module (:mod:`pgkit`) is stopped with
``pg_ctl stop -m fast`` (its connections closed, as in an operator's restart) and started
again on the same port; the SQLite file is locked by another connection holding
``BEGIN EXCLUSIVE``. A job is held at a point of its progress (:class:`Held`) so that the
outage begins where the test says: before the job's first report (its row queued) or in
the middle of its run (its row running), and the job then ends during the outage.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import socket
import sqlite3
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pgkit
import pytest
from fastapi.testclient import TestClient
from srvkit import API, FINAL, ROOT, ThreadedUvicorn, make_settings

from ripplelab.server import crud
from ripplelab.server.db import write_session
from ripplelab.server.jobs.kinds import get_kind
from ripplelab.server.jobs.worker import ProgressReporter, Task, execute
from ripplelab.server.main import create_app

CAMPAIGN = {
    "speeds_hz": [0.5, 1.0],
    "torques": [1.0, 3.0],
    "configurations": ["SIN", "TDM"],
    "revs": 1,
    "induced": False,
}
"""A real campaign, small: 2 speeds x 2 set-points, SIN and TDM, one revolution."""
TIMING = ("wall_s",)
"""The campaign's metrics that measure the computer, not the motor."""
SELFTEST = {"n": 500, "steps": 4}


# ----------------------------------------------------------------------------------------
# Holding a job at a point of its run


class Held:
    """Where jobs stop until the test lets them go: ``{(seed, attempt): fraction}``,
    ``None`` for before the job starts (no progress report, its row stays queued); given
    before the job is submitted (it may start at once)."""

    def __init__(self) -> None:
        self.points: dict[tuple[int, int], float | None] = {}
        self.reached: dict[tuple[int, int], threading.Event] = {}
        self.go = threading.Event()

    def hold(self, seed: int, attempt: int = 1, at: float | None = None) -> threading.Event:
        """Hold the ``attempt`` of the job of ``seed`` at progress ``at``; the event is set
        once it is there."""
        self.points[(seed, attempt)] = at
        return self.reached.setdefault((seed, attempt), threading.Event())

    def run(self, task: Task):
        key = (task.seed, task.attempt)
        if key in self.points and self.points[key] is None:
            self.reached[key].set()
            self.go.wait(60)
        return execute(task, progress=_Reporter(task, self))


class _Reporter(ProgressReporter):
    """A worker's progress reporter that writes every report and stops at the held point."""

    def __init__(self, task: Task, held: Held) -> None:
        super().__init__(task, min_interval_s=0.0)
        self.held = held

    def __call__(self, fraction: float, message: str = "") -> None:
        super().__call__(fraction, message)
        key = (self.task.seed, self.task.attempt)
        at = self.held.points.get(key)
        if at is not None and fraction >= at and not self.held.go.is_set():
            self.held.reached[key].set()
            self.held.go.wait(60)


def held_pool(held: Held, workers: int = 2):
    """An executor factory whose pool runs each attempt through ``held``."""

    class HeldPool(ThreadPoolExecutor):
        def submit(self, fn, /, *args, **kwargs):
            if fn is execute:
                return super().submit(held.run, *args)
            return super().submit(fn, *args, **kwargs)

    return lambda: HeldPool(workers, thread_name_prefix="job")


# ----------------------------------------------------------------------------------------
# The outages


@pytest.fixture(scope="module")
def pg() -> Iterator[pgkit.PostgresServer]:
    """A PostgreSQL 15 cluster of this module's own, so that stopping it disturbs no
    other test."""
    reason = pgkit.skip_reason()
    if reason:
        pytest.skip(reason)
    server = pgkit.PostgresServer().start()
    yield server
    server.stop()


class Outage:
    """The database made unavailable and available again: PostgreSQL stopped and
    started, or the SQLite file locked by another connection and released."""

    def __init__(self, backend: str, pg: pgkit.PostgresServer | None, db_path: Path) -> None:
        self.backend = backend
        self.pg = pg
        self.db_path = db_path
        self._lock: sqlite3.Connection | None = None

    def begin(self) -> None:
        if self.pg is not None:
            self.pg.pause()
        else:
            self._lock = sqlite3.connect(self.db_path, timeout=10, isolation_level=None)
            self._lock.execute("BEGIN EXCLUSIVE")

    def end(self) -> None:
        if self.pg is not None:
            if not self.pg.running():
                self.pg.resume()
        elif self._lock is not None:
            self._lock.execute("ROLLBACK")
            self._lock.close()
            self._lock = None


@pytest.fixture(params=["postgresql", "sqlite"])
def backend(request) -> str:
    return request.param


@pytest.fixture
def held() -> Iterator[Held]:
    h = Held()
    yield h
    h.go.set()  # never leave a job thread waiting


def start_app(tmp_path: Path, backend: str, held: Held, request, **kw):
    """A client of a server on ``backend`` whose pool holds jobs as ``held`` says, and the
    outage of its database (ended when the test ends, whatever happened)."""
    pg = request.getfixturevalue("pg") if backend == "postgresql" else None
    url = pg.create_database() if pg is not None else None
    settings = make_settings(
        tmp_path / "data", database_url=url, busy_timeout_ms=200, lease_s=1.0, **kw
    )
    outage = Outage(backend, pg, settings.db_path)
    client = TestClient(create_app(settings, executor_factory=held_pool(held)))
    client.__enter__()
    request.addfinalizer(lambda: client.__exit__(None, None, None))  # the last of these
    request.addfinalizer(outage.end)
    request.addfinalizer(held.go.set)
    return client, outage, settings


# ----------------------------------------------------------------------------------------
# What a client sees


def submit(client, kind: str, params: dict, seed: int) -> int:
    r = client.post(f"{API}/jobs", json={"kind": kind, "params": params, "seed": seed})
    assert r.status_code == 201, r.text
    return r.json()["id"]


def wait_job(client, job_id: int, states=FINAL, timeout: float = 60.0) -> dict:
    """Poll a job until it reaches one of ``states``, through 503s while the database is
    unavailable."""
    deadline = time.monotonic() + timeout
    while True:
        r = client.get(f"{API}/jobs/{job_id}")
        if r.status_code == 200 and r.json()["state"] in states:
            return r.json()
        assert r.status_code in (200, 503), r.text
        if time.monotonic() > deadline:
            raise AssertionError(f"job {job_id}: {r.status_code} {r.text[:300]}")
        time.sleep(0.05)


def wait_for(check, what: str, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not check():
        if time.monotonic() > deadline:
            raise AssertionError(f"still not {what} after {timeout} s")
        time.sleep(0.05)


def assert_unavailable(r, locked: bool = False) -> None:
    """A 503 in JSON naming the cause, with Retry-After."""
    assert r.status_code == 503, (r.status_code, r.text[:300])
    assert r.headers["content-type"].startswith("application/json")
    detail = r.json()["detail"]
    assert detail.startswith("the database is unavailable: ") and detail.endswith("retry later")
    assert int(r.headers["Retry-After"]) >= 1
    if locked:
        assert "database is locked" in detail


def assert_health_unavailable(client) -> None:
    r = client.get(f"{API}/health")
    assert r.status_code == 503, r.text
    body = r.json()
    assert (body["status"], body["database"]) == ("unavailable", "unavailable")
    assert body["detail"] and int(r.headers["Retry-After"]) >= 1


def assert_health_ok(client, backend: str) -> None:
    r = client.get(f"{API}/health")
    assert r.status_code == 200, r.text
    assert (r.json()["status"], r.json()["database"]) == ("ok", backend)
    assert "detail" not in r.json()


def outputs(settings, job_id: int, attempt: int) -> Path:
    """The summary the worker writes last of an attempt's files."""
    return settings.artifacts_dir / "jobs" / str(job_id) / str(attempt) / "summary.json"


def attempt_files(settings, job_id: int, attempt: int) -> dict[str, str]:
    """``{name: sha256}`` of the files in an attempt's artifact directory."""
    folder = outputs(settings, job_id, attempt).parent
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.iterdir()}


def stored_files(res: dict) -> dict[str, str]:
    """``{name: sha256}`` of a result's artifact rows."""
    return {a["name"]: a["sha256"] for a in res["artifacts"]}


def result(client, job_id: int) -> dict:
    r = client.get(f"{API}/results/{job_id}")
    assert r.status_code == 200, r.text
    return r.json()


# ----------------------------------------------------------------------------------------
# The tests


@pytest.mark.parametrize("where", ["queued", "running"])
def test_campaign_ending_during_a_postgres_restart_is_recorded_with_the_undisturbed_metrics(
    tmp_path, held, request, where
):
    """PostgreSQL stops while a campaign is queued (no report written) or running (its
    row at some per cent), the campaign ends while it is down, and PostgreSQL starts
    again: the campaign succeeds at attempt 1 with the metrics of the same campaign run
    undisturbed (same seed), one calibration each; meanwhile every request is a 503 in
    JSON with Retry-After and the health check says unavailable, then ok, with no
    restart of the server."""
    client, outage, settings = start_app(tmp_path, "postgresql", held, request)
    quiet = wait_job(client, submit(client, "campaign", CAMPAIGN, seed=11))
    assert quiet["state"] == "succeeded", quiet

    reached = held.hold(11, at=None if where == "queued" else 0.3)
    job_id = submit(client, "campaign", CAMPAIGN, seed=11)
    assert reached.wait(60)
    if where == "running":
        wait_for(lambda: wait_job(client, job_id, states=("running",))["progress"] > 20, "20 %")
    assert wait_job(client, job_id, states=("queued", "running"))["state"] == where
    outage.begin()
    assert_unavailable(client.get(f"{API}/jobs/{job_id}"))
    assert_unavailable(client.get(f"{API}/results", params={"job_id": job_id}))
    assert_unavailable(client.post(f"{API}/jobs", json={"kind": "selftest", "params": {}}))
    assert_health_unavailable(client)
    held.go.set()
    wait_for(outputs(settings, job_id, 1).exists, "written by the worker")
    outage.end()

    job = wait_job(client, job_id)
    assert (job["state"], job["attempt"], job["progress"]) == ("succeeded", 1, 100.0), job
    assert_health_ok(client, "postgresql")
    got, want = result(client, job_id)["metrics"], result(client, quiet["id"])["metrics"]
    assert {k: v for k, v in got.items() if k not in TIMING} == {
        k: v for k, v in want.items() if k not in TIMING
    }
    assert len(got) > 10
    cals = client.get(f"{API}/calibrations").json()
    assert cals["count"] == 2


def test_requests_during_an_outage_are_503s_in_json_with_retry_after_then_served_again(
    tmp_path, held, request, backend
):
    """Every route that reads or writes the database answers 503, a JSON body naming
    the cause and Retry-After, while PostgreSQL is stopped; on SQLite the writes do
    while another connection holds the lock beyond the busy timeout (WAL readers go on
    reading). When the database is back the same requests are answered, on the pool's
    own new connections."""
    client, outage, _ = start_app(tmp_path, backend, held, request)
    job_id = submit(client, "selftest", SELFTEST, seed=3)
    wait_job(client, job_id)
    motor = client.post(f"{API}/motors", json={"preset": "cdu"})
    assert motor.status_code == 201, motor.text
    reads = [
        f"{API}/jobs/{job_id}",
        f"{API}/jobs?state=failed",
        f"{API}/results?job_id={job_id}",
        f"{API}/results/{job_id}",
        f"{API}/motors",
        f"{API}/calibrations",
        f"{API}/artifacts",
    ]
    writes = [
        (f"{API}/jobs", {"kind": "selftest", "params": {}}),
        (f"{API}/motors", {"preset": "cdu"}),
    ]
    outage.begin()
    locked = backend == "sqlite"
    for path in reads:
        r = client.get(path)
        if locked:
            assert r.status_code == 200, (path, r.text[:200])  # WAL: readers never wait
        else:
            assert_unavailable(r)
    for path, body in writes:
        assert_unavailable(client.post(path, json=body), locked=locked)
    assert_health_unavailable(client)
    outage.end()

    for path in reads:
        assert client.get(path).status_code == 200, path
    for path, body in writes:
        assert client.post(path, json=body).status_code == 201, path
    assert_health_ok(client, backend)


def test_job_ending_while_the_database_is_out_is_recorded_when_it_is_back(
    tmp_path, held, request, backend
):
    """A job that ends while PostgreSQL is stopped, or while SQLite is locked beyond its
    busy timeout, is recorded once the database is back: succeeded at attempt 1, with the
    metrics of an undisturbed run of the same seed and its own attempt's files."""
    client, outage, settings = start_app(tmp_path, backend, held, request)
    quiet = wait_job(client, submit(client, "selftest", SELFTEST, seed=5))
    reached = held.hold(5, at=0.5)
    job_id = submit(client, "selftest", SELFTEST, seed=5)
    assert reached.wait(60)
    wait_job(client, job_id, states=("running",))
    outage.begin()
    held.go.set()
    wait_for(outputs(settings, job_id, 1).exists, "written by the worker")
    time.sleep(0.5)  # the monitor tries to record it meanwhile
    assert client.app.state.manager.active_ids() == [job_id]
    outage.end()

    job = wait_job(client, job_id)
    assert (job["state"], job["attempt"]) == ("succeeded", 1), job
    res = result(client, job_id)
    assert res["metrics"] == result(client, quiet["id"])["metrics"]
    assert stored_files(res) == attempt_files(settings, job_id, 1)


def test_outage_longer_than_the_retry_bound_requeues_the_job_to_succeed_at_attempt_2(
    tmp_path, held, request, backend
):
    """With RIPPLELAB_RECORD_RETRY_S = 0.3 s and the database out for longer, the server
    gives the ended job up (its files deleted) and, once the database is back, requeues
    it as after a crash: it runs again and succeeds at attempt 2, with the same metrics;
    it is never left running with no one running it."""
    client, outage, settings = start_app(tmp_path, backend, held, request, record_retry_s=0.3)
    quiet = wait_job(client, submit(client, "selftest", SELFTEST, seed=9))
    reached = held.hold(9, at=0.5)
    job_id = submit(client, "selftest", SELFTEST, seed=9)
    assert reached.wait(60)
    wait_job(client, job_id, states=("running",))
    outage.begin()
    held.go.set()
    manager = client.app.state.manager
    wait_for(lambda: manager.active_ids() == [], "given up")
    assert not outputs(settings, job_id, 1).parent.exists()  # attempt 1's files deleted
    outage.end()

    job = wait_job(client, job_id)
    assert (job["state"], job["attempt"]) == ("succeeded", 2), job
    res = result(client, job_id)
    assert res["metrics"] == result(client, quiet["id"])["metrics"]
    assert stored_files(res) == attempt_files(settings, job_id, 2)
    assert not outputs(settings, job_id, 1).parent.exists()


def test_job_whose_claim_fails_at_submission_runs_when_the_database_is_back(
    tmp_path, held, request, backend
):
    """A job row inserted just before the database went away, whose claim then fails,
    stays queued (the submission answers as usual) and is claimed and run when the
    database is back, at attempt 1."""
    client, outage, _ = start_app(tmp_path, backend, held, request)
    manager = client.app.state.manager
    lease_due = manager._claims.lease_due
    manager._claims.lease_due = lambda: False  # the monitor takes up no queued job meanwhile
    params = get_kind("selftest").params.model_validate(SELFTEST).model_dump(mode="json")
    with write_session(client.app.state.engine) as session:  # as the route inserts it
        job, _ = crud.create_job(
            session=session, kind="selftest", params=params, seed=4, idempotency_key=None
        )
    outage.begin()
    manager.submit(job.id)  # the route's call: never raises for an unavailable database
    assert manager.active_ids() == []
    outage.end()
    assert client.get(f"{API}/jobs/{job.id}").json()["state"] == "queued"
    manager._claims.lease_due = lease_due
    done = wait_job(client, job.id)
    assert (done["state"], done["attempt"]) == ("succeeded", 1), done


@pytest.mark.filterwarnings("ignore::pytest.PytestUnhandledThreadExceptionWarning")
def test_server_whose_job_monitor_stopped_gives_its_jobs_to_another_server(
    tmp_path, held, request, monkeypatch
):
    """Only the job monitor renews a server's lease: a server whose monitor thread ended
    says so on its health check (503), and its lease ages, so another server on the
    PostgreSQL (on another host) requeues its running job and runs it to success at
    attempt 2."""
    client, _, settings = start_app(tmp_path, "postgresql", held, request)
    manager = client.app.state.manager
    reached = held.hold(6, at=0.5)
    job_id = submit(client, "selftest", SELFTEST, seed=6)
    assert reached.wait(60)
    wait_job(client, job_id, states=("running",))

    def end_monitor(events):
        raise SystemExit  # an end of the thread that the monitor's own guard lets through

    manager._tick = end_monitor
    wait_for(lambda: not manager.monitoring(), "stopped")
    r = client.get(f"{API}/health")
    assert r.status_code == 503 and "job monitor" in r.json()["detail"], r.text
    assert r.json()["database"] == "postgresql" and "Retry-After" not in r.headers

    # another server, on another host (so only its lease can say this one is dead)
    monkeypatch.setattr(socket, "gethostname", lambda: "another-host")
    other = make_settings(
        tmp_path / "data", database_url=settings.database_url, lease_s=1.0, workers=1
    )
    with TestClient(create_app(other)) as second:
        job = wait_job(second, job_id)
        assert (job["state"], job["attempt"]) == ("succeeded", 2), job


def healthcheck_command() -> list[str]:
    """The image's HEALTHCHECK command (the Dockerfile's ``CMD [...]`` after it), run by
    this interpreter."""
    text = (ROOT / "Dockerfile").read_text()
    found = re.search(r"^HEALTHCHECK .*\\\n\s+CMD (\[.*\])$", text, re.MULTILINE)
    assert found, "the Dockerfile has no HEALTHCHECK ... CMD [...]"
    cmd = json.loads(found[1])
    assert cmd[0] == "python"
    return [sys.executable, *cmd[1:]]


def test_the_image_health_check_fails_while_the_database_is_unavailable(tmp_path, request):
    """The container's health check (the image's HEALTHCHECK, which compose uses too)
    passes on the 200 of a server whose database answers, and fails on its 503 while
    SQLite is locked beyond the busy timeout, then passes again."""
    settings = make_settings(tmp_path / "data", busy_timeout_ms=200)
    outage = Outage("sqlite", None, settings.db_path)
    request.addfinalizer(outage.end)
    cmd = healthcheck_command()
    with ThreadedUvicorn(create_app(settings)) as server:
        env = {**os.environ, "RIPPLELAB_PORT": str(server.port)}

        def check() -> int:
            return subprocess.run(cmd, env=env, capture_output=True, timeout=30).returncode

        assert check() == 0
        outage.begin()
        assert check() != 0
        outage.end()
        assert check() == 0
