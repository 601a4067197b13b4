"""``ripplelab peers`` as a user runs it: one JSON object with the seven compensations,
the learnt tables as CSV, and refusals before anything runs."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
NAMES = ["sin", "sin+odrive", "sin+moteus", "sin+odrive-online", "tdm", "tdm+odrive", "tdm+ptd"]


def _run(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ripplelab.cli", "peers", *argv],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )


def test_peers_json_and_tables(tmp_path):
    out = _run(
        "--speeds-hz",
        "1",
        "--torques",
        "1",
        "5",
        "--revs",
        "1",
        "--json",
        "--tables-out",
        str(tmp_path / "tables"),
    )
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert list(doc["procedures"]) == NAMES
    for name in NAMES:
        p = doc["procedures"][name]
        assert set(p) >= {"calibration", "results"}
        assert [(r["f_hz"], r["tau_ref"]) for r in p["results"]] == [(1.0, 1.0), (1.0, 5.0)]
        for r in p["results"]:
            assert r["pulsating_true_pct"] > 0 and r["pulsating_measured_pct"] > 0
    assert doc["procedures"]["tdm"]["calibration"] is None
    assert set(doc["procedures"]["sin+odrive"]["calibration"]) == {"revolutions", "sim_s", "wall_s"}
    files = sorted(p.name for p in (tmp_path / "tables").iterdir())
    assert files == sorted(f"{n}.csv" for n in NAMES if "+" in n)
    with open(tmp_path / "tables" / "tdm+ptd.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["encoder", "tau_comp"] and len(rows) == 4097
    assert [int(r[0]) for r in rows[1:]] == list(range(4096))
    comp = np.array([float(r[1]) for r in rows[1:]])
    assert 0.3 < float(np.std(comp)) < 0.7  # the cdu motor's cogging, 0.47 Nm RMS


def test_peers_refuses_what_the_rig_cannot_do(tmp_path):
    out = _run("--torques", "9")
    assert out.returncode == 2 and "--torques" in out.stderr and out.stdout == ""
    out = _run("--tables-out", str(tmp_path / "no" / "such"))
    assert out.returncode == 2 and "does not exist" in out.stderr
    out = _run("--plot", str(tmp_path / "x.png"))
    assert out.returncode == 2 and ".html" in out.stderr
