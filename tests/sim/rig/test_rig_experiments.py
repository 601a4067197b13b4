"""The experiments of chapter 7 reproduce the thesis's figures on the default rig."""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ripplelab.sim.rig import (
    THESIS,
    brake_capability,
    current_tracking,
    open_circuit_tests,
    plant_identification,
    torque_proportionality,
)


@pytest.fixture(scope="module")
def open_circuit(motor, rig):
    return open_circuit_tests(motor, rig)


@pytest.fixture(scope="module")
def plant(rig):
    return plant_identification(rig)


def test_back_emf_is_proportional_to_speed(open_circuit):
    """Fig. 7.4: normalised by the instantaneous velocity, the back EMFs at 0.5-1.0 Hz
    agree within 0.2 %."""
    emf, _ = open_circuit
    assert emf.max_error_pct < THESIS["back_emf_max_error_pct"]
    assert emf.k_speed.shape == (6, 4096, 3)
    # the raw waveform does vary: the speed ripples with the cogging (fig. 7.2)
    assert emf.speed_ripple_pct > 2.0
    assert emf.k_true_error_pct < 0.5


def test_back_emf_harmonics_and_truncation(open_circuit, motor):
    """Fig. 7.10: odd harmonics, falling fast; fig. 7.11: about 0.2 % left after the 9th."""
    emf, _ = open_circuit
    h = emf.harmonics[:, 0]
    assert_allclose(h[1], 1.0)
    assert np.all(h[[2, 4, 6, 8, 10]] < 0.005)  # no even harmonics
    assert h[3] > h[5] > h[7] > h[9] > 0.003
    assert 0.1 <= emf.truncation_at_9_pct <= 0.35  # thesis: about 0.2 %
    tr = emf.truncation_pct[:, 0]
    assert np.all(np.diff(tr[1::2]) <= 1e-9)  # each odd harmonic kept lowers the error
    assert tr[1] > 5.0  # a sinusoid alone leaves several % (fig. 7.11 starts near 10 %)


def test_dynamic_cogging_spread_between_speeds(open_circuit, motor, rig):
    """Figs 7.12-7.16: spread between speeds at most 2.5 %, multiples of the 6th
    electrical harmonic dominant, read through the sensor's overall gain of 0.8."""
    _, cog = open_circuit
    assert cog.max_error_pct <= THESIS["cogging_max_error_pct"]
    assert cog.dominant_order == THESIS["cogging_dominant_order"]
    assert cog.harmonics[12] > 0.1 and cog.harmonics[2] > 0.05  # also multiples of 2
    assert_allclose(cog.gain_vs_true, rig.torque_gain, atol=0.02)
    true_peak = np.max(np.abs(motor.tau_cog - motor.tau_cog.mean()))
    assert_allclose(np.max(np.abs(cog.tau_mean)), rig.torque_gain * true_peak, rtol=0.05)


def test_plant_identification_finds_three_samples_of_delay(plant):
    """Fig. 7.6 and eqs 7.1-7.3: Ko = 46.3 A, nu_o = 1.1 ms, delay 3 samples."""
    assert plant.delay_int == THESIS["plant_delay_samples"]
    assert_allclose(plant.delay_samples, 3.0, atol=0.1)
    assert_allclose(plant.Ko, THESIS["plant_gain_A"], rtol=0.01)
    assert_allclose(plant.nu_o, THESIS["plant_rise_time_s"], rtol=0.03)
    band = (plant.f_hz > 10) & (plant.f_hz < 2000)
    assert np.all(plant.coherence[band] > 0.9)
    # the other whole-sample delays fit the phase clearly worse ("approx (nT delay)")
    rms = plant.phase_rms_deg
    assert np.all(np.delete(rms, 3) > 3 * rms[3])


def test_step_response_and_ziegler_nichols_tuning(plant, rig):
    """Fig. 7.7's step settles near 46 A with a 1.1 ms rise; the tuning gives eqs 7.5, 7.7
    and DSP gains 23 >> 5 and 327 >> 12 within one count of truncation (eqs 7.8-7.11)."""
    t_end = plant.t_step[-1]
    expected_end = plant.Ko * (1 - np.exp(-(t_end - plant.tau_o) / plant.nu_o))
    assert_allclose(plant.i_step_model[-1], expected_end)
    assert_allclose(plant.i_step_model[-1], 46.3 * (1 - np.exp(-7e-3 / 1.1e-3)), rtol=0.01)
    assert_allclose(plant.rise_time_63, 1.1e-3, rtol=0.03)
    # the rig's own step (duty 0.5 scaled to 1, true current: Ko is the identified 46.3
    # times the chain's alpha_a) loses 2 t_dead f_s of duty to the dead time
    dead = 2 * rig.plant.t_dead * rig.controller.f_s
    final = rig.plant.Ko * (0.5 - dead) / 0.5
    k63 = np.argmax(plant.i_step_rig > (1 - np.exp(-1)) * final)
    assert_allclose(plant.t_step[k63], 1.1e-3 + 3e-5, rtol=0.02)
    assert_allclose(plant.Kp, THESIS["Kp"], rtol=0.015)
    assert_allclose(plant.Ti, THESIS["Ti_s"], rtol=0.05)
    assert abs(plant.Kp_dsp - THESIS["Kp_dsp"]) <= 1
    assert_allclose(plant.Ki_dsp, THESIS["Ki_dsp"], rtol=0.015)


def test_current_tracking_error_and_duty(motor, rig):
    """Figs 7.8, 7.9: the feedback follows the reference within about 4 %; §7.1.3: the
    bridge never saturates, the pulse width stays at or below 50 % up to 3 Nm. At 5 Nm
    the thesis's own Ko = 46.3 A and ~24 A of peak current already need 52 %: allowed
    up to 60 %."""
    tr = current_tracking(motor, rig)
    assert tr.i_ref.shape == (512, 3)
    assert 1.0 < tr.max_error_pct < 5.0
    assert tr.n_saturated == 0
    low = tr.grid_tau_ref <= 3.0
    assert np.all(tr.grid_duty_state[low] <= THESIS["duty_max"])
    assert tr.duty_max <= 0.65  # plus the cogging current (0.75 Nm peak, Table 7.2)
    assert np.all(tr.grid_duty_sample < rig.plant.duty_max)


def test_torque_is_proportional_to_current(motor, rig):
    """Fig. 7.5: injected harmonics come out in proportion (thesis y = 0.82 x - 0.00047);
    five times the injection, the same gain."""
    res = torque_proportionality(motor, rig)
    assert_allclose(res.slope, THESIS["proportionality_slope"], atol=0.03)
    assert abs(res.intercept) < 1e-3
    assert res.residual_max < 0.05 * res.x.max()
    assert np.ptp(res.gain_per_scale) < 0.01 * res.slope


def test_brake_capability_is_5_nm_at_half_hertz(motor, rig):
    """§7.3: the largest torque the brake could apply at 0.5 Hz was 5 Nm."""
    res = brake_capability(motor, rig)
    assert_allclose(res.max_torque_05hz, THESIS["brake_max_torque_05hz"], rtol=0.01)
    assert np.all(np.diff(res.max_torque) > 0)  # more torque at higher speed
    # the run at the limit: the true torque is alpha ~ 1.03 of the set-point through the
    # uncalibrated current chain, so the brake at full strength settles a little faster
    assert 0.5 <= res.sim_f_hz <= 0.5 * 1.04
    assert 0.99 < res.sim_strength <= 1.0
    assert "brake cannot hold" in res.over_limit_error


def test_summaries_are_plain_json(open_circuit, plant):
    for r in (*open_circuit, plant):
        s = json.loads(json.dumps(r.summary()))
        assert "thesis" in s
        d = r.to_dict()
        json.dumps(d)
