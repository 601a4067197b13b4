"""The store's schema by Alembic: both backends reach the models' schema exactly, and a data
directory written by ripplelab 0.1.0 (fixtures/, made by fixtures/make_release_data.py)
upgrades in place with every job, metric, artifact, motor and calibration kept."""

from __future__ import annotations

import hashlib
import json
import shutil
import sqlite3
import tarfile
from pathlib import Path

import pytest
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from fastapi.testclient import TestClient
from sqlalchemy import inspect, text
from sqlmodel import SQLModel
from srvkit import API, make_settings, submit, wait_job

from ripplelab.cli import main as cli
from ripplelab.server.db import current_revision, head_revision, make_engine, upgrade
from ripplelab.server.main import create_app

FIXTURES = Path(__file__).parent / "fixtures"
RELEASE = FIXTURES / "release-0.1.0-data.tar.gz"
EXPECTED = json.loads((FIXTURES / "release-0.1.0-expected.json").read_text())


def _release_data(tmp_path: Path) -> Path:
    with tarfile.open(RELEASE) as tar:
        tar.extractall(tmp_path, filter="data")
    return tmp_path / "data"


def _diff(engine) -> list:
    with engine.connect() as conn:
        ctx = MigrationContext.configure(conn, opts={"compare_type": True})
        return compare_metadata(ctx, SQLModel.metadata)


def test_migrations_build_exactly_the_models_schema_on_both_backends(database_url, tmp_path):
    engine = make_engine(database_url or tmp_path / "db.sqlite")
    try:
        assert current_revision(engine) is None
        assert upgrade(engine) == (None, head_revision())
        assert _diff(engine) == []  # migrations and models agree, column by column
        assert upgrade(engine) == (head_revision(), head_revision())  # idempotent
    finally:
        engine.dispose()


def test_the_first_revision_is_the_0_1_0_schema(tmp_path):
    """Revision 0001 on an empty file gives the very tables 0.1.0's create_all made."""
    data = _release_data(tmp_path)

    def schema(path: Path) -> dict:
        db = sqlite3.connect(path)
        rows = db.execute(
            "SELECT name, sql FROM sqlite_master WHERE name NOT LIKE '%alembic%' ORDER BY name"
        ).fetchall()
        db.close()
        return dict(rows)

    engine = make_engine(tmp_path / "fresh.sqlite")
    upgrade(engine, "0001")
    engine.dispose()
    assert schema(tmp_path / "fresh.sqlite") == schema(data / "ripplelab.sqlite")


def test_a_0_1_0_data_directory_upgrades_in_place_with_nothing_lost(tmp_path):
    data = _release_data(tmp_path)
    db = sqlite3.connect(data / "ripplelab.sqlite")
    assert "alembic_version" not in {r[0] for r in db.execute("SELECT name FROM sqlite_master")}
    db.close()
    with TestClient(create_app(make_settings(data))) as c:
        jobs = {str(j["id"]): j for j in c.get(f"{API}/jobs", params={"limit": 100}).json()["data"]}
        assert set(jobs) == set(EXPECTED["jobs"])
        for job_id, want in EXPECTED["jobs"].items():
            got = jobs[job_id]
            assert {k: got[k] for k in want} == want
            assert c.get(f"{API}/results/{job_id}").json()["metrics"] == EXPECTED["metrics"][job_id]
        arts = c.get(f"{API}/artifacts", params={"limit": 1000}).json()["data"]
        assert {str(a["id"]): a["sha256"] for a in arts} == EXPECTED["artifacts"]
        for a in arts:  # every file is still there, byte for byte
            body = c.get(a["url"]).content
            assert hashlib.sha256(body).hexdigest() == a["sha256"], a["name"]
        assert [m["id"] for m in c.get(f"{API}/motors").json()["data"]] == EXPECTED["motors"]
        table = c.get(f"{API}/motors/{EXPECTED['motor']}/table").json()
        assert len(table["K"]) == 512  # its back-EMF table, one row per encoder state
        cals = c.get(f"{API}/calibrations").json()["data"]
        assert {str(k["id"]): {"alpha": k["alpha"], "beta": k["beta"]} for k in cals} == (
            EXPECTED["calibrations"]
        )
        (cal,) = cals  # Table 7.1's alpha, recovered by 0.1.0's PTD calibration
        assert cal["alpha"] == pytest.approx([0.8, 1.118, 1.118], abs=1e-6)
        # the upgraded store keeps serving: a new job gets the next id and runs
        job = submit(c, params={"n": 8}, seed=3)
        assert job["id"] == max(map(int, EXPECTED["jobs"])) + 1
        assert wait_job(c, job["id"])["state"] == "succeeded"
    engine = make_engine(data / "ripplelab.sqlite")
    assert current_revision(engine) == head_revision() and _diff(engine) == []
    engine.dispose()


def test_db_upgrade_command_on_a_0_1_0_file_and_on_postgres(tmp_path, capsys, postgres):
    data = _release_data(tmp_path)
    assert cli(["db", "--data", str(data), "current"]) == 0
    assert "revision 0001" in capsys.readouterr().out
    assert cli(["db", "--data", str(data), "upgrade"]) == 0
    assert f"upgraded from 0001 to {head_revision()}" in capsys.readouterr().out
    assert cli(["db", "--data", str(data), "upgrade"]) == 0
    assert "nothing to do" in capsys.readouterr().out

    # a PostgreSQL database with 0.1.0's tables (create_all, no alembic_version) is stamped
    url = postgres.create_database("old")
    engine = make_engine(url)
    upgrade(engine, "0001")
    with engine.begin() as conn:
        conn.execute(text("DROP TABLE alembic_version"))
        conn.execute(
            text(
                "INSERT INTO job (kind, params, state, progress, message, attempt, "
                "cancel_requested, created_at, updated_at) VALUES ('selftest', '{}', "
                "'succeeded', 100, 'succeeded', 1, false, now(), now())"
            )
        )
    assert current_revision(engine) == "0001"
    assert cli(["db", "--database-url", url, "upgrade"]) == 0
    assert f"upgraded from 0001 to {head_revision()}" in capsys.readouterr().out
    assert _diff(engine) == []
    with engine.connect() as conn:
        assert conn.execute(text("SELECT count(*) FROM job")).scalar() == 1
        assert "server_lease" in inspect(conn).get_table_names()
    engine.dispose()


def test_db_command_errors_are_messages_not_tracebacks(tmp_path, capsys):
    code = cli(["db", "--database-url", "postgresql+psycopg://u:secret@127.0.0.1:1/x", "current"])
    err = capsys.readouterr().err
    assert code == 2 and "connection" in err.lower() and "Traceback" not in err
    assert "secret" not in err  # the password is not printed
    shutil.rmtree(tmp_path, ignore_errors=True)
