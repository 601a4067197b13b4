"""``ripplelab rig``: one operating point, the experiments, and clean errors."""

import json

import pytest

from ripplelab.cli import main


def test_rig_run_prints_metrics(capsys):
    rc = main(
        ["rig", "run", "--method", "tdm", "--speed-hz", "0.75", "--torque", "3", "--revs", "1"]
    )
    out = capsys.readouterr().out
    assert rc == 0
    assert "% of T_max" in out and "RMS current" in out and "mean speed" in out


def test_rig_run_json(capsys):
    rc = main(
        [
            "rig",
            "run",
            "--method",
            "sin",
            "--star",
            "--speed-hz",
            "0.5",
            "--torque",
            "2",
            "--revs",
            "1",
            "--seed",
            "3",
            "--json",
        ]
    )
    d = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert d["method"] == "sin" and d["star"] is True and d["seed"] == 3
    assert d["pulsating_pct"] > 1.0 and d["rms_current"] > 0 and 0.45 < d["f_hz_mean"] < 0.55


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--speed-hz", "0", "--torque", "3"], "positive"),
        (["--speed-hz", "-1", "--torque", "3"], "positive"),
        (["--speed-hz", "0.5", "--torque", "9"], "--torque: 9 Nm at 0.5 Hz is beyond the brake"),
        (["--speed-hz", "0.5", "--torque", "2", "--N", "13"], "FDM only"),
    ],
)
def test_rig_run_bad_input_is_a_clean_error(capsys, argv, match):
    rc = main(["rig", "run", "--method", "tdm", *argv])
    assert rc == 2
    assert match in capsys.readouterr().err


def test_unknown_method_is_a_clean_error(capsys):
    assert main(["rig", "run", "--method", "xyz", "--speed-hz", "1", "--torque", "2"]) == 2
    assert "unknown method" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["brake", "cogging"])
def test_rig_experiment_json(capsys, name):
    rc = main(["rig", name, "--json"])
    d = json.loads(capsys.readouterr().out)
    assert rc == 0 and d["experiment"] == name and "thesis" in d


def test_rig_experiment_text(capsys):
    assert main(["rig", "plant"]) == 0
    out = capsys.readouterr().out
    assert "delay_int" in out and "thesis" in out
