"""Two server processes on one PostgreSQL database (job claims, server leases, NOTIFY).

Each selftest run appends ``<seed> <pid> <parent pid>`` to a shared file
(``RIPPLELAB_SELFTEST_RUNS``); the servers run jobs in threads, so the pid is the server's
and the test counts how often, and by which server, every job ran: with two live servers
none runs twice and none is lost, a starting server leaves the other's running jobs alone,
a cancel reaches the server that runs the job, and the jobs of a SIGKILLed server are
rerun by the other.
"""

from __future__ import annotations

import threading
import time
from collections import Counter

import httpx
from srvkit import API, wait_job

LEASE_S = 2.0


def _runs(path) -> list[tuple[int, int, int]]:
    if not path.exists():
        return []
    return [tuple(map(int, line.split())) for line in path.read_text().splitlines()]


def _submit(c: httpx.Client, seed: int, duration_s: float) -> dict:
    r = c.post(
        f"{API}/jobs",
        json={"kind": "selftest", "params": {"n": 16, "duration_s": duration_s}, "seed": seed},
    )
    assert r.status_code == 201, r.text
    return r.json()


def test_two_servers_on_one_postgres_run_every_job_once_and_take_over_a_dead_ones(
    tmp_path, live_server, postgres
):
    url = postgres.create_database("two")
    runs = tmp_path / "runs.txt"
    env = {
        "RIPPLELAB_DATABASE_URL": url,
        "RIPPLELAB_LEASE_S": str(LEASE_S),
        "RIPPLELAB_SELFTEST_RUNS": str(runs),
        "RIPPLELAB_EXECUTOR": "thread",  # a run's pid is its server's
    }
    a = live_server(workers=2, env=env).start()
    ca = httpx.Client(base_url=a.url, timeout=30)
    long_jobs = [_submit(ca, 1000 + k, 60.0) for k in range(2)]
    for j in long_jobs:
        wait_job(ca, j["id"], states=("running",))

    # a second server starting on the database leaves the first one's running jobs alone
    b = live_server(workers=2, env=env).start()
    cb = httpx.Client(base_url=b.url, timeout=30)
    time.sleep(LEASE_S)  # B's monitor has looked for dead servers' jobs by now
    for j in long_jobs:
        now = cb.get(f"{API}/jobs/{j['id']}").json()
        assert (now["state"], now["attempt"]) == ("running", 1), now
    # a cancel sent to B reaches the job A runs
    for j in long_jobs:
        assert cb.post(f"{API}/jobs/{j['id']}/cancel").status_code == 202
    for j in long_jobs:
        assert wait_job(ca, j["id"], timeout=30)["state"] == "cancelled"

    # B's listing follows A's changes (NOTIFY): its ETag changes when A adds a job
    first = cb.get(f"{API}/jobs", params={"limit": 5})
    etag = first.headers["ETag"]
    assert (
        cb.get(f"{API}/jobs", params={"limit": 5}, headers={"If-None-Match": etag}).status_code
        == 304
    )
    extra = _submit(ca, 1999, 0.0)
    deadline = time.monotonic() + 10
    while True:
        r = cb.get(f"{API}/jobs", params={"limit": 5}, headers={"If-None-Match": etag})
        if r.status_code == 200 or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    assert r.status_code == 200 and extra["id"] in [j["id"] for j in r.json()["data"]]

    # 24 short jobs submitted concurrently to both servers
    seeds = list(range(2000, 2024))
    errors: list[str] = []

    def client(mine: list[int], base: str) -> None:
        with httpx.Client(base_url=base, timeout=60) as c:
            for seed in mine:
                try:
                    _submit(c, seed, 0.1)
                except (AssertionError, httpx.HTTPError) as e:
                    errors.append(repr(e))

    threads = [
        threading.Thread(target=client, args=(seeds[k::8], (a.url, b.url)[k % 2])) for k in range(8)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        done = cb.get(f"{API}/jobs", params={"state": "succeeded", "limit": 1000}).json()
        if done["count"] == 25:
            break
        time.sleep(0.2)
    assert done["count"] == 25, done["count"]
    assert {j["attempt"] for j in done["data"]} == {1}
    ran = _runs(runs)
    assert Counter(seed for seed, _, _ in ran) == Counter([1000, 1001, 1999, *seeds])
    assert {server for _, server, _ in ran} == {a.proc.pid, b.proc.pid}  # both did work

    # A dies (SIGKILL) while it runs a job: B sees A's process gone and reruns the job
    doomed = _submit(ca, 3000, 3.0)
    deadline = time.monotonic() + 30
    while True:
        ran = [r for r in _runs(runs) if r[0] == 3000]
        if ran or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    assert ran, "job 3000 did not start"
    killed_on = ran[0][1]
    victim, survivor, cs = (a, b, cb) if killed_on == a.proc.pid else (b, a, ca)
    victim.kill()
    done = wait_job(cs, doomed["id"], timeout=60)
    assert (done["state"], done["attempt"]) == ("succeeded", 2), done
    reruns = [r for r in _runs(runs) if r[0] == 3000]
    assert [r[1] for r in reruns] == [victim.proc.pid, survivor.proc.pid]
    ca.close()
    cb.close()
