"""Shaft, brake, friction, external drive, and the energy balance (§6.3, §7.1.1, B.1)."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ripplelab.sim.methods import reference_current
from ripplelab.sim.rig import OperatingPoint, run, run_many, run_open_circuit


def test_back_emf_power_equals_mechanical_power(motor, rig):
    """sum_p e_p i_p = omega sum_p k_p i_p (eqs 2.2, 2.3): the electrical energy into the
    back EMFs is the mechanical work of the electromagnetic torque, within 0.5 %."""
    for method, tau, f in (("tdm", 3.0, 0.75), ("sin", 5.0, 1.0)):
        r = run(
            motor,
            reference_current(motor, method, tau),
            OperatingPoint(tau_ref=tau, f_hz=f),
            rig,
            revs=1,
        )
        assert r.energy_mech > 0
        assert abs(r.energy_emf - r.energy_mech) <= 0.005 * r.energy_mech


def test_speed_settles_where_motor_torque_meets_brake_and_friction(motor, rig):
    """The set-point and brake strength fix the speed (eq. B.1): the run starts and stays
    at the torque balance, and the speed comes out near the set speed."""
    ops = [OperatingPoint(tau_ref=t, f_hz=f) for t, f in ((1.0, 0.5), (3.0, 0.75), (5.0, 1.0))]
    runs = run_many(
        motor, [reference_current(motor, "tdm", o.tau_ref) for o in ops], ops, rig, revs=1
    )
    for o, r in zip(ops, runs, strict=True):
        # over a revolution J w dw/dtheta averages to zero, so the balance holds for
        # position averages: mean_theta(tau) = c s mean_theta(w) + friction (the log is
        # position-based; the time-mean speed is lower where the speed ripples)
        w = r.omega.mean()
        assert_allclose(w, r.omega_settle, rtol=2e-3)
        # the true torque is alpha ~ 1.03 of the set-point through the uncalibrated chain
        assert_allclose(r.f_hz_mean, o.f_hz, rtol=0.04)
        load = r.strength * rig.brake.c * w + rig.mechanics.friction(w)
        assert_allclose(r.tau_true.mean(), load, rtol=5e-3)


def test_brake_strength_scales_with_torque_over_speed(motor, rig):
    """Brake torque proportional to speed: holding twice the torque at the same speed
    needs about twice the strength, and the same torque at twice the speed half."""
    ops = [
        OperatingPoint(tau_ref=2.0, f_hz=0.5),
        OperatingPoint(tau_ref=4.0, f_hz=0.5),
        OperatingPoint(tau_ref=2.0, f_hz=1.0),
    ]
    runs = run_many(
        motor, [reference_current(motor, "tdm", o.tau_ref) for o in ops], ops, rig, revs=1
    )
    s = np.array([r.strength for r in runs])
    fric = [rig.mechanics.friction(o.omega) for o in ops]
    assert_allclose(
        s * rig.brake.c * np.array([o.omega for o in ops]),
        [o.tau_ref - f for o, f in zip(ops, fric, strict=True)],
    )
    assert_allclose(s[1] / s[0], (4.0 - fric[1]) / (2.0 - fric[0]))
    assert_allclose(s[2] / s[0], 0.5 * (2.0 - fric[2]) / (2.0 - fric[0]))


def test_external_drive_shows_the_speed_ripple_of_the_cogging(motor, rig):
    """§7.1.1: the raw back EMF's shape varies because cogging makes the speed ripple."""
    (with_cog,) = run_open_circuit(motor, 0.5, rig, revs=1)
    (no_cog,) = run_open_circuit(motor.with_cogging(None), 0.5, rig, revs=1)
    ripple = lambda r: float(np.ptp(r.omega) / r.omega.mean())  # noqa: E731
    assert ripple(with_cog) > 0.02
    assert ripple(no_cog) < 0.002
    assert_allclose(with_cog.f_hz_mean, 0.5, rtol=0.01)
    # the cogging ripple is at the cogging's harmonics: the 6th electrical dominates
    spec = np.abs(np.fft.rfft(with_cog.omega[0] - with_cog.omega[0].mean()))
    assert np.argmax(spec[1:200]) + 1 in (6 * motor.P, 2 * motor.P, 4 * motor.P)


def test_open_circuit_currents_are_zero_and_the_voltage_is_the_back_emf(motor, quiet_rig):
    (r,) = run_open_circuit(motor, 0.7, quiet_rig, revs=1)
    assert np.all(r.i_true == 0.0)
    k = r.v / r.omega[:, :, None]
    assert_allclose(k[0], motor.K, atol=2e-4)


def test_friction_only_opposes_motion(rig):
    m = rig.mechanics
    assert m.friction(1.0) > 0 > m.friction(-1.0)
    assert_allclose(m.friction(2 * math.pi), m.T_c + m.b * 2 * math.pi)


def test_load_dependent_cogging_scales_with_the_electromagnetic_torque(motor, rig):
    """§3.2.5 (off by default): with kappa the cogging the shaft feels is
    tau_cog (1 + kappa tau_em / T_ref); at 5 Nm with kappa = 0.2 the 6th-electrical cogging
    harmonic is 20 % larger than at no load, and kappa = 0 is the plain rig."""
    from ripplelab.sim.rig import LoadCogging

    op = OperatingPoint(tau_ref=5.0, f_hz=1.0)
    I = reference_current(motor, "tdm", 5.0)
    plain = run_many(motor, [I], [op], rig, revs=1)[0]
    loaded = run_many(motor, [I], [op], rig.replace(load_cogging=LoadCogging(kappa=0.2)), revs=1)[0]
    d = loaded.tau_true[0] - plain.tau_true[0]
    n, h = motor.n_enc, 6 * motor.P
    amp = abs(np.fft.rfft(d)[h]) * 2 / n
    cog = abs(np.fft.rfft(motor.tau_cog)[h]) * 2 / n
    tau_em = np.mean(plain.tau_true) - np.mean(motor.tau_cog)
    assert_allclose(amp, 0.2 * tau_em / 5.0 * cog, rtol=0.05)
    with pytest.raises(ValueError, match="kappa"):
        LoadCogging(kappa=2.0)
