"""The command line takes a user's motor on the rig: ``rig run``, ``sensitivity`` and
``campaign`` with ``--motor FILE``; what the rig cannot measure exits 2 naming the option
and the fix, before anything runs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ripplelab.cli import main

TEN = Path(__file__).resolve().parents[2] / "examples" / "ten-pole.json"


def test_rig_run_reports_the_motors_encoder(capsys):
    args = ["rig", "run", "--motor", str(TEN), "--method", "sin", "--speed-hz", "1"]
    assert main([*args, "--torque", "2", "--revs", "1", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert (doc["pole_pairs"], doc["encoder_states"]) == (5, 4000)
    assert doc["encoder"] == "absolute encoder of 4000 states (binary output)"
    assert doc["motor"] == "ten-pole example"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["rig", "run", "--method", "tdm", "--speed-hz", "5.5", "--torque", "2"],
            "--speed-hz: at 5.5 Hz the pulsating torque's first order",
        ),
        (
            ["rig", "run", "--method", "tdm", "--speed-hz", "0.5", "--torques", "1", "6"],
            "--torques: 6 Nm at 0.5 Hz is beyond the brake",
        ),
        (["campaign", "--speeds", "0.5", "6"], "--speeds: at 6 Hz"),
        (["campaign", "--torques", "1", "9"], "--torques: 9 Nm at 0.5 Hz is beyond the brake"),
    ],
)
def test_refusals_exit_2_naming_the_option_and_the_fix(capsys, argv, message):
    assert main([*argv, "--motor", str(TEN)]) == 2
    err = capsys.readouterr().err
    assert message in err and "; " in err.split(message)[1]  # then what to change


def test_a_campaign_refuses_a_back_emf_without_triplen_content(capsys, tmp_path):
    spec = json.loads(TEN.read_text())
    spec["back_emf"]["harmonics"] = [h for h in spec["back_emf"]["harmonics"] if h["order"] != 3]
    f = tmp_path / "no-third.json"
    f.write_text(json.dumps(spec))
    assert main(["campaign", "--motor", str(f), "--speeds", "0.5", "1"]) == 2
    assert "--motor: the back EMF's phases sum to" in capsys.readouterr().err


def test_sensitivity_on_a_motor_file(capsys):
    assert main(["sensitivity", "--motor", str(TEN)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("motor ten-pole example: 10 poles, 4000 encoder states")
    assert "alpha_a" in out and "beta_a" in out
