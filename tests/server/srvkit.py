"""Helpers of the server tests: settings, job polling, live servers.

Route tests use ``TestClient`` with a thread pool (fast); the reliability tests use real
uvicorn processes on free loopback ports and stop them (by pid) when they are done.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx

from ripplelab.server.config import Settings

ROOT = Path(__file__).resolve().parents[2]
API = "/api/v1"
FINAL = ("succeeded", "failed", "cancelled")


def make_settings(data_dir: Path, **kw) -> Settings:
    base = {"executor": "thread", "workers": 2, "poll_interval_s": 0.02, "viser": False}
    return Settings(data_dir=data_dir, **(base | kw))


def wait_job(client, job_id: int, timeout: float = 30.0, states=FINAL) -> dict:
    """Poll a job until it reaches one of ``states``."""
    deadline = time.monotonic() + timeout
    while True:
        job = client.get(f"{API}/jobs/{job_id}").json()
        if job["state"] in states:
            return job
        if time.monotonic() > deadline:
            raise AssertionError(f"job {job_id} still {job['state']} after {timeout} s")
        time.sleep(0.02)


def submit(client, kind: str = "selftest", params: dict | None = None, **kw) -> dict:
    r = client.post(f"{API}/jobs", json={"kind": kind, "params": params or {}, **kw})
    assert r.status_code == 201, r.text
    return r.json()


# ----------------------------------------------------------------------------------------
# Live servers


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class LiveServer:
    """``ripplelab serve`` as a subprocess on a free loopback port."""

    def __init__(self, data_dir: Path, *, workers: int = 2, env: dict | None = None) -> None:
        self.data_dir = data_dir
        self.workers = workers
        self.extra_env = env or {}
        self.proc: subprocess.Popen | None = None
        self.port = 0

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self, timeout: float = 60.0) -> LiveServer:
        self.port = free_port()
        env = {
            **{k: v for k, v in os.environ.items() if not k.startswith("RIPPLELAB_")},
            "RIPPLELAB_DATA": str(self.data_dir),
            "RIPPLELAB_WORKERS": str(self.workers),
            "RIPPLELAB_LOG_LEVEL": "warning",
            "RIPPLELAB_VISER": "false",
            "PYTHONPATH": str(ROOT),
            **self.extra_env,
        }
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "ripplelab.cli", "serve", "--port", str(self.port)],
            cwd=str(self.data_dir.parent),
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited: {self.proc.stderr.read().decode()[-2000:]}")
            try:
                if httpx.get(f"{self.url}{API}/health", timeout=1).status_code == 200:
                    return self
            except httpx.HTTPError:
                pass
            time.sleep(0.1)
        self.stop()
        raise RuntimeError("server did not come up")

    def kill(self) -> None:
        """SIGKILL: no shutdown handler runs."""
        if self.proc is not None and self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=10)

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.kill(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=10)
        if self.proc is not None and self.proc.stderr is not None:
            self.proc.stderr.close()


class ThreadedUvicorn:
    """An in-process uvicorn on a free loopback port (schemathesis talks real HTTP)."""

    def __init__(self, app) -> None:
        import uvicorn

        self.port = free_port()
        config = uvicorn.Config(app, host="127.0.0.1", port=self.port, log_level="warning")
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, daemon=True)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def __enter__(self) -> ThreadedUvicorn:
        self.thread.start()
        deadline = time.monotonic() + 30
        while not self.server.started:
            if time.monotonic() > deadline or not self.thread.is_alive():
                raise RuntimeError("uvicorn did not start")
            time.sleep(0.02)
        return self

    def __exit__(self, *exc) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=15)
