"""Helpers of the browser tests, the screenshots and the dashboard benchmark.

Debian's chromium driven by Playwright for Python (never a browser download: ``make test``
installs the ``chromium`` package with apt), a real ``ripplelab serve`` on a free loopback
port (``tests/server/srvkit.py``), and a seeding of that server with real results: two rig
runs, a reduced campaign, a tolerance study, a sensitivity sweep, a production line of three
motors, a comparison of the drives' calibrations at two set-points, an on-line PTD run of
eight revolutions and a calibration of uploaded logs.
"""

from __future__ import annotations

import os
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlparse

import httpx
import numpy as np

from ripplelab.server.webapp import PAGES as SERVER_PAGES

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "server"))
from srvkit import API, LiveServer  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]

CHROMIUM_ARGS = [
    # WebGL (plotly's 3D surfaces) through SwiftShader in headless chromium
    "--use-gl=angle",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
]

PAGES = ("", *SERVER_PAGES)
"""The dashboard's pages (``""`` is the home page): the server's, from its job-kind registry."""

CHART_PAGES = {
    "motor",
    "explorer",
    "studies",
    "run",
    "campaign",
    "calibration",
    "sensitivity",
    "production",
    "peers",
    "online",
}
"""Pages that draw charts as soon as they load on a seeded server (the tests' expectation;
``test_web_pages`` checks that each is one of :data:`PAGES`)."""


def page_url(base: str, name: str, seeded: dict[str, int]) -> str:
    """The address of page ``name`` showing seeded results (each other page opens on its
    newest result)."""
    query = {
        "compare": f"?jobs={seeded['rig_tdm']},{seeded['rig_sin']}",
        "campaign": f"?job={seeded['campaign']}",
        "calibration": f"?calibration={seeded['calibration']}",
    }.get(name, "")
    return f"{base}/{name}{query}"


def chromium_path() -> str | None:
    """Debian's chromium executable, or None."""
    return shutil.which("chromium")


def launch(playwright):
    """Headless chromium with WebGL through SwiftShader."""
    exe = chromium_path()
    if exe is None:
        raise RuntimeError("chromium is not installed: `make chromium` installs it with apt")
    return playwright.chromium.launch(executable_path=exe, headless=True, args=CHROMIUM_ARGS)


def is_local(url: str) -> bool:
    """A request the dashboard may make: the loopback server, or data/blob URLs it builds."""
    u = urlparse(url)
    return u.scheme in ("data", "blob", "about") or u.hostname == "127.0.0.1"


# ----------------------------------------------------------------------------------------
# Watching a page


@dataclass
class Watch:
    """What went wrong on a page: console errors, page errors, failed or refused requests,
    and every request outside the server."""

    origin: str
    console: list[str] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)
    http: list[str] = field(default_factory=list)
    outside: list[str] = field(default_factory=list)
    expected_http: set[int] = field(default_factory=set)

    def attach(self, page) -> Watch:
        page.on("console", lambda m: self.console.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: self.errors.append(str(e)))
        page.on("requestfailed", self._failed)
        page.on("request", lambda r: None if is_local(r.url) else self.outside.append(r.url))
        page.on("response", self._response)
        return self

    def _failed(self, r) -> None:
        # the page's own cancellation (the explorer aborts a request its inputs outdated)
        # is no failure of the server or the network
        if r.failure != "net::ERR_ABORTED":
            self.failed.append(f"{r.url}: {r.failure}")

    def _response(self, r) -> None:
        if r.status >= 400 and r.status not in self.expected_http:
            self.http.append(f"{r.status} {r.url}")

    def problems(self) -> list[str]:
        # chromium logs every 4xx answer; an answer the test expects is not a problem
        expected = tuple(f"status of {s} " for s in self.expected_http)
        console = [m for m in self.console if not (expected and any(e in m for e in expected))]
        return [
            *(f"console error: {m}" for m in console),
            *(f"page error: {m}" for m in self.errors),
            *(f"failed request: {m}" for m in self.failed),
            *(f"HTTP {m}" for m in self.http),
            *(f"request outside the server: {m}" for m in self.outside),
        ]


def wait_ready(page, timeout_ms: float = 180_000) -> None:
    """Until the page's first view is drawn (``body[data-ready="1"]``)."""
    page.wait_for_selector("body[data-ready='1']", timeout=timeout_ms, state="attached")


DRAW_ALL = """async () => {
  const cards = Array.from(document.querySelectorAll('.card'))
    .filter(c => c.querySelector('.chart'));
  for (const c of cards) {
    c.scrollIntoView({block: 'center'});
    await new Promise(r => requestAnimationFrame(() => setTimeout(r, 0)));
  }
  return cards.length;
}"""


def draw_all(page, timeout_ms: float = 180_000) -> int:
    """Scroll every chart's card into view, as a person reading down the page (a chart is
    drawn when its card comes near), and wait until each is drawn; the number of charts."""
    n = page.evaluate(DRAW_ALL)
    page.wait_for_function(
        "n => document.querySelectorAll('.card[data-drawn]').length >= n", arg=n, timeout=timeout_ms
    )
    page.evaluate("() => window.scrollTo(0, 0)")
    return n


def open_page(page, base: str, path: str) -> None:
    """Open ``path`` (with its query) on the server at ``base`` and wait for its first view."""
    page.goto(f"{base}{path}", wait_until="domcontentloaded")
    wait_ready(page)


def job_row(page, job_id: int):
    """The row of job ``job_id`` in the Jobs page's list."""
    return page.locator(f"tr[data-job-id='{job_id}']")


# ----------------------------------------------------------------------------------------
# Jobs through the API

FINAL = ("succeeded", "failed", "cancelled")


def post_job(base: str, body: dict) -> int:
    """Submit a job (``{"kind", "params", "seed"}``); its id."""
    r = httpx.post(f"{base}{API}/jobs", json=body, timeout=60)
    assert r.status_code == 201, r.text
    return r.json()["id"]


def wait_job(base: str, job_id: int, timeout: float = 240) -> dict:
    """Poll a job until it is finished; the job."""
    deadline = time.monotonic() + timeout
    while True:
        job = httpx.get(f"{base}{API}/jobs/{job_id}").json()
        if job["state"] in FINAL:
            return job
        assert time.monotonic() < deadline, f"job {job_id} still {job['state']}"
        time.sleep(0.2)


# ----------------------------------------------------------------------------------------
# A seeded server


def calibration_logs(directory: Path, n_enc: int = 512) -> tuple[Path, Path]:
    """A full-sensor rig log of TDM tables at 1-5 Nm on a plant with Table 7.1's current
    errors (alpha 0.8, 1.118, 1.118; beta 1, -0.5, -0.5 A), and the motor's back EMF."""
    from ripplelab.sim.methods import reference_current
    from ripplelab.sim.motor import cdu_motor
    from ripplelab.sim.ptd import CurrentScaling, measured_torque
    from ripplelab.sim.ptd.logs import write_emf, write_log

    truth = CurrentScaling(alpha=[0.8, 1.118, 1.118], beta=[1.0, -0.5, -0.5])  # Table 7.1
    motor = cdu_motor(n_enc=n_enc)
    est = motor.with_cogging(None)
    I = np.stack([reference_current(est, "tdm", t) for t in (1.0, 2.0, 3.0, 4.0, 5.0)])
    T = measured_torque(motor, truth, I, sensor="full", n_rev=2, revolutions=True)
    runs = []
    for k, (Ik, Tk) in enumerate(zip(I, T, strict=True)):
        n_rev = Tk.shape[0]
        enc = np.tile(np.arange(n_enc), n_rev)
        runs.append((f"{k + 1}Nm", enc, np.tile(Ik, (n_rev, 1)), Tk.reshape(-1)))
    directory.mkdir(parents=True, exist_ok=True)
    log, emf = directory / "log.csv", directory / "emf.csv"
    write_log(log, runs)
    write_emf(emf, motor.K)
    return log, emf


SEED_JOBS = {
    "rig_tdm": {"kind": "rig", "params": {"method": "tdm", "tau_ref": 2.0, "f_hz": 1.0}},
    "rig_sin": {"kind": "rig", "params": {"method": "sin", "tau_ref": 2.0, "f_hz": 1.0}},
    "campaign": {
        "kind": "campaign",
        "params": {"speeds_hz": [0.5, 1.0, 2.0], "torques": [1.0, 3.0, 5.0], "revs": 1},
    },
    "tolerance": {
        "kind": "tolerance",
        "params": {"draws": 4, "speeds_hz": [0.5, 1.0], "torques": [1.0, 3.0], "revs": 1},
    },
    "sensitivity": {
        "kind": "sensitivity",
        "params": {"tau_ref": [1.0, 3.0, 5.0], "n_points": 61, "grid_points": 11},
    },
    "production": {"kind": "production", "params": {"motors": 3, "revs": 1, "setpoints": 2}},
    "peers": {"kind": "peers", "params": {"speeds_hz": [1.0], "torques": [1.0, 5.0], "revs": 1}},
    "online": {"kind": "online", "params": {"revs": 8, "torques": [1.0, 5.0]}},
}
"""Jobs of the seeded server: small enough for a test session, real results all."""


def seed(base_url: str, work: Path, timeout: float = 900.0) -> dict[str, int]:
    """Run the seed jobs and a calibration of uploaded logs; their ids by name."""
    ids: dict[str, int] = {}
    with httpx.Client(base_url=base_url + API, timeout=60) as c:
        for name, body in SEED_JOBS.items():
            r = c.post("/jobs", json={**body, "seed": 7})
            r.raise_for_status()
            ids[name] = r.json()["id"]
        log, emf = calibration_logs(work / "logs")
        r = c.post(
            "/calibrations",
            files={
                "log": ("log.csv", log.read_bytes(), "text/csv"),
                "emf": ("emf.csv", emf.read_bytes(), "text/csv"),
            },
            data={"name": "uploaded bench log", "pole_pairs": "8"},
        )
        r.raise_for_status()
        ids["calibration_job"] = r.json()["id"]
        deadline = time.monotonic() + timeout
        for name, jid in ids.items():
            while True:
                job = c.get(f"/jobs/{jid}").json()
                if job["state"] in FINAL:
                    break
                if time.monotonic() > deadline:
                    raise RuntimeError(f"seed job {name} ({jid}) still {job['state']}")
                time.sleep(0.3)
            if job["state"] != "succeeded":
                raise RuntimeError(f"seed job {name} ({jid}) {job['state']}: {job['error']}")
        cals = c.get("/calibrations").json()["data"]
        for cal in cals:
            if cal["job_id"] == ids["calibration_job"]:
                ids["calibration"] = cal["id"]
            if cal["job_id"] == ids["campaign"]:
                ids["campaign_calibration"] = cal["id"]
    return ids


def start_server(data_dir: Path, workers: int = 2) -> LiveServer:
    """``ripplelab serve`` on a free loopback port (stopped by the caller)."""
    env = {"RIPPLELAB_EXECUTOR": "process"}
    if os.environ.get("RIPPLELAB_WEB_THREADS"):
        env["RIPPLELAB_EXECUTOR"] = "thread"
    return LiveServer(data_dir, workers=workers, env=env).start(timeout=240)
