"""Sensors: the reaction torque sensor's dynamics, the current chain, the encoder logs."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ripplelab.sim.methods import reference_current
from ripplelab.sim.rig import OperatingPoint, run, run_locked


def _sensor_gain(motor, rig, f_hz: float) -> complex:
    """Measured over true housing torque at f_hz, normalised by the low-frequency gain.

    The rotor is locked where phase a's back EMF peaks and a sinusoidal duty drives its
    current, so the motor's torque on the housing is a sinusoid at f_hz (eq. 3.3)."""
    ts = rig.controller.ts
    enc = int(np.argmax(motor.K[:, 0]))
    n_per = max(20, math.ceil(0.1 * f_hz))
    n_settle = int(0.06 / ts)
    n_an = int(round(n_per / f_hz / ts))
    n = n_settle + n_an
    t = np.arange(n) * ts
    duty = np.zeros((n, 3))
    duty[:, 0] = 0.05 * np.sin(2 * math.pi * f_hz * t)
    tr = run_locked(rig, n_samples=n, motor=motor, enc=enc, duty=duty)
    tt = tr.t[n_settle:]
    ph = np.exp(-2j * math.pi * f_hz * tt)
    meas = np.sum(tr.tau_sens[n_settle:] * ph)
    true = np.sum(tr.tau_h[n_settle:] * ph)
    return meas / true / rig.torque_gain


def test_torque_sensor_is_flat_within_5_pct_below_140_hz(motor, quiet_rig):
    """§6.3.2: measuring five times below the natural frequency keeps the gain error
    under 5 %, hence the 140 Hz limit of the measurements."""
    for f in (5.0, 20.0, 50.0, 100.0, 140.0):
        g = _sensor_gain(motor, quiet_rig, f)
        assert abs(abs(g) - 1.0) < 0.05, (f, abs(g))
        assert abs(np.angle(g, deg=True)) < 5.0, (f, np.angle(g, deg=True))


def test_torque_sensor_peaks_at_the_first_natural_frequency(motor, quiet_rig):
    """Appendix B.2: the housing on its piezos resonates at 756 Hz."""
    freqs = np.arange(680.0, 840.0, 8.0)
    gains = np.array([abs(_sensor_gain(motor, quiet_rig, f)) for f in freqs])
    f_peak = freqs[np.argmax(gains)]
    assert abs(f_peak - 756.0) <= 8.0
    assert gains.max() > 10.0  # light damping
    assert abs(_sensor_gain(motor, quiet_rig, 2000.0)) < 0.25  # mass-line above it


def test_simulated_response_matches_the_sensor_model(motor, quiet_rig):
    for f in (100.0, 500.0, 756.0):
        g = _sensor_gain(motor, quiet_rig, f)
        model = quiet_rig.torque_sensor.response(np.array([f]))[0]
        assert_allclose(abs(g), abs(model), rtol=0.03)


def test_torque_sensor_loses_the_mean(motor, rig):
    """Piezo sensors measure only the dynamic torque (§6.5.2)."""
    op = OperatingPoint(tau_ref=4.0, f_hz=1.0)
    r = run(motor, reference_current(motor, "sin", 4.0), op, rig, revs=1)
    assert abs(r.tau_meas.mean()) < 0.02 * 4.0
    assert_allclose(r.tau_true.mean(), 4.0, rtol=0.03)


def test_measured_torque_ripple_is_the_true_one_times_the_overall_gain(motor, rig):
    """SIN leaves the cogging and back-EMF ripple: the sensor reads ~0.8 of it (§7.5.1)."""
    op = OperatingPoint(tau_ref=3.0, f_hz=0.5)
    r = run(motor, reference_current(motor, "sin", 3.0), op, rig, revs=2, seed=1)
    true = r.tau_true.mean(axis=0) - r.tau_true.mean()
    meas = r.tau_meas_avg - r.tau_meas_avg.mean()
    gain = np.dot(meas, true) / np.dot(true, true)
    assert_allclose(gain, rig.torque_gain, rtol=0.03)


def test_adc_noise_and_quantisation_of_the_feedback(rig):
    """The feedback is whole ADC counts (12 bits) with about 1 count of noise."""
    tr = run_locked(rig, n_samples=20000, i_dc=4.0, seed=2)
    counts = tr.i_fb * rig.estimates.G_star + rig.estimates.o_star
    assert_allclose(counts, np.round(counts), atol=1e-6)
    sd = np.std(counts[5000:, 0])
    assert 0.7 < sd < 2.0


def test_encoder_logs_every_state_once_per_revolution_in_order(motor, rig):
    """Position-based logging (§6.5.1): 4096 rows per revolution, edge times increasing."""
    op = OperatingPoint(tau_ref=2.0, f_hz=0.8)
    r = run(motor, reference_current(motor, "tdm", 2.0), op, rig, revs=2)
    assert r.t.shape == (2, 4096)
    dt = np.diff(r.t.reshape(-1))
    assert np.all(dt > 0)
    # averaged over positions, as the log is, the measured speed is the true one
    assert_allclose(r.omega_measured().mean(), r.omega.mean(), rtol=1e-3)
    # the reference log is the table as the controller holds it, state by state
    held = np.rint(reference_current(motor, "tdm", 2.0) * 22.8 + 2276)
    assert_allclose(r.i_ref[1], (held - 2276) / 22.8, atol=1e-12)


@pytest.mark.parametrize("f_hz", [0.5, 1.0])
def test_measured_speed_follows_the_true_speed(motor, rig, f_hz):
    op = OperatingPoint(tau_ref=2.0, f_hz=f_hz)
    r = run(motor, reference_current(motor, "sin", 2.0), op, rig, revs=1)
    assert_allclose(r.omega_measured()[0, 1:-1], r.omega[0, 1:-1], rtol=5e-3)
