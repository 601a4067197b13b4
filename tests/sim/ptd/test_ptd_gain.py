"""System gain by harmonic injection (§5.4, §7.5.1, figs 7.17–7.18)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from ptd_helpers import weighted_alpha

from ripplelab.sim.ptd import CurrentScaling, injection_tables, measured_torque, system_gain

TRUTH = CurrentScaling(alpha=[0.78, 0.82, 0.80], beta=[0.3, -0.2, 0.1])


def _measure(motor, I, n_rev, noise, seed=0):
    T = measured_torque(
        motor,
        TRUTH,
        I,
        sensor="dynamic",
        noise_rms=noise,
        n_rev=n_rev,
        rng=np.random.default_rng(seed),
        revolutions=True,
    )
    return T


@pytest.mark.parametrize("noise", [0.0, 0.05])
def test_injected_harmonics_give_the_weighted_gain_with_zero_phase(motor, noise):
    """H1 = G_AB/G_AA at the injected orders is the torque-weighted alpha (about 0.8, as
    the thesis found), flat in magnitude, with no phase lag and coherence near 1."""
    I, tau_em = injection_tables(motor, n_tables=8)
    T = _measure(motor, I, 4, noise)
    g = system_gain(np.repeat(tau_em[:, None], 4, axis=1), T, n_enc=motor.n_enc, P=8)
    eps = weighted_alpha(I, motor.K, TRUTH.alpha)
    assert_allclose(g.epsilon, eps, rtol=0.01)
    assert np.max(np.abs(g.phase_deg)) < 2.0
    assert np.min(g.coherence) > 0.99
    assert np.all(g.order % 8 != 0)  # fig. 7.18 left out the multiples of 8
    assert g.order.size == 140 - 17


def test_cogging_orders_stand_out_when_not_excluded(motor):
    """Fig. 7.17: with one fixed table the cogging's 2nd electrical (16th mechanical) is a
    peak far above the gain; excluding multiples of P removes it."""
    I, tau_em = injection_tables(motor, n_tables=1)
    T = _measure(motor, I, 8, 0.0)
    A = np.repeat(tau_em[:, None], 8, axis=1)
    every = system_gain(A, T, n_enc=motor.n_enc, P=8, exclude_multiple=0)
    i16 = np.flatnonzero(every.order_all == 16)[0]
    assert abs(every.H_all[i16]) > 5.0
    kept = system_gain(A, T, n_enc=motor.n_enc, P=8)
    assert 16 in kept.excluded
    assert_allclose(kept.epsilon, weighted_alpha(I, motor.K, TRUTH.alpha), rtol=0.01)


def test_no_injection_is_a_clear_error(motor, uncompensated):
    """Without injected harmonics there is nothing to estimate epsilon from."""
    T = _measure(motor, uncompensated[2:3], 4, 0.0)
    tau_em = np.sum(uncompensated[2] * motor.K, axis=-1)
    with pytest.raises(ValueError, match="cannot estimate epsilon"):
        system_gain(np.tile(tau_em, 4), T, n_enc=motor.n_enc, P=8)
    with pytest.raises(ValueError, match="two whole revolutions"):
        system_gain(tau_em, T[0, 0], n_enc=motor.n_enc, P=8)
