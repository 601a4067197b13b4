"""Compensation with the decoupled parameters (eqs 5.12–5.21) and the DSP tables (§6.4.3)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ripplelab.sim.evaluate import torque
from ripplelab.sim.ptd import (
    build_calibration,
    compensate,
    from_adc,
    measured_torque,
    to_adc,
    torque_constant,
)
from ripplelab.sim.ptd.compensate import ADC_COUNTS_PER_A, ADC_OFFSET


@pytest.mark.parametrize("method", ["tdm", "plm", "tdm*"])
def test_exact_estimates_give_the_reference_torque(motor, table71, method):
    """Eqs 5.16–5.21: the corrected table gives tau_meas = tau_ref at every state."""
    t = compensate(motor, method, 3.0, alpha=table71.alpha, beta=table71.beta)
    tau = measured_torque(motor, table71, t.I_ref)
    assert_allclose(tau, 3.0, atol=1e-9)


def test_split_into_torque_and_cogging_parts(motor):
    """Eqs 5.12–5.14: I_tau_ref • K = tau_ref and I_cog • K = tau_cog*."""
    t = compensate(motor, "tdm", 2.0)
    assert_allclose(torque(motor, t.I_torque, cogging=False), 2.0, atol=1e-9)
    assert_allclose(torque(motor, t.I_cog, cogging=False), motor.tau_cog, atol=1e-9)
    assert_allclose(t.I_ref, t.I_torque - t.I_cog)


def test_adc_counts_use_the_datasheet_gain_and_offset():
    """Eqs 7.16–7.19: 22.8 counts/A about 2276 counts; a round trip is within half a
    count."""
    I = np.linspace(-20, 20, 101)
    c = to_adc(I)
    assert c[50] == 2276
    assert np.max(np.abs(from_adc(c) - I)) <= 0.5 / ADC_COUNTS_PER_A + 1e-12
    assert ADC_OFFSET == 2276.0
    with pytest.raises(ValueError, match="outside the ADC"):
        to_adc(np.array([120.0]))


def test_calibration_tables_and_torque_constant(motor, table71):
    """The calibration bundles one corrected table per set-point; K_t = 3/2 mean(k_q)."""
    cal = build_calibration(
        K=motor.K, P=8, alpha=table71.alpha, beta=table71.beta, tau_cog=motor.tau_cog
    )
    assert cal.I_ref.shape == (5, motor.n_enc, 3)
    tau = measured_torque(motor, table71, cal.I_ref)
    assert_allclose(tau, np.broadcast_to(np.array(cal.tau_ref)[:, None], tau.shape), atol=1e-9)
    assert cal.adc_counts().shape == cal.I_ref.shape
    assert_allclose(torque_constant(motor.K, 8), 1.5 * 0.13, rtol=0.1)


def test_dynamic_sensor_tables_deliver_the_true_torque():
    """A dynamic sensor of gain eps reads eps times the true torque (§7.5.1). Decoupled
    in its units, the calibration is handed on in true units, so the tables make the
    *true* torque equal the set-point at every state, not 1/eps of it."""
    from ripplelab.sim.methods import reference_current
    from ripplelab.sim.motor import cdu_motor
    from ripplelab.sim.ptd import CurrentScaling, build_calibration, decouple, measured_torque

    motor = cdu_motor(n_enc=512)
    eps = 0.8
    a_c, b_c = np.array([0.98, 1.02, 1.0]), np.array([0.2, -0.1, 0.05])  # current chain
    seen = motor.with_cogging(eps * motor.tau_cog)  # the sensor's view of the cogging
    plant = CurrentScaling(alpha=eps * a_c, beta=eps * b_c)
    est = motor.with_cogging(None)
    I = np.stack([reference_current(est, "tdm", t) for t in (1.0, 3.0, 5.0)])
    T = measured_torque(seen, plant, I, sensor="dynamic")
    d = decouple(I, T, motor.K, P=8, sensor="dynamic", epsilon=eps)
    cal = build_calibration(
        K=motor.K,
        P=8,
        alpha=d.alpha,
        beta=d.beta,
        tau_cog=d.tau_cog,
        tau_ref=(2.0, 4.0),
        sensor="dynamic",
        epsilon=eps,
    )
    # a dynamic sensor sees no common mode of alpha: epsilon fixes it through the phases'
    # torque shares (eq. 5.27), so the current chain's gains come back to ~1e-4
    np.testing.assert_allclose(cal.alpha, a_c, rtol=1e-3)
    np.testing.assert_allclose(cal.beta, b_c, atol=1e-3)
    for t, table in zip(cal.tau_ref, cal.I_ref, strict=True):
        true = np.sum((table * a_c + b_c) * motor.K, axis=1) + motor.tau_cog
        np.testing.assert_allclose(true, true.mean(), atol=1e-4)  # ripple < 0.002 % of 5 Nm
        assert abs(true.mean() / t - 1) < 1e-3  # the set-point, not 1/eps of it
