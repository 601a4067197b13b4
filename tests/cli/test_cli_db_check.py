"""``ripplelab db check``: every artifact row's file verified (present, size, sha256), the
damaged ones listed with exit status 1, files no row names as notes; 0 on a whole store."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from sqlmodel import select

from ripplelab.cli import main
from ripplelab.server.config import Settings
from ripplelab.server.db import read_session
from ripplelab.server.main import create_app
from ripplelab.server.models import Artifact


def _store(data: Path, jobs: int) -> dict[str, Artifact]:
    """A data directory with ``jobs`` succeeded selftest jobs; their noise arrays by
    'noise-<k>'."""
    settings = Settings(data_dir=data, executor="thread", workers=1, viser=False)
    with TestClient(create_app(settings)) as c:
        ids = []
        for k in range(jobs):
            r = c.post("/api/v1/jobs", json={"kind": "selftest", "params": {"n": 1000 + k}})
            assert r.status_code == 201, r.text
            ids.append(r.json()["id"])
        deadline = time.monotonic() + 60
        while any(c.get(f"/api/v1/jobs/{i}").json()["state"] != "succeeded" for i in ids):
            assert time.monotonic() < deadline, "the selftest jobs did not finish"
            time.sleep(0.05)
        with read_session(c.app.state.engine) as s:
            rows = s.exec(select(Artifact).where(Artifact.name == "noise.npy")).all()
    return {f"noise-{k}": a for k, a in enumerate(sorted(rows, key=lambda a: a.job_id))}


@pytest.fixture
def data(tmp_path: Path) -> Path:
    return tmp_path / "data"


def test_a_whole_store_checks_clean(data, capsys):
    _store(data, 2)
    assert main(["db", "--data", str(data), "check"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1, out
    assert out[0].endswith("4 artifacts checked (0.02 MB verified), none damaged"), out[0]


def test_each_damage_is_listed_and_the_status_is_1(data, capsys):
    """A truncated, a deleted and a bit-flipped file, each named with its job and store
    path; a file no row names and an interrupted write's temporary file as notes."""
    rows = _store(data, 4)
    root = data / "artifacts"
    cut, gone, flipped = rows["noise-0"], rows["noise-1"], rows["noise-2"]
    (root / cut.path).write_bytes((root / cut.path).read_bytes()[:100])
    (root / gone.path).unlink()
    b = bytearray((root / flipped.path).read_bytes())
    b[-8] ^= 1
    (root / flipped.path).write_bytes(bytes(b))
    (root / "jobs" / "stray.npy").write_bytes(b"x")
    (root / "jobs" / ".noise.npy.abc.part").write_bytes(b"x")

    assert main(["db", "--data", str(data), "check"]) == 1
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith(f"{data / 'ripplelab.sqlite'}, store {root}: 8 artifacts checked (")
    assert lines[0].endswith(" MB verified), 3 damaged"), lines[0]
    assert lines[1:] == [
        f"damaged: artifact {cut.id} (noise.npy) of job {cut.job_id} is damaged: 100 bytes on "
        f"disk, {cut.size_bytes} recorded [{cut.path}]",
        f"damaged: artifact {gone.id} (noise.npy) of job {gone.job_id} is missing from the "
        f"store [{gone.path}]",
        f"damaged: artifact {flipped.id} (noise.npy) of job {flipped.job_id} is damaged: its "
        f"sha256 does not match [{flipped.path}]",
        "note: jobs/stray.npy: no artifact row names this file",
        "note: jobs/.noise.npy.abc.part: a temporary file of an interrupted write (the server "
        "removes it at its next start)",
    ]


def test_the_json_report(data, capsys):
    rows = _store(data, 1)
    (data / "artifacts" / rows["noise-0"].path).unlink()
    assert main(["db", "--data", str(data), "check", "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] is False and report["checked"] == 2
    assert report["database"] == str(data / "ripplelab.sqlite")
    assert report["damaged"] == [
        {
            "id": rows["noise-0"].id,
            "name": "noise.npy",
            "path": rows["noise-0"].path,
            "owner": f"job {rows['noise-0'].job_id}",
            "problem": "is missing from the store",
        }
    ]
    assert report["unreferenced"] == [] and report["partial"] == []


def test_the_settings_come_from_the_environment_as_for_db_upgrade(data, capsys, monkeypatch):
    _store(data, 1)
    monkeypatch.setenv("RIPPLELAB_DATA", str(data))
    assert main(["db", "check"]) == 0
    assert "2 artifacts checked" in capsys.readouterr().out


def test_a_data_directory_without_a_database_is_refused_in_one_line(tmp_path, capsys):
    assert main(["db", "--data", str(tmp_path / "none"), "check"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"ripplelab db: error: --data: no database at {tmp_path / 'none' / 'ripplelab.sqlite'} "
        "(nothing to check)"
    )
    assert not (tmp_path / "none").exists()
