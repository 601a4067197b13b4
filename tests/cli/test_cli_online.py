"""``ripplelab online`` as a user runs it: one JSON object as the issue gives it, and
refusals before anything runs."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _run(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ripplelab.cli", "online", *argv],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )


def test_online_json(tmp_path):
    out = _run(
        "--revs",
        "8",
        "--observer",
        "encoder",
        "--torques",
        "1",
        "5",
        "--json",
        "--plot",
        str(tmp_path / "online.html"),
    )
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert [r["rev"] for r in doc["revolutions"]] == list(range(1, 9))
    for r in doc["revolutions"]:
        assert set(r) >= {
            "rev",
            "tau_ref",
            "f_hz",
            "pulsating_true_pct",
            "alpha",
            "beta",
            "cogging_rms_nm",
        }
    for key in ("final_pct", "batch_pct", "peer_pct"):
        assert set(doc[key]) == {"1.0", "5.0"}
    assert doc["settings"]["observer"] == "encoder"
    html = (tmp_path / "online.html").read_text()
    assert "plotly" in html and "against revolutions" in html


def test_online_refuses_bad_input(tmp_path):
    out = _run("--torques", "60")  # beyond the brake at 1 Hz
    assert out.returncode == 2 and "--torques" in out.stderr and out.stdout == ""
    out = _run("--revs", "0")
    assert out.returncode == 2 and "revs" in out.stderr
    out = _run("--temperature-rise", "-5")
    assert out.returncode == 2 and "temperature_rise" in out.stderr
