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


def _synthetic_log(path, K, tau_cog, torques, revs=1) -> None:
    """A log CSV of a full torque sensor: per set-point the currents i = t k / |k|² (their
    torque is t at every state, eq. 2.3) and the measured torque t + cogging, ``revs``
    revolutions per run."""
    import numpy as np

    n = K.shape[0]
    rows = []
    for run, t in enumerate(torques, start=1):
        I = t * K / np.sum(K**2, axis=1, keepdims=True)
        tau = np.sum(I * K, axis=1) + tau_cog
        for _ in range(revs):
            rows += [(run, e, *I[e], tau[e]) for e in range(n)]
    with open(path, "w", encoding="utf-8") as f:
        f.write("run,encoder,i_a,i_b,i_c,torque\n")
        f.writelines(f"{r},{e},{a:.17g},{b:.17g},{c:.17g},{t:.17g}\n" for r, e, a, b, c, t in rows)


def test_calibrate_takes_the_encoder_states_from_the_back_emf_table(capsys, tmp_path):
    """The ten-pole motor's log covers its 4000 states, as does its back-EMF table (one row
    per state): the calibration is on 4000 states without --encoder-states, and finds
    the exact current chain of a synthetic log (alpha 1, beta 0) and the motor's cogging."""
    import numpy as np
    from numpy.testing import assert_allclose

    from ripplelab.sim.spec import load_motor

    motor = load_motor(TEN)
    log, emf = tmp_path / "log.csv", tmp_path / "emf.csv"
    _synthetic_log(log, motor.K, motor.tau_cog, (1.0, 3.0))
    assert main(["motor", "table", "--motor", str(TEN), "--out", str(emf)]) == 0
    capsys.readouterr()
    argv = ["calibrate", "--log", str(log), "--emf", str(emf), "--json"]
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["n_enc"] == 4000 and doc["P"] == 5
    assert_allclose(doc["alpha"], 1.0, atol=1e-6)
    assert_allclose(doc["beta"], 0.0, atol=1e-6)
    assert_allclose(doc["cogging_rms"], np.sqrt(np.mean(motor.tau_cog**2)), rtol=1e-3)
    assert main([*argv[:-1], "--encoder-states", "4000"]) == 0  # the same, given
    assert "4000 encoder states" in capsys.readouterr().out


def test_a_log_of_another_resolution_than_the_table_keeps_its_own(capsys, tmp_path):
    """A log on 4096 states with a back-EMF table of 1024 rows: the log's resolution (the
    power of two above its states), the table resampled to it. A 4000-state log against
    a 4096-row table cannot be on the table's states: the refusal says to give them."""
    from ripplelab.sim.motor import cdu_motor, resample_periodic
    from ripplelab.sim.spec import load_motor, write_emf_csv

    cdu = cdu_motor()
    log, emf = tmp_path / "log.csv", tmp_path / "emf.csv"
    _synthetic_log(log, cdu.K, cdu.tau_cog, (1.0, 3.0))
    emf.write_text(write_emf_csv(resample_periodic(cdu.K, 1024)), encoding="utf-8")
    assert main(["calibrate", "--log", str(log), "--emf", str(emf), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["n_enc"] == 4096
    assert any("resampled from 1024 to 4096" in n for n in doc["notes"])
    ten = load_motor(TEN)
    _synthetic_log(log, ten.K, ten.tau_cog, (1.0, 3.0), revs=2)
    emf.write_text(write_emf_csv(resample_periodic(ten.K, 4096)), encoding="utf-8")
    assert main(["calibrate", "--log", str(log), "--emf", str(emf)]) == 2
    err = capsys.readouterr().err
    assert "covers 4000 of 4096 encoder states" in err and "give --encoder-states" in err
