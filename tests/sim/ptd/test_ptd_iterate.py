"""Iterated calibration (§9.1.3): calibrate, run, calibrate again."""

import numpy as np
import pytest

from ripplelab.sim.ptd import CurrentScaling, iterate_calibration, measured_torque

TRUTH = CurrentScaling(alpha=[0.8, 0.82, 0.79], beta=[0.3, -0.2, 0.1])
EPS = 0.8033  # the weighted alpha of TRUTH for TDM tables


@pytest.mark.parametrize("model", ["shared", "residual"])
def test_rounds_converge_from_a_cogging_compensating_start(motor, model):
    """Starting from datasheet scaling and a cogging estimate 20 % low (so round 0's
    tables already compensate cogging), a dynamic sensor with noise: the pulsating torque
    falls to the noise floor and the rounds stop once it no longer falls."""
    rng = np.random.default_rng(3)

    def measure(I):
        return measured_torque(motor, TRUTH, I, sensor="dynamic", noise_rms=0.05, n_rev=10, rng=rng)

    it = iterate_calibration(
        measure,
        K=motor.K,
        P=8,
        tau_cog0=0.8 * motor.tau_cog,
        sensor="dynamic",
        epsilon=EPS,
        model=model,
    )
    ripple = [r.mean_pulsating_pct for r in it.rounds]
    assert ripple[0] > 2.0
    floor = 100 * 0.05 / np.sqrt(10) / 5.0  # white noise averaged over 10 revolutions
    assert min(ripple) < 1.2 * floor
    assert it.converged
    assert len(it.table()) == len(it.rounds)
    # the calibration hands on the current chain's own errors: alpha / epsilon (true units)
    np.testing.assert_allclose(it.calibration.alpha * EPS, TRUTH.alpha, rtol=0.01)


def test_noise_free_shared_rounds_stop_at_zero(motor):
    """Noise-free, one calibration removes all the ripple, and the iteration stops there."""
    it = iterate_calibration(lambda I: measured_torque(motor, TRUTH, I), K=motor.K, P=8)
    assert it.rounds[1].mean_pulsating_pct < 1e-6
    assert len(it.rounds) == 2 and it.converged


def test_a_round_zero_calibration_is_handed_on_as_given(motor):
    """With no decoupled round (max_rounds=0) the caller's starting values are handed on
    unchanged: they are not referred to the sensor, so they are not divided by epsilon."""
    it = iterate_calibration(
        lambda I: measured_torque(motor, TRUTH, I, sensor="dynamic"),
        K=motor.K,
        P=8,
        sensor="dynamic",
        epsilon=EPS,
        max_rounds=0,
    )
    assert it.best == 0 and it.calibration.units == "sensor"
    np.testing.assert_allclose(it.calibration.alpha, 1.0)
