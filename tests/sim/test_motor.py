"""The motor description: validation, constructors and the thesis-like preset."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ripplelab.sim.evaluate import spectrum
from ripplelab.sim.harmonic_limits import truncation_error
from ripplelab.sim.motor import (
    CDU_COGGING_MINOR,
    CDU_COGGING_RMS,
    Motor,
    cdu_motor,
    cogging_from_harmonics,
    emf_from_harmonics,
    ideal_trapezoid,
    resample_periodic,
    sinusoidal,
    trapezoidal,
)
from ripplelab.sim.studies import cogging_rms_for_current_increase


def test_tables_are_read_only_copies():
    K = np.ones((64, 3))
    m = Motor(P=2, K=K)
    K[0, 0] = 5.0
    assert m.K[0, 0] == 1.0
    with pytest.raises(ValueError):
        m.K[0, 0] = 2.0
    assert m.tau_cog.shape == (64,) and not m.tau_cog.any()


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"P": 0, "K": np.ones((64, 3))}, "P"),
        ({"P": -2, "K": np.ones((64, 3))}, "P"),
        ({"P": 2.5, "K": np.ones((64, 3))}, "P"),
        ({"P": 2, "K": np.ones((64, 2))}, "K"),
        ({"P": 2, "K": np.ones(64)}, "K"),
        ({"P": 3, "K": np.ones((64, 3))}, "divisible"),
        ({"P": 2, "K": np.full((64, 3), np.nan)}, "NaN"),
        ({"P": 2, "K": np.full((64, 3), np.inf)}, "NaN or infinite"),
        ({"P": 2, "K": np.ones((64, 3)), "tau_cog": np.ones(63)}, "tau_cog"),
        ({"P": 2, "K": np.ones((64, 3)), "tau_cog": np.r_[np.ones(63), np.nan]}, "tau_cog"),
    ],
)
def test_bad_input_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        Motor(**kwargs)


def test_phase_order_b_lags_a_by_120_electrical_degrees():
    m = sinusoidal(P=4, k_peak=1.0, n_enc=1024)
    th = m.theta_e
    assert_allclose(m.K[:, 0], np.sin(th), atol=1e-12)
    assert_allclose(m.K[:, 1], np.sin(th - 2 * np.pi / 3), atol=1e-12)
    assert_allclose(m.K[:, 2], np.sin(th + 2 * np.pi / 3), atol=1e-12)


def test_trapezoid_truncated_at_17th_is_within_1_percent_of_the_ideal():
    """§4.3.2: odd harmonics up to the 17th approximate the 30° trapezoid within 1 % RMS."""
    m = trapezoidal(P=8, k_peak=1.0)
    ideal = ideal_trapezoid(m.theta_e)
    err = np.sqrt(np.mean((m.K[:, 0] - ideal) ** 2)) / np.sqrt(np.mean(ideal**2))
    assert err < 0.01
    order, amp = spectrum(m.K[:, 0], 8)
    assert np.all(amp[order % 2 == 0] < 1e-12)  # half-wave symmetric: odd harmonics only
    assert amp[19] < 1e-12 and amp[17] > 1e-3


def test_per_phase_scale_and_shift_in_electrical_degrees():
    base = emf_from_harmonics(P=2, harmonics=[(1, 1.0, 0.0)], n_enc=720)
    mod = emf_from_harmonics(
        P=2, harmonics=[(1, 1.0, 0.0)], n_enc=720, scale=(1, 0.97, 1), shift_deg=(0, 3.0, 0)
    )
    # a 3 electrical degree lead of phase b on a 720-state, 2-pole-pair encoder is 3 states
    assert_allclose(mod[:, 1], 0.97 * np.roll(base[:, 1], -3), atol=1e-12)
    assert_allclose(mod[:, [0, 2]], base[:, [0, 2]], atol=1e-12)


def test_cogging_orders_electrical_and_mechanical():
    e = cogging_from_harmonics(P=8, harmonics=[(6, 0.5, 0.0)], n_enc=4096)
    m = cogging_from_harmonics(P=8, harmonics=[(48, 0.5, 0.0)], n_enc=4096, orders="mechanical")
    assert_allclose(e, m, atol=1e-12)
    with pytest.raises(ValueError, match="orders"):
        cogging_from_harmonics(P=8, harmonics=[(6, 0.5)], orders="both")
    with pytest.raises(ValueError, match="limit"):
        cogging_from_harmonics(P=8, harmonics=[(300, 0.5)], n_enc=4096)


def test_cdu_preset_resembles_the_thesis_test_motor():
    """§7.4.2, §7.4.3: 16 poles, 4096 states, k peak ~0.13 V·s/rad, significant harmonics
    to the 9th with ~0.2 % truncation error, cogging inside fig. 7.12's ±0.6 Nm as measured
    through a sensor of gain ~0.8 (0.75 Nm true), dominated by the 6th."""
    m = cdu_motor()
    assert m.P == 8 and m.n_enc == 4096
    assert 0.12 < np.max(np.abs(m.K)) < 0.14
    assert 0.001 < truncation_error(m.K[:, 0], 8, 9) < 0.003
    assert 0.55 < 0.8 * np.max(np.abs(m.tau_cog)) <= 0.6
    order, amp = spectrum(m.tau_cog, 8)
    assert order[np.argmax(amp)] == 6
    assert np.all(amp[order % 2 == 1] < 1e-9)  # multiples of the 2nd electrical only
    mech_order, mech_amp = spectrum(m.tau_cog, 8, orders="mechanical")
    assert mech_order[np.argmax(mech_amp)] == 48  # 48 slots (§3.2.1, eq. 3.1)


def test_band_limited_resampling_keeps_a_harmonic_table():
    x = emf_from_harmonics(P=2, harmonics=[(1, 1.0, 10.0), (3, 0.2, 0.0)], n_enc=512)
    y = resample_periodic(x, 2048)
    ref = emf_from_harmonics(P=2, harmonics=[(1, 1.0, 10.0), (3, 0.2, 0.0)], n_enc=2048)
    assert_allclose(y, ref, atol=1e-10)


def test_cdu_cogging_is_identified_from_table_7_2():
    """Table 7.2: TDM uses 2.8 % more RMS current than SIN over 1–5 Nm. That increase
    depends only on the cogging against the torque (both currents scale as 1/k), so it
    fixes the preset's cogging RMS; PLM's 3.6 % and TDM*'s 3.4 % give the same RMS within
    6 %. The harmonics other than the 6th are scaled as far as fig. 7.12's ±0.6 Nm axis
    allows, as measured through the 0.8 sensor."""
    r = cogging_rms_for_current_increase(2.8)
    assert_allclose(r, CDU_COGGING_RMS, rtol=0.002)
    for inc, kw in ((3.6, {"method": "plm"}), (3.4, {"star": True})):
        assert_allclose(cogging_rms_for_current_increase(inc, **kw), r, rtol=0.06)
    # inside fig. 7.12's axis at the unrounded RMS, and CDU_COGGING_MINOR is the largest
    # such scale in steps of 0.01
    peak = 0.8 * np.max(np.abs(cdu_motor(cog_rms=r).tau_cog))
    assert peak <= 0.6
    more = cdu_motor(cog_rms=r, cog_minor=round(CDU_COGGING_MINOR + 0.01, 2))
    assert 0.8 * np.max(np.abs(more.tau_cog)) > 0.6


def test_current_increase_over_sin_is_independent_of_the_back_emf_scale():
    """Every method is homogeneous of degree -1 in K: doubling or halving the back EMF
    leaves the RMS current increase over SIN unchanged, so Table 7.2 measures the cogging
    against the torque; the back EMF's shape alone makes TDM use about 0.3 % less current
    than SIN without cogging."""
    from ripplelab.sim.methods import reference_current
    from ripplelab.sim.motor import Motor

    m = cdu_motor(n_enc=512)

    def increase(mm):
        out = []
        for t in (1.0, 3.0, 5.0):
            i_m, i_s = reference_current(mm, "tdm", t), reference_current(mm, "sin", t)
            out.append(np.sqrt(np.sum(i_m**2) / np.sum(i_s**2)) - 1.0)
        return 100.0 * np.mean(out)

    base = increase(m)
    for k in (0.5, 2.0):
        assert_allclose(increase(Motor(P=m.P, K=k * m.K, tau_cog=m.tau_cog)), base, rtol=1e-9)
    no_cog = increase(m.with_cogging(None))
    assert -0.5 < no_cog < -0.1
    with pytest.raises(ValueError, match="no cogging"):
        cogging_rms_for_current_increase(-5.0)
