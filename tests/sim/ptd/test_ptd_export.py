"""The calibration file and the firmware exports round-trip."""

import json

import numpy as np
import pytest
from export_readers import read_ax8000, read_c_header, read_currents_csv, read_moteus, read_odrive
from numpy.testing import assert_allclose

from ripplelab.sim.ptd import (
    build_calibration,
    export_calibration,
    load_calibration,
    save_calibration,
)
from ripplelab.sim.ptd.exports.fourier import from_fourier_terms


@pytest.fixture(scope="module")
def cal(motor, table71):
    return build_calibration(
        K=motor.K,
        P=8,
        alpha=table71.alpha,
        beta=table71.beta,
        tau_cog=motor.tau_cog,
        tau_ref=(1.0, 5.0),
        sensor="dynamic",
        epsilon=0.8,
        residual_rms=0.01,
    )


def test_calibration_file_round_trip(tmp_path, cal):
    save_calibration(cal, tmp_path / "cal.json")
    back = load_calibration(tmp_path / "cal.json")
    for name in ("alpha", "beta", "tau_cog", "K", "I_ref"):
        assert_allclose(getattr(back, name), getattr(cal, name))
    assert (back.P, back.method, back.star, back.sensor, back.epsilon, back.tau_ref) == (
        8,
        "tdm",
        False,
        "dynamic",
        0.8,
        (1.0, 5.0),
    )


def test_bad_calibration_files(tmp_path, cal):
    (tmp_path / "x.json").write_text("{nope")
    with pytest.raises(ValueError, match="not JSON"):
        load_calibration(tmp_path / "x.json")
    (tmp_path / "y.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(ValueError, match="not a ripplelab-calibration"):
        load_calibration(tmp_path / "y.json")


def test_current_tables_in_amps_and_counts(tmp_path, cal):
    """CSV and C header carry the eq. 5.15 tables in A and ADC counts (§6.4.3)."""
    taus, I, C = read_currents_csv(export_calibration(cal, "currents-csv", tmp_path / "t.csv"))
    assert_allclose(taus, cal.tau_ref)
    assert_allclose(I, cal.I_ref, atol=1e-7)
    assert np.array_equal(C, cal.adc_counts())
    Ih, Ch = read_c_header(export_calibration(cal, "currents-h", tmp_path / "t.h"))
    assert_allclose(Ih, cal.I_ref, rtol=1e-6, atol=1e-6)
    assert np.array_equal(Ch, cal.adc_counts())


def test_odrive_map_is_the_compensation_torque_at_the_bins_centres(tmp_path, cal):
    """3600 floats over one revolution, the torque added: -tau_cog* (Nm) at (i + 0.5)/3600,
    the middle of the positions where ODrive reads entry i."""
    m = read_odrive(export_calibration(cal, "odrive", tmp_path / "o.json"))
    assert m.shape == (3600,)
    theta = (np.arange(3600) + 0.5) / 3600 * 2 * np.pi
    want = np.interp(
        theta, np.arange(cal.n_enc) / cal.n_enc * 2 * np.pi, -cal.tau_cog, period=2 * np.pi
    )
    assert_allclose(m, want, atol=2e-3)


def test_moteus_table_is_q_current_within_one_step(tmp_path, cal):
    """1024 int8 entries × scale reproduce the q current -tau_cog*/K_t within half a step."""
    scale, q = read_moteus(export_calibration(cal, "moteus", tmp_path / "m.cfg"))
    assert q.shape == (1024,) and np.max(np.abs(q)) == 127
    want = -cal.tau_cog[:: cal.n_enc // 1024] / cal.torque_constant()
    assert np.max(np.abs(q * scale - want)) <= 0.5 * scale + 1e-3 * np.max(np.abs(want))


def test_ax8000_fourier_terms_rebuild_the_compensation(tmp_path, cal):
    """At most 10 Fourier terms (order, amplitude Nm, phase) rebuild -tau_cog* within
    1 %; the largest is the 6th electrical (48th mechanical)."""
    terms = read_ax8000(export_calibration(cal, "ax8000", tmp_path / "f.csv"))
    assert terms[0][0] == 48 and len(terms) == 10
    err = from_fourier_terms(terms, cal.n_enc) + cal.tau_cog
    assert np.sqrt(np.mean(err**2)) < 0.01 * np.sqrt(np.mean(cal.tau_cog**2))


def test_unknown_format(tmp_path, cal):
    with pytest.raises(ValueError, match="unknown export format"):
        export_calibration(cal, "plc", tmp_path / "x")
