"""A full data directory: a job its kind knows will not fit is refused at submission
(507 naming the free and the needed space); a job that fills the disk fails with a
message a user reads, its partial files removed, and the server keeps working.

The data directory is a 4 MB tmpfs mounted for the test (and unmounted after it); where
mounting is not allowed, a fault-injecting layer stands in: the store's writes fail with
ENOSPC beyond the same 4 MB, and its free space is counted the same way.
"""

from __future__ import annotations

import errno
import os
import re
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from srvkit import API, make_settings, submit, wait_job
from test_faults_files import _upload_files

from ripplelab.server import artifacts
from ripplelab.server.jobs import worker
from ripplelab.server.main import create_app

SIZE = 4 * 2**20
MB = r"(\d+\.\d+) MB"


class FakeDisk:
    """The store's writes and free space on a quota of ``SIZE`` bytes (its files' sizes
    counted), for a sandbox that cannot mount a tmpfs."""

    def __init__(self, root: Path, monkeypatch) -> None:
        self.root = root
        real = artifacts.os

        class QuotaFile:
            def __init__(self, f) -> None:
                self._f = f

            def write(self, data):
                if self_.used() + len(data) > SIZE:
                    self._f.write(data[: max(0, SIZE - self_.used())])
                    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
                return self._f.write(data)

            def __getattr__(self, name):
                return getattr(self._f, name)

            def __enter__(self):
                return self

            def __exit__(self, *exc):
                self._f.close()

        class QuotaOs:
            def __getattr__(self, name):
                return getattr(real, name)

            @staticmethod
            def fdopen(fd, *a, **kw):
                return QuotaFile(real.fdopen(fd, *a, **kw))

        self_ = self
        monkeypatch.setattr(artifacts, "os", QuotaOs())
        monkeypatch.setattr(artifacts, "free_bytes", lambda root: max(0, SIZE - self.used()))

    def used(self) -> int:
        return sum(p.stat().st_size for p in self.root.rglob("*") if p.is_file())


def _unmount(path: Path) -> None:
    for _ in range(50):
        if subprocess.run(["umount", str(path)], capture_output=True).returncode == 0:
            return
        time.sleep(0.1)
    subprocess.run(["umount", "-l", str(path)], check=True)


@pytest.fixture
def disk(tmp_path: Path, monkeypatch) -> Iterator[Path]:
    """A 4 MB data directory: a tmpfs, or the fault-injecting layer."""
    mount = tmp_path / "disk"
    mount.mkdir()
    cmd = ["mount", "-t", "tmpfs", "-o", f"size={SIZE}", "tmpfs", str(mount)]
    try:
        mounted = subprocess.run(cmd, capture_output=True).returncode == 0
    except OSError:  # no mount(8)
        mounted = False
    if not mounted:
        FakeDisk(mount, monkeypatch)
    try:
        yield mount / "data"
    finally:
        if mounted:
            _unmount(mount)


def fill(data_dir: Path, leave: int) -> Path:
    """A file that leaves ``leave`` bytes of the data directory free."""
    filler = data_dir / "filler"
    free = artifacts.free_bytes(data_dir)
    with open(filler, "wb") as f:
        f.write(b"\0" * max(0, free - leave))
    return filler


def test_a_job_the_data_directory_cannot_hold_is_refused_at_submission(disk):
    """A default campaign writes 13.7 MB (its kind's estimate: 14.2 MB): refused with a
    507 naming both, and no job stored; a selftest's 12 kB is taken and runs."""
    with TestClient(create_app(make_settings(disk))) as c:
        r = c.post(f"{API}/jobs", json={"kind": "campaign", "params": {}})
        assert r.status_code == 507, r.text
        m = re.fullmatch(
            f"the data directory is full: {MB} free, 14.2 MB needed "
            r"\(the campaign kind's estimate for these parameters\)",
            r.json()["detail"],
        )
        assert m, r.json()
        free = artifacts.free_bytes(disk)
        assert abs(float(m[1]) * 1e6 - free) < 0.1e6
        assert c.get(f"{API}/jobs").json()["count"] == 0
        job = submit(c, "selftest", {})
        assert wait_job(c, job["id"])["state"] == "succeeded"


def test_an_upload_the_data_directory_cannot_hold_is_refused(disk):
    """POST /calibrations counts the upload and what its job writes."""
    with TestClient(create_app(make_settings(disk))) as c:
        log, emf = _upload_files(disk.parent)
        fill(disk, 50_000)  # the log alone is 85 kB
        r = c.post(
            f"{API}/calibrations",
            files={"log": ("log.csv", log, "text/csv"), "emf": ("emf.csv", emf, "text/csv")},
        )
        assert r.status_code == 507, r.text
        assert re.fullmatch(
            f"the data directory is full: {MB} free, {MB} needed \\(the calibration kind's "
            "estimate for these parameters, and the upload\\)",
            r.json()["detail"],
        ), r.json()
        assert c.get(f"{API}/jobs").json()["count"] == 0
        assert not list((disk / "artifacts").rglob("*.csv"))


def test_a_job_that_fills_the_disk_fails_in_words_and_leaves_nothing(disk):
    """The disk fills while a job runs: its noise (2.4 MB) does not fit in the 1 MB left.
    It fails saying how much is free and needed, its partial files are gone, and once
    space is freed the server runs the next job."""
    with TestClient(create_app(make_settings(disk))) as c:
        job = submit(c, "selftest", {"n": 300_000, "duration_s": 1.0, "steps": 5})
        wait_job(c, job["id"], states=("running", "succeeded", "failed"))
        filler = fill(disk, 1_000_000)
        done = wait_job(c, job["id"])
        assert done["state"] == "failed"
        m = re.fullmatch(
            f"the data directory is full: {MB} free, 2.4 MB needed \\(at least: what this "
            "attempt had written and the file it was writing; the selftest kind's estimate "
            "is 2.4 MB\\)",
            done["error"],
        )
        assert m, done["error"]
        assert 0.8 <= float(m[1]) <= 1.1
        assert "No space left on device" in done["traceback"]
        assert not (disk / "artifacts" / "jobs" / str(job["id"]) / "1").exists()
        assert not list(disk.rglob(f"*{artifacts.TMP_SUFFIX}"))
        filler.unlink()
        assert c.get(f"{API}/health").status_code == 200
        again = submit(c, "selftest", {"n": 300_000})
        assert wait_job(c, again["id"])["state"] == "succeeded"


def test_a_full_disk_outside_the_store_names_the_kinds_estimate(settings, monkeypatch):
    """When the disk fills where the store is not writing (the worker's progress file),
    what is needed is the kind's estimate, and the message says so."""
    real = worker.write_progress
    calls = []

    def full_after_first(path, **fields):
        calls.append(path)
        if len(calls) > 1:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        real(path, **fields)

    monkeypatch.setattr(worker, "write_progress", full_after_first)
    with TestClient(create_app(settings)) as c:
        job = submit(c, "selftest", {"n": 100_000, "duration_s": 0.3, "steps": 5})
        done = wait_job(c, job["id"])
    assert done["state"] == "failed"
    assert re.fullmatch(
        f"the data directory is full: {MB} free, 0.8 MB needed "
        r"\(the selftest kind's estimate for these parameters\)",
        done["error"],
    ), done["error"]
