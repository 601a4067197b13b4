"""The ``ripplelab`` command line as a user runs it."""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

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


# ----------------------------------------------------------------------------------------
# The command line's own texts


def _run(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ripplelab.cli", *argv], capture_output=True, text=True, cwd=ROOT
    )


def test_ripplelab_alone_prints_its_help_and_version_prints_the_version():
    r = _run()
    assert r.returncode == 0 and r.stdout.startswith("usage: ripplelab") and "waveform" in r.stdout
    v = _run("--version")
    assert v.returncode == 0 and re.fullmatch(r"ripplelab \d+\.\d+\.\d+\S*\n", v.stdout)


def _parsers(parser, path=("ripplelab",)):
    import argparse

    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _parsers(sub, (*path, name))


def test_no_help_text_has_markup_or_speaks_of_the_projects_work():
    """Every --help (each command, each rig experiment) is plain text about the software:
    no doubled %, no reStructuredText double backquotes, no talk of issues or work."""
    from ripplelab.cli import build_parser
    from ripplelab.server.config import config_help

    bad = re.compile(r"%%|``|\bissue\b|\blanded\b|\bnot yet\b|\bno longer\b|\bsession\b", re.I)
    n = 0
    for path, p in _parsers(build_parser()):
        text = p.format_help()
        assert not bad.search(text), (" ".join(path), bad.search(text).group())
        n += 1
    assert n > 15
    assert not bad.search(config_help())
    assert not bad.search(_run("serve", "--help").stdout)


def test_motor_table_writes_the_import_formats_and_show_prints_the_spectrum(tmp_path):
    from ripplelab.sim.spec import load_motor, read_cogging_csv, read_emf_csv

    motor_file = ROOT / "examples" / "eight-pole.json"
    emf, cog = tmp_path / "emf.csv", tmp_path / "cog.csv"
    r = _run("motor", "table", "--motor", str(motor_file), "--out", str(emf), "--cogging", str(cog))
    assert r.returncode == 0, r.stderr
    m = load_motor(motor_file)
    assert emf.read_text().startswith("encoder,k_a,k_b,k_c\n")
    assert_allclose(read_emf_csv(emf), m.K, atol=1e-10)
    assert_allclose(read_cogging_csv(cog), m.tau_cog, atol=1e-10)
    s = json.loads(_run("motor", "show", "--motor", str(motor_file), "--json").stdout)
    k = np.array(s["back_emf"])
    assert_allclose(k[1], [0.2, 0.2 * 0.995, 0.2 * 1.004], rtol=1e-9)  # the fundamental
    assert_allclose(k[3, 0], 0.024, rtol=1e-9) and s["units"]["back_emf"] == "V·s/rad"
    assert_allclose(s["cogging"][6], 0.3, rtol=1e-9)  # 24th mechanical = 6th electrical
    text = _run("motor", "show", "--motor", str(motor_file)).stdout
    assert "V·s/rad" in text and "Nm" in text and re.search(r"\n\s+1\s+0\.2\s", text)


def test_waveform_json_columns_match_rows_and_carry_the_fdm_limits_and_units(capsys):
    assert (
        main(["waveform", "--motor", str(EXAMPLE), "--method", "fdm", "--torque", "2", "--json"])
        == 0
    )
    d = json.loads(capsys.readouterr().out)
    assert len(d["columns"]) == len(d["I_ref"][0]) == 3
    assert (d["L"], d["N"], d["M"]) == (15, 16, 31)  # §7.4.2's rule, N = L + 1 (L % 3 == 0)
    I = np.array(d["I_ref"])
    assert_allclose(d["peak_current"], np.abs(I).max())
    phase = np.sqrt(np.mean(I**2, axis=0))
    assert_allclose([d["rms_current_a"], d["rms_current_b"], d["rms_current_c"]], phase)
    assert_allclose(d["rms_current"], np.sqrt(np.sum(phase**2)))  # √Σ phase RMS²
    assert d["units"]["I_ref"] == "A" and "three-phase" in d["units"]["rms_current"]


@pytest.mark.parametrize(
    ("method", "star", "label"),
    [("tdm", True, "TDM*"), ("tdm", False, "TDM"), ("plm", True, "PLM"), ("sin", False, "SIN")],
)
def test_method_labels_carry_the_star_only_when_it_is_imposed(capsys, method, star, label):
    argv = ["waveform", "--motor", str(EXAMPLE), "--method", method, "--torque", "2"]
    assert main(argv + (["--star"] if star else [])) == 0
    text = capsys.readouterr().out
    line = next(ln for ln in text.splitlines() if ln.startswith("method "))
    assert line.split()[1] == label, line
    if method in ("plm", "sin"):
        assert "balanced by construction" in line
    assert re.search(r"three-phase RMS current\s+[0-9.]+ A", text)
    assert re.search(r"per-phase RMS current\s+[0-9.]+\s+[0-9.]+\s+[0-9.]+ A", text)
    assert re.search(r"peak phase current\s+[0-9.]+ A", text)


def test_rig_plant_prints_units():
    r = _run("rig", "plant")
    assert r.returncode == 0, r.stderr
    assert re.search(r"Ko\s+[0-9.]+ A per unit duty", r.stdout)
    assert re.search(r"Ti\s+[0-9.e-]+ s\b", r.stdout) and "plant_gain_A" in r.stdout


def test_campaign_out_writes_a_calibration_file_in_true_units(tmp_path):
    from ripplelab.sim.ptd.calibration_file import load_calibration

    out = tmp_path / "cal.json"
    r = _run(
        "campaign",
        "--speeds",
        "0.5",
        "1.0",
        "--torques",
        "1",
        "3",
        "--revs",
        "1",
        "--out",
        str(out),
    )
    assert r.returncode == 0, r.stderr[-2000:]
    cal = load_calibration(out)
    assert cal.units == "true" and cal.tau_ref == (1.0, 3.0) and cal.I_ref.shape == (2, 4096, 3)
    assert_allclose(cal.alpha, 1.0, atol=0.03)  # the rig's current chain, epsilon divided out
    assert "true units" in r.stdout and str(out) in r.stdout
