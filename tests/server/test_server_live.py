"""Reliability against real uvicorn processes: SIGKILL and restart, concurrent clients.

Both run on SQLite and on PostgreSQL (``db_live_server``)."""

from __future__ import annotations

import json
import os
import random
import threading
import time
from collections import defaultdict

import httpx
from srvkit import API, wait_job


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is dead too
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except OSError:
        return False


def _result(c: httpx.Client, job_id: int) -> tuple[dict, dict]:
    res = c.get(f"{API}/results/{job_id}").json()
    return res["metrics"], {a["name"]: a["sha256"] for a in res["artifacts"]}


def test_jobs_left_by_a_sigkilled_server_rerun_to_the_same_result(db_live_server):
    server = db_live_server(workers=1).start()
    params = {"n": 5000, "duration_s": 4.0, "steps": 40}
    with httpx.Client(base_url=server.url, timeout=30) as c:
        running = c.post(f"{API}/jobs", json={"kind": "selftest", "params": params, "seed": 1234})
        queued = c.post(f"{API}/jobs", json={"kind": "selftest", "params": {"n": 10}, "seed": 99})
        running, queued = running.json(), queued.json()
        job = wait_job(c, running["id"], states=("running",))
        deadline = time.monotonic() + 20
        while job["progress"] < 10 and time.monotonic() < deadline:
            time.sleep(0.05)
            job = c.get(f"{API}/jobs/{running['id']}").json()
        assert job["state"] == "running" and job["progress"] >= 10
        assert c.get(f"{API}/jobs/{queued['id']}").json()["state"] == "queued"
        progress_file = server.data_dir / "jobs" / str(running["id"]) / "1" / "progress.json"
        worker_pid = json.loads(progress_file.read_text())["pid"]

    server.kill()
    deadline = time.monotonic() + 10
    while _alive(worker_pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _alive(worker_pid), "the pool worker outlived the killed server"

    server.start()
    with httpx.Client(base_url=server.url, timeout=30) as c:
        first = wait_job(c, running["id"], timeout=60)
        second = wait_job(c, queued["id"], timeout=60)
        assert (first["state"], second["state"]) == ("succeeded", "succeeded")
        assert first["attempt"] == 2 and first["seed"] == 1234
        # the same run, uninterrupted, gives the same metrics and the same bytes
        fresh = c.post(f"{API}/jobs", json={"kind": "selftest", "params": params, "seed": 1234})
        fresh = wait_job(c, fresh.json()["id"], timeout=60)
        assert fresh["state"] == "succeeded" and fresh["attempt"] == 1
        m1, f1 = _result(c, first["id"])
        m2, f2 = _result(c, fresh["id"])
        assert m1 == m2 and f1["noise.npy"] == f2["noise.npy"]
        # nothing of the killed attempt is left on disk
        attempts = sorted(
            p.name for p in (server.data_dir / "artifacts/jobs" / str(first["id"])).iterdir()
        )
        assert attempts == ["2"]
    server.stop()


def test_200_concurrent_submissions_from_20_clients_give_exactly_one_job_each(db_live_server):
    server = db_live_server(workers=2).start()
    keys = [f"sub-{i:03d}" for i in range(200)]
    rng = random.Random(5)
    plans = []
    for c in range(20):
        mine = keys[c * 10 : (c + 1) * 10]
        retries = rng.sample([k for k in keys if k not in mine], 5)  # racing duplicates
        plan = mine + retries
        rng.shuffle(plan)
        plans.append(plan)
    answers: dict[str, list[tuple[int, int]]] = defaultdict(list)
    errors: list[str] = []
    lock = threading.Lock()
    start = threading.Barrier(20)

    busy: list[str] = []

    def post(c: httpx.Client, key: str, body: dict) -> httpx.Response:
        """Submit until answered, as a client should: a 503 (SQLite's write lock held
        beyond the busy timeout on a loaded machine) is sent again with the same key
        after its Retry-After; nothing was written, so the key still makes one job."""
        for _ in range(30):
            r = c.post(f"{API}/jobs", json=body, headers={"Idempotency-Key": key})
            if r.status_code != 503:
                return r
            assert r.json()["detail"].startswith("the database is unavailable")
            with lock:
                busy.append(key)
            time.sleep(float(r.headers["Retry-After"]))
        return r

    def client(plan):
        with httpx.Client(base_url=server.url, timeout=60) as c:
            start.wait()
            for key in plan:
                body = {"kind": "selftest", "params": {"n": 4}, "seed": int(key[-3:])}
                try:
                    r = post(c, key, body)
                except (httpx.HTTPError, AssertionError, KeyError, ValueError) as e:
                    with lock:
                        errors.append(repr(e))
                    continue
                with lock:
                    if r.status_code in (200, 201):
                        answers[key].append((r.status_code, r.json()["id"]))
                    else:
                        errors.append(f"{r.status_code} {r.text}")

    threads = [threading.Thread(target=client, args=(p,)) for p in plans]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []  # no 500, and every 503 was answered on a retry
    print(f"{len(busy)} submission(s) answered 503 and sent again")
    assert sorted(answers) == keys
    for key, got in answers.items():
        assert len({job_id for _, job_id in got}) == 1, (key, got)  # one job per key
        assert [s for s, _ in got].count(201) == 1, (key, got)  # created exactly once
    ids = {got[0][1] for got in answers.values()}
    assert len(ids) == 200
    with httpx.Client(base_url=server.url, timeout=30) as c:
        listed = c.get(f"{API}/jobs", params={"limit": 1000}).json()
        assert listed["count"] == 200
        assert {j["id"] for j in listed["data"]} == ids
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            done = c.get(f"{API}/jobs", params={"state": "succeeded", "limit": 1}).json()
            if done["count"] == 200:
                break
            time.sleep(0.2)
        assert done["count"] == 200
        # none ran twice: every job finished at its first attempt
        runs = c.get(f"{API}/jobs", params={"limit": 1000}).json()["data"]
        assert sorted({j["attempt"] for j in runs}) == [1]
    server.stop()
