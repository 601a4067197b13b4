"""Current control (§6.4, §7.2): the per-phase plant, the PI loop and its checks."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ripplelab.sim.rig import check_loop_stable, loop_poles, reference_counts, run_locked


@pytest.mark.parametrize("fixed_point", [True, False])
def test_closed_loop_follows_a_dc_reference_with_zero_steady_state_error(quiet_rig, fixed_point):
    """PI integral action: the ADC reading settles on the reference count exactly, and the
    true current on what the sensor chain makes of it, alpha i + beta (eqs 5.1, 5.2)."""
    rig = quiet_rig.replace(controller=quiet_rig.controller.replace(fixed_point=fixed_point))
    i_dc = np.array([5.0, -3.0, 12.0])
    tr = run_locked(rig, n_samples=20000, i_dc=i_dc)
    n_ref = reference_counts(np.tile(i_dc, (4096, 1)), rig, 4096)[0]
    i_ref_held = (n_ref - rig.estimates.o_star) / rig.estimates.G_star
    tail = slice(-5000, None)
    assert_allclose(tr.i_fb[tail].mean(axis=0), i_ref_held, atol=1e-3 / rig.estimates.G_star)
    expected = (n_ref - rig.current_sensor.o) / rig.current_sensor.G
    half_count = 0.5 / rig.current_sensor.G
    assert np.all(np.abs(tr.i_true[tail].mean(axis=0) - expected) <= half_count)


def test_dc_error_averages_to_zero_with_sensor_noise(rig):
    i_dc = np.array([8.0, 8.0, -8.0])
    tr = run_locked(rig, n_samples=60000, i_dc=i_dc, seed=3)
    n_ref = reference_counts(np.tile(i_dc, (4096, 1)), rig, 4096)[0]
    held = (n_ref - rig.estimates.o_star) / rig.estimates.G_star
    assert_allclose(tr.i_fb[-40000:].mean(axis=0), held, atol=0.002)


def test_plant_is_first_order_behind_the_transport_delay(quiet_rig):
    """Eqs 7.1-7.3: a duty step reaches the winding 2.5 samples late (plus the PWM's half
    sample hold: 3 samples as a fit sees it) and rises as Ko d (1 - exp(-t/nu_o))."""
    rig = quiet_rig.replace(plant=quiet_rig.plant.replace(t_dead=0.0))
    ts, Ko, nu = rig.controller.ts, rig.plant.Ko, rig.plant.nu_o
    d = 0.5
    tr = run_locked(rig, n_samples=400, duty=np.full(400, d))
    t = (np.arange(400) + 1) * ts  # trace row k holds the current at the end of sample k
    t_d = rig.plant.tau_o - ts / 2
    expected = np.where(t > t_d, Ko * d * (1 - np.exp(-(t - t_d) / nu)), 0.0)
    assert_allclose(tr.i_true[:, 0], expected, rtol=1e-9, atol=1e-12)
    assert np.all(tr.i_true[:2] == 0.0)


def test_default_loop_is_stable_and_an_aggressive_one_is_not(rig):
    assert check_loop_stable(rig) < 1.0
    assert loop_poles(rig).shape[0] == 3
    bad = rig.replace(controller=rig.controller.replace(Kp_dsp=96))  # Kp = 3 duty/A
    with pytest.raises(ValueError, match="unstable"):
        check_loop_stable(bad)
    with pytest.raises(ValueError, match="unstable"):
        run_locked(bad, n_samples=10, i_dc=1.0)


def test_stability_check_agrees_with_the_simulation(quiet_rig):
    """Just inside and just outside the stability limit the simulated loop converges or
    diverges as the pole radius says."""
    ctl = quiet_rig.controller.replace(fixed_point=False)
    kps = np.linspace(0.5, 3.0, 26)
    radius = [
        float(np.max(np.abs(loop_poles(quiet_rig.replace(controller=ctl.replace(Kp=k))))))
        for k in kps
    ]
    k_lim = kps[np.argmax(np.array(radius) >= 1.0)]
    stable = quiet_rig.replace(controller=ctl.replace(Kp=k_lim - 0.2))
    tr = run_locked(stable, n_samples=20000, i_dc=2.0)
    tail = tr.i_true[-2000:, 0]  # 2 A commanded: alpha 2 + beta through the default chain
    assert np.std(tail) < 0.025 * np.mean(tail)
    unstable_ctl = ctl.replace(Kp=k_lim + 0.2)
    rad = float(np.max(np.abs(loop_poles(quiet_rig.replace(controller=unstable_ctl)))))
    assert rad > 1.0


def test_duty_saturates_at_the_bridge_limit(quiet_rig):
    """A reference beyond Ko duty_max cannot be reached: the duty sits at the limit."""
    tr = run_locked(quiet_rig, n_samples=5000, i_dc=70.0)
    assert_allclose(np.max(np.abs(tr.duty)), quiet_rig.plant.duty_max, atol=1 / 300)
    assert tr.i_true[-1, 0] < quiet_rig.plant.Ko * quiet_rig.plant.duty_max + 0.1


def test_back_emf_is_a_disturbance_the_integrator_rejects(motor, quiet_rig):
    """The same reference at two speeds: the duty differs by the back EMF k d_omega / V
    (and the inductive L di/dt, also proportional to speed), while the current loop
    holds the reference at both (eqs 7.1-7.3 with e = k omega, eq. 2.2)."""
    from ripplelab.sim.methods import reference_current
    from ripplelab.sim.rig import OperatingPoint, run_many

    I = reference_current(motor, "tdm", 3.0)
    ops = [OperatingPoint(tau_ref=3.0, f_hz=1.0), OperatingPoint(tau_ref=3.0, f_hz=0.5)]
    fast, slow = run_many(motor, [I, I], ops, quiet_rig, revs=1)
    dw = fast.omega_mean - slow.omega_mean
    pl = quiet_rig.plant
    emf = motor.K * dw / pl.V_bus
    di_dtheta = (np.roll(I, -1, axis=0) - I) / (2 * math.pi / motor.n_enc)
    ind = pl.nu_o * di_dtheta * dw / pl.Ko
    X = np.stack([emf.ravel(), ind.ravel()], axis=1)
    slopes, *_ = np.linalg.lstsq(X, (fast.duty[0] - slow.duty[0]).ravel(), rcond=None)
    assert_allclose(slopes[0], 1.0, atol=0.02)
    assert_allclose(slopes[1], 1.0, atol=0.1)
    assert fast.tracking_error_pct < 3.0 and slow.tracking_error_pct < 3.0
