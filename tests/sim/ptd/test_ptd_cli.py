"""The calibrate, export and sensitivity commands."""

import json

import numpy as np
from ptd_helpers import log_rows

from ripplelab.cli import main
from ripplelab.sim.ptd import measured_torque
from ripplelab.sim.ptd.logs import write_emf, write_log


def _files(tmp_path, motor, table71, I):
    T = measured_torque(motor, table71, I, sensor="dynamic", n_rev=1, revolutions=True)
    write_log(tmp_path / "log.csv", log_rows(I[:, None], T, [f"r{i}" for i in range(len(I))]))
    write_emf(tmp_path / "emf.csv", motor.K)


def test_calibrate_then_export(tmp_path, capsys, motor, table71, uncompensated):
    _files(tmp_path, motor, table71, uncompensated)
    args = [
        "calibrate",
        "--log",
        str(tmp_path / "log.csv"),
        "--emf",
        str(tmp_path / "emf.csv"),
        "--epsilon",
        "0.9",
        "--json",
        "--out",
        str(tmp_path / "cal.json"),
    ]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["sensor"] == "dynamic" and out["epsilon"] == 0.9
    assert len(out["tau_cog"]) == motor.n_enc and out["residual_rms"] >= 0
    assert main(args[:-3]) == 0
    text = capsys.readouterr().out
    assert "alpha" in text and "cogging" in text and "residual" in text
    for fmt in ("currents-csv", "currents-h", "odrive", "moteus", "ax8000"):
        assert (
            main(
                [
                    "export",
                    "--calibration",
                    str(tmp_path / "cal.json"),
                    "--format",
                    fmt,
                    "--out",
                    str(tmp_path / f"out.{fmt}"),
                ]
            )
            == 0
        )
        assert (tmp_path / f"out.{fmt}").stat().st_size > 0


def test_calibrate_bad_input_is_a_clean_error(tmp_path, capsys):
    (tmp_path / "log.csv").write_text("run,encoder,torque\n1,0,0.5\n")
    (tmp_path / "emf.csv").write_text("encoder,k_a,k_b,k_c\n")
    rc = main(["calibrate", "--log", str(tmp_path / "log.csv"), "--emf", str(tmp_path / "emf.csv")])
    assert rc == 2
    assert "missing column(s) i_a, i_b, i_c" in capsys.readouterr().err


def test_sensitivity_command(capsys):
    assert main(["sensitivity", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["bands"]) == {"alpha_a", "beta_a", "cog_scale", "epsilon"}
    assert np.isclose(out["nominal_pct"], 0.0, atol=1e-9)
    assert main(["sensitivity"]) == 0
    assert "thesis: within 5 %" in capsys.readouterr().out
