"""The ``ripplelab`` command line as a user runs it."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from ripplelab.cli import main

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "trapezoid.json"


def test_help_lists_the_subcommands():
    out = subprocess.run(
        [sys.executable, "-m", "ripplelab.cli", "--help"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=True,
    ).stdout
    for cmd in ("waveform", "study"):
        assert cmd in out


def test_waveform_json_has_metrics_and_the_table(capsys):
    assert (
        main(
            [
                "waveform",
                "--motor",
                str(EXAMPLE),
                "--method",
                "tdm",
                "--star",
                "--torque",
                "3",
                "--json",
            ]
        )
        == 0
    )
    d = json.loads(capsys.readouterr().out)
    assert d["pulsating_pct"] < 1e-9 and d["star"] is True
    assert len(d["I_ref"]) == 4096 and len(d["I_ref"][0]) == 3
    assert abs(sum(d["I_ref"][100])) < 1e-9


def test_waveform_without_cogging_compensation_ripples(capsys):
    assert (
        main(
            [
                "waveform",
                "--motor",
                str(EXAMPLE),
                "--method",
                "tdm",
                "--torque",
                "3",
                "--no-cogging",
                "--json",
            ]
        )
        == 0
    )
    d = json.loads(capsys.readouterr().out)
    assert d["pulsating_pct"] > 5  # 0.4 Nm peak of cogging on 3 Nm


def test_waveform_text_output(capsys):
    assert main(["waveform", "--motor", str(EXAMPLE), "--method", "fdm", "--torque", "3"]) == 0
    assert "pulsating torque" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--method", "foo", "--torque", "1"], "unknown method"),
        (["--method", "fdm", "--torque", "1", "--L", "17", "--N", "15"], "under-constrained"),
    ],
)
def test_bad_input_is_a_clear_error_not_a_traceback(capsys, args, message):
    assert main(["waveform", "--motor", str(EXAMPLE), *args]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_missing_motor_file(capsys, tmp_path):
    assert (
        main(["waveform", "--motor", str(tmp_path / "x.json"), "--method", "tdm", "--torque", "1"])
        == 2
    )
    assert "not found" in capsys.readouterr().err


def test_study_json(capsys):
    assert main(["study", "table-4.2", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["name"] == "table-4.2" and d["columns"][1] == "FDM"
