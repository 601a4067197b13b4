"""``ripplelab export`` as a user runs it: calibrate a rig log, then export aligned to the
device; each file is what the firmware or tool takes, and the messages say what it does."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from ripplelab.cli import main
from ripplelab.sim.methods import reference_current
from ripplelab.sim.motor import cdu_motor
from ripplelab.sim.ptd import CurrentScaling, measured_torque
from ripplelab.sim.ptd.firmware import moteus_tables, moteus_write_config
from ripplelab.sim.ptd.logs import write_emf, write_log

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sim" / "ptd"))  # export_readers
from export_readers import read_ax8000, read_ax8000_startup, read_currents_csv  # noqa: E402

TABLE71 = CurrentScaling(alpha=[0.8, 1.118, 1.118], beta=[1.0, -0.5, -0.5])


@pytest.fixture(scope="module")
def calibration(tmp_path_factory):
    """`ripplelab calibrate --out` on a full-sensor log of the cdu motor (Table 7.1)."""
    d = tmp_path_factory.mktemp("cal")
    motor = cdu_motor()
    I = np.stack([reference_current(motor.with_cogging(None), "tdm", t) for t in (1, 3, 5)])
    T = measured_torque(motor, TABLE71, I, sensor="full", n_rev=1)
    n = motor.n_enc
    write_log(d / "log.csv", [(f"r{k}", np.arange(n), I[k], T[k]) for k in range(len(I))])
    write_emf(d / "emf.csv", motor.K)
    args = ["calibrate", "--log", str(d / "log.csv"), "--emf", str(d / "emf.csv")]
    assert main([*args, "--out", str(d / "cal.json")]) == 0
    return d / "cal.json"


def run_export(calibration, out, fmt, *extra):
    argv = ["export", "--calibration", str(calibration), "--format", fmt, "--out", str(out)]
    return main([*argv, *extra])


def test_odrive_export_says_where_it_loads_and_where_not(tmp_path, capsys, calibration):
    assert run_export(calibration, tmp_path / "o.json", "odrive", "--encoder-offset", "12.5") == 0
    out = capsys.readouterr().out
    assert "Stock ODrive firmware 0.5.x cannot load this map" in out
    assert "input_torque" in out and "12.5° mech" in out
    doc = json.loads((tmp_path / "o.json").read_text())
    assert doc["loads_into_stock_firmware"] is False and doc["encoder_offset_deg"] == 12.5
    assert len(doc["cogging_map"]) == 3600


def test_moteus_export_is_a_clean_write_config_file(tmp_path, capsys, calibration):
    assert run_export(calibration, tmp_path / "m.cfg", "moteus", "--reverse") == 0
    out = capsys.readouterr().out
    assert "--write-config" in out and "position modes" in out and "reversed" in out
    w = moteus_write_config((tmp_path / "m.cfg").read_text())
    assert w.errors == [] and w.persisted
    scale, q = moteus_tables(w)
    assert scale > 0 and q.shape == (1024,)


def test_offset_and_reverse_move_the_current_tables(tmp_path, capsys, calibration):
    """The per-phase tables are re-indexed by device state: a quarter-turn offset moves
    calibration state 0 to device state 1024; reversed, state 1 goes to device 1023, and
    the table made for +tau along θ is the device's -tau (its direction is -θ)."""
    assert run_export(calibration, tmp_path / "a.csv", "currents-csv") == 0
    extra = ("--encoder-offset", "90", "--reverse")
    assert run_export(calibration, tmp_path / "b.csv", "currents-csv", *extra) == 0
    assert "give -1, -3, -5 Nm along the device's direction" in capsys.readouterr().out
    ta, Ia, _ = read_currents_csv(tmp_path / "a.csv")
    tb, Ib, _ = read_currents_csv(tmp_path / "b.csv")
    assert ta.tolist() == [1, 3, 5] and tb.tolist() == [-5, -3, -1]
    Ib = Ib[::-1]  # back to the calibration's set-point order
    assert np.array_equal(Ib[:, 1024], Ia[:, 0]) and np.array_equal(Ib[:, 1023], Ia[:, 1])
    extra = ("--encoder-offset", "-90")  # a negative offset is the same as 270°
    assert run_export(calibration, tmp_path / "c.csv", "currents-csv", *extra) == 0
    _, Ic, _ = read_currents_csv(tmp_path / "c.csv")
    assert np.array_equal(Ic[:, 3072], Ia[:, 0]) and np.array_equal(Ic[:, 3073], Ia[:, 1])


def test_ax8000_exports_report_the_residual(tmp_path, capsys, calibration):
    assert run_export(calibration, tmp_path / "a.csv", "ax8000", "--terms", "4") == 0
    out = capsys.readouterr().out
    assert "4 coefficient sets (sin form) leave" in out and "ax8000-check" in out
    assert len(read_ax8000(tmp_path / "a.csv")) == 4
    assert run_export(calibration, tmp_path / "s.csv", "ax8000-startup", "--channel", "B") == 0
    w = read_ax8000_startup(tmp_path / "s.csv")
    assert w[(0x36CB, 0x01)] == "3" and len(w) == 32
    assert run_export(calibration, tmp_path / "c.csv", "ax8000-check") == 0
    assert "decode_ax8000_check" in capsys.readouterr().out


@pytest.mark.parametrize(
    "fmt, extra, needle",
    [
        ("odrive", ("--encoder-offset", "nan"), "finite"),
        ("currents-csv", ("--encoder-offset", "0.05"), "whole number"),
        ("ax8000", ("--terms", "11"), "1 to 10"),
        ("currents-csv", ("--encoder-offset", "1e300"), "within"),
        ("moteus", ("--encoder-offset", "1e7", "--reverse"), "within"),
        ("ax8000-check", ("--reverse",), "not aligned"),
    ],
    ids=["nan-offset", "fractional-state", "eleven-sets", "huge-offset", "huge", "check"],
)
def test_bad_options_are_clean_errors(tmp_path, capsys, calibration, fmt, extra, needle):
    assert run_export(calibration, tmp_path / "x", fmt, *extra) == 2
    assert needle in capsys.readouterr().err
