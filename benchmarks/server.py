"""Speed of the experiment server, measured against a real ``ripplelab serve`` process, on
SQLite and on PostgreSQL 15 in the same run (one column each).

Prints three figures per store (targets from issue 5; benchmarks, not tests):

- waveform endpoint latency at 4096 encoder states, per method (p50 <= 20 ms);
- job listing latency with 10 000 jobs in the database under 20 concurrent clients
  (p95 <= 50 ms);
- the overhead of a trivial job from submission to succeeded (<= 100 ms), from the
  server's own timestamps and as a polling client sees it.

The server runs on a free loopback port with a temporary data directory and is stopped
(by pid) at the end. The PostgreSQL column runs against a throwaway cluster started from
Debian's packages (tests/server/pgkit.py), or against ``RIPPLELAB_BENCH_DATABASE_URL``
(an empty database) when that is set.
"""

from __future__ import annotations

import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from datetime import UTC, datetime, timedelta
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "server"))
API = "/api/v1"


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(
    data: Path, workers: int = 2, database_url: str | None = None
) -> tuple[subprocess.Popen, str]:
    port = _port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("RIPPLELAB_")}
    env |= {
        "RIPPLELAB_DATA": str(data),
        "RIPPLELAB_WORKERS": str(workers),
        "RIPPLELAB_LOG_LEVEL": "warning",
        "RIPPLELAB_VISER": "false",
        "PYTHONPATH": str(ROOT),
    }
    if database_url:
        env["RIPPLELAB_DATABASE_URL"] = database_url
    proc = subprocess.Popen(
        [sys.executable, "-m", "ripplelab.cli", "serve", "--port", str(port)],
        cwd=str(data.parent),
        env=env,
        stdout=subprocess.DEVNULL,
    )
    url = f"http://127.0.0.1:{port}"
    for _ in range(600):
        try:
            if httpx.get(f"{url}{API}/health", timeout=1).status_code == 200:
                return proc, url
        except httpx.HTTPError:
            time.sleep(0.1)
    proc.kill()
    raise RuntimeError("server did not start")


def stop_server(proc: subprocess.Popen) -> None:
    os.kill(proc.pid, signal.SIGTERM)
    try:
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()


def pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q / 100 * (len(xs) - 1))))]


def bench_waveforms(url: str, repeat: int = 100) -> dict[str, tuple[float, float]]:
    """Waveform endpoint latency per case: ``{case: (p50, p95)}`` in ms."""
    out = {}
    with httpx.Client(base_url=url, timeout=30) as c:
        mid = c.post(f"{API}/motors", json={"preset": "cdu"}).json()["id"]
        for method, star, tables in (
            ("sin", False, True),
            ("mcm", False, True),
            ("fdm", True, True),
            ("tdm", True, True),
            ("plm", True, True),
            ("tdm", True, False),
        ):
            body = {"motor_id": mid, "method": method, "star": star, "tau_ref": 5.0}
            body["tables"] = tables
            c.post(f"{API}/waveforms", json=body).raise_for_status()
            times = []
            for _ in range(repeat):
                t0 = time.perf_counter()
                r = c.post(f"{API}/waveforms", json=body)
                r.content  # noqa: B018  (read the whole body)
                times.append(1e3 * (time.perf_counter() - t0))
                r.raise_for_status()
            label = f"{method}{'*' if star else ''}{'' if tables else ' (no tables)'}"
            out[label] = (statistics.median(times), pct(times, 95))
    return out


def fill_jobs(target: Path | str, n: int = 10_000) -> None:
    """Insert finished jobs with metrics directly into a SQLite file or a database URL
    (a server must not be running)."""
    from ripplelab.server.db import make_engine, upgrade, writing
    from ripplelab.server.models import Job, JobState, Metric

    engine = make_engine(target)
    upgrade(engine)
    t0 = datetime.now(UTC) - timedelta(days=1)
    states = [JobState.succeeded] * 8 + [JobState.failed, JobState.cancelled]
    with writing(engine) as s:
        for i in range(n):
            t = t0 + timedelta(seconds=i)
            job = Job(
                kind="study" if i % 3 else "selftest",
                params={"name": "table-4.2"} if i % 3 else {"n": 10},
                seed=i,
                state=states[i % len(states)],
                progress=100.0,
                message="done",
                created_at=t,
                started_at=t,
                finished_at=t,
                updated_at=t,
            )
            s.add(job)
            if i % 100 == 0:
                s.flush()
        s.flush()
        for job_id in range(1, n + 1, 10):
            s.add(Metric(job_id=job_id, key="pulsating_pct", value=0.1 * job_id))
    engine.dispose()


LIST_QUERIES = (
    {"limit": 100},
    {"limit": 100, "state": "failed"},
    {"limit": 50, "kind": "study", "offset": 5000},
    {"limit": 100, "order": "oldest"},
)


def _list_client(args: tuple[str, int, int, float]) -> list[float]:
    """One client process: ``n`` listing requests back to back from ``start_at`` on."""
    url, k, n, start_at = args
    times = []
    with httpx.Client(base_url=url, timeout=30) as c:
        c.get(f"{API}/jobs", params={"limit": 1})
        time.sleep(max(0.0, start_at - time.time()))
        for i in range(n):
            t0 = time.perf_counter()
            r = c.get(f"{API}/jobs", params=LIST_QUERIES[(i + k) % len(LIST_QUERIES)])
            r.content  # noqa: B018  (read the whole body)
            times.append(1e3 * (time.perf_counter() - t0))
            r.raise_for_status()
    return times


def bench_listing(
    url: str, clients: int = 20, per_client: int = 50, busy: bool = False
) -> tuple[float, float, str]:
    """Closed-loop clients, one process each (so that the load generator's own GIL does
    not queue the requests). With ``busy``, jobs are submitted and run meanwhile, so the
    listing changes all the time and most pages come from the database, not memory."""
    import multiprocessing

    stop = threading.Event()
    submitted = [0]

    def churn() -> None:
        with httpx.Client(base_url=url, timeout=30) as c:
            while not stop.is_set():
                c.post(f"{API}/jobs", json={"kind": "selftest", "params": {"n": 1, "steps": 1}})
                submitted[0] += 1
                time.sleep(0.01)

    churner = threading.Thread(target=churn)
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(clients) as pool:
        start_at = time.time() + 3.0  # every client process is up and connected by then
        if busy:
            churner.start()
        parts = pool.map(_list_client, [(url, k, per_client, start_at) for k in range(clients)])
    stop.set()
    if busy:
        churner.join()
    times = [t for part in parts for t in part]
    with httpx.Client(base_url=url) as c:
        count = c.get(f"{API}/jobs", params={"limit": 1}).json()["count"]
    what = f"{submitted[0]} jobs submitted meanwhile" if busy else "quiet"
    note = f"{count} jobs, {clients} clients, {len(times)} requests, {what}"
    return statistics.median(times), pct(times, 95), note


def bench_trivial_job(url: str, repeat: int = 50) -> dict[str, tuple[float, float]]:
    """Submit to succeeded of a trivial job, ms: the server's timestamps and the client's."""
    server_ms, client_ms = [], []
    with httpx.Client(base_url=url, timeout=30) as c:
        for i in range(repeat + 3):
            t0 = time.perf_counter()
            job = c.post(f"{API}/jobs", json={"kind": "selftest", "params": {"n": 1, "steps": 1}})
            job_id = job.json()["id"]
            while True:
                j = c.get(f"{API}/jobs/{job_id}").json()
                if j["state"] in ("succeeded", "failed", "cancelled"):
                    break
                time.sleep(0.002)
            dt = 1e3 * (time.perf_counter() - t0)
            assert j["state"] == "succeeded", j
            if i < 3:
                continue  # warm-up: workers importing
            created = datetime.fromisoformat(j["created_at"])
            finished = datetime.fromisoformat(j["finished_at"])
            server_ms.append(1e3 * (finished - created).total_seconds())
            client_ms.append(dt)
    return {
        "server": (statistics.median(server_ms), pct(server_ms, 95)),
        "client": (statistics.median(client_ms), pct(client_ms, 95)),
    }


def run_store(name: str, database_url: str | None) -> dict[str, tuple[float, float]]:
    """Every figure on one store: ``{row: (p50, p95)}``, ms."""
    rows: dict[str, tuple[float, float]] = {}
    with tempfile.TemporaryDirectory(prefix="ripplelab-bench-") as tmp:
        data = Path(tmp) / "data"
        data.mkdir()
        print(f"{name}: filling the database with 10 000 jobs ...", flush=True)
        fill_jobs(database_url or data / "ripplelab.sqlite")
        proc, url = start_server(data, database_url=database_url)
        try:
            for case, v in bench_waveforms(url).items():
                rows[f"waveform {case}"] = v
            p50, p95, note = bench_listing(url)
            rows["job listing, quiet"] = (p50, p95)
            print(f"{name}: listing {note}", flush=True)
            p50, p95, note = bench_listing(url, busy=True)
            rows["job listing, busy"] = (p50, p95)
            print(f"{name}: listing {note}", flush=True)
            trivial = bench_trivial_job(url)
            rows["trivial job (server)"] = trivial["server"]
            rows["trivial job (client)"] = trivial["client"]
        finally:
            stop_server(proc)
    return rows


def main() -> None:
    results = {"SQLite": run_store("SQLite", None)}
    url = os.environ.get("RIPPLELAB_BENCH_DATABASE_URL")
    cluster = None
    if not url:
        import pgkit

        cluster = pgkit.PostgresServer().start()
        url = cluster.create_database("bench")
    try:
        results["PostgreSQL 15"] = run_store("PostgreSQL", url)
    finally:
        if cluster is not None:
            cluster.stop()
    names = list(results)
    print()
    print("ms: waveforms at 4096 encoder states (cdu motor, 5 Nm); job listing of up to 100")
    print("of 10 000 jobs under 20 concurrent clients; trivial job from submit to succeeded")
    print(f"  {'':<26}" + "".join(f"{n + ' p50':>18}{n + ' p95':>18}" for n in names))
    for row in results[names[0]]:
        cells = "".join(f"{results[n][row][0]:18.1f}{results[n][row][1]:18.1f}" for n in names)
        print(f"  {row:<26}{cells}")
    print(f"(python {sys.version.split()[0]}, {os.cpu_count()} CPUs)")


if __name__ == "__main__":
    main()
