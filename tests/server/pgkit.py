"""A real PostgreSQL 15 for the tests: initdb on a temporary directory, ``postgres`` on a
free loopback port, one database per test, stopped at the end; the fault tests stop and
start it mid-test (:meth:`PostgresServer.pause`, :meth:`PostgresServer.resume`).

PostgreSQL refuses to run as root: as root the cluster belongs to the ``postgres`` OS user
(Debian's package creates it) and its commands run through ``runuser``. The binaries are
Debian's (``apt-get install postgresql``; ``.ci/postgres-setup`` installs them when
missing). ``RIPPLELAB_SKIP_POSTGRES=1`` skips the PostgreSQL variants off CI; with
``CI=true`` nothing skips and a missing PostgreSQL fails the run.
"""

from __future__ import annotations

import glob
import os
import shutil
import socket
import subprocess
import tempfile
import time
import uuid
from pathlib import Path

SKIP_VAR = "RIPPLELAB_SKIP_POSTGRES"


def skip_reason() -> str | None:
    """Why the PostgreSQL tests skip (only off CI, only with RIPPLELAB_SKIP_POSTGRES=1)."""
    if os.environ.get("CI") == "true":
        return None
    if os.environ.get(SKIP_VAR) == "1":
        return f"{SKIP_VAR}=1"
    return None


def bindir() -> Path:
    """The directory of Debian's PostgreSQL 15 server binaries (initdb, pg_ctl)."""
    for cand in ["/usr/lib/postgresql/15/bin", *sorted(glob.glob("/usr/lib/postgresql/*/bin"))]:
        if (Path(cand) / "pg_ctl").exists():
            return Path(cand)
    found = shutil.which("pg_ctl")
    if found:
        return Path(found).resolve().parent
    raise RuntimeError(
        "PostgreSQL's server binaries are missing: run .ci/postgres-setup (apt-get install "
        f"postgresql), or set {SKIP_VAR}=1 to skip the PostgreSQL tests off CI"
    )


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class PostgresServer:
    """A throwaway PostgreSQL cluster (trust authentication on 127.0.0.1 only)."""

    def __init__(self) -> None:
        self.bin = bindir()
        self.root = Path(tempfile.mkdtemp(prefix="ripplelab-pg-"))
        self.data = self.root / "data"
        self.port = 0
        self._as: list[str] = []
        if os.geteuid() == 0:
            shutil.chown(self.root, "postgres", "postgres")
            self._as = ["runuser", "-u", "postgres", "--"]

    def _run(self, *args: str, timeout: float = 120) -> None:
        r = subprocess.run(
            [*self._as, *args], capture_output=True, text=True, timeout=timeout, cwd=self.root
        )
        if r.returncode:
            raise RuntimeError(f"{args[0]} failed: {r.stdout[-1500:]}{r.stderr[-1500:]}")

    def start(self) -> PostgresServer:
        """Create the cluster and start it on a free port."""
        self._run(
            str(self.bin / "initdb"),
            "-D",
            str(self.data),
            "-U",
            "postgres",
            "-A",
            "trust",
            "-E",
            "UTF8",
            "--no-sync",
            "--no-instructions",
        )
        self.port = _free_port()
        self._launch()
        return self

    def _launch(self) -> None:
        opts = (
            f"-p {self.port} -c listen_addresses=127.0.0.1 -k {self.root} -c fsync=off "
            "-c synchronous_commit=off -c full_page_writes=off -c max_connections=400 "
            "-c shared_buffers=64MB"
        )
        self._run(
            str(self.bin / "pg_ctl"),
            "-D",
            str(self.data),
            "-l",
            str(self.root / "log"),
            "-o",
            opts,
            "-w",
            "-t",
            "60",
            "start",
        )

    def pause(self) -> None:
        """Stop the server mid-test (``pg_ctl stop -m fast``: its connections are closed,
        as in an operator's restart), keeping the cluster and its port for :meth:`resume`."""
        self._pg_ctl_stop()

    def resume(self) -> None:
        """Start the paused server again on the same port, its data as it was."""
        self._launch()

    def _pg_ctl_stop(self) -> None:
        try:
            self._run(
                str(self.bin / "pg_ctl"),
                "-D",
                str(self.data),
                "-m",
                "fast",
                "-w",
                "-t",
                "30",
                "stop",
            )
        except (RuntimeError, subprocess.TimeoutExpired):
            self._run(str(self.bin / "pg_ctl"), "-D", str(self.data), "-m", "immediate", "stop")

    def running(self) -> bool:
        """Whether the server runs (``pg_ctl status``)."""
        r = subprocess.run(
            [*self._as, str(self.bin / "pg_ctl"), "-D", str(self.data), "status"],
            capture_output=True,
            cwd=self.root,
        )
        return r.returncode == 0

    def url(self, database: str = "postgres") -> str:
        """The SQLAlchemy URL of a database of this cluster."""
        return f"postgresql+psycopg://postgres@127.0.0.1:{self.port}/{database}"

    def create_database(self, prefix: str = "t") -> str:
        """A new empty database; returns its URL."""
        import psycopg

        name = f"{prefix}_{uuid.uuid4().hex[:12]}"
        with psycopg.connect(
            f"host=127.0.0.1 port={self.port} user=postgres dbname=postgres", autocommit=True
        ) as conn:
            conn.execute(f'CREATE DATABASE "{name}"')
        return self.url(name)

    def stop(self) -> None:
        """Stop the server (if it runs) and delete the cluster."""
        if self.port:
            if self.running():
                self._pg_ctl_stop()
            self.port = 0
        for _ in range(3):
            shutil.rmtree(self.root, ignore_errors=True)
            if not self.root.exists():
                break
            time.sleep(0.2)
