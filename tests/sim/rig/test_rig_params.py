"""Rig parameters: thesis defaults, tolerances, tuning rules and validation."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ripplelab.sim.rig import (
    Brake,
    CurrentController,
    CurrentSensor,
    Mechanics,
    Plant,
    Rig,
    TorqueSensor,
    cdu_rig,
    dsp_gains,
)


def test_defaults_are_the_thesis_values(rig):
    """Eqs 7.1-7.3, 7.5, 7.7-7.11, 7.16, 7.19, 7.20-7.23 and appendix B.2."""
    # eq. 7.1's 46.3 A is what phase a's uncalibrated chain reads: the truth is alpha_a x
    assert_allclose(rig.plant.Ko / rig.alpha[0], 46.3, rtol=1e-4)
    assert rig.plant.nu_o == 1.1e-3 and rig.plant.tau_o == 3.0e-5
    assert rig.controller.f_s == 100e3 and rig.controller.Kp == 0.72 and rig.controller.Ti == 9e-5
    c = rig.controller
    assert (c.Kp_dsp, c.p_shift, c.Ki_dsp, c.i_shift) == (23, 5, 327, 12)
    assert rig.estimates.G_star == 22.8 and rig.estimates.o_star == 2276
    assert rig.estimates.u_star == 1.10
    assert rig.torque_sensor.S == 0.109 and rig.torque_sensor.arm == 0.120
    assert rig.torque_sensor.f_n == 756.0
    assert rig.encoder.n_enc == 4096
    assert rig.plant.V_bus == 24.0


def test_datasheet_chain_gives_eqs_7_16_and_7_19():
    """0.625 V/25 A x 2/3 x 4096/3 counts/V = 22.76 counts/A; 2.5 V = 2275.6 counts."""
    nominal = CurrentSensor(e_lem=0, e_div=0, e_adc=0, V_os=0, n_os=0)
    assert_allclose(nominal.G, 22.756, atol=1e-3)
    assert_allclose(nominal.o, 2275.56, atol=1e-2)
    assert_allclose(np.round(nominal.G, 1), 22.8)  # eq. 7.16 as printed


def test_sensor_errors_are_within_the_parts_tolerances(rig):
    """Every part of the default chain is within its datasheet limit (LTS 25-NP, 1 %
    resistors, F2812 ADC); the uncalibrated ADC's gain error makes alpha 1–2 % off in
    every phase and its offset, with the LEMs', about an ampere of beta (§7.4.1 calibrates
    none of it)."""
    from ripplelab.sim.rig.tolerance import PartTolerances

    cs = rig.current_sensor
    assert PartTolerances().violations(cs) == []
    assert max(abs(e) for e in cs.e_lem) <= 0.007  # LTS 25-NP accuracy
    assert max(abs(v) for v in cs.V_os) <= 0.025  # LTS 25-NP offset at 0 A
    assert np.all(np.abs(rig.alpha - 1.0) > 0.01)  # the uncalibrated ADC's gain error
    assert not np.allclose(rig.alpha, rig.alpha[0])  # the phases differ: a current imbalance
    assert np.ptp(rig.beta) > 0.5  # and differ in offset by more than the channel spread


def test_true_current_is_alpha_i_plus_beta(rig):
    """Eqs 5.1, 5.2: the sensor chain turns a reference i into alpha i + beta."""
    i_ref = np.array([10.0, -5.0, 2.0])
    n_ref = i_ref * rig.estimates.G_star + rig.estimates.o_star  # §6.4.3
    i_true = (n_ref - rig.current_sensor.o) / rig.current_sensor.G
    assert_allclose(i_true, rig.alpha * i_ref + rig.beta)


def test_torque_sensor_overall_gain_is_about_0_8(rig):
    """§7.5.1: the measured torque is about 0.8 of the true one with the datasheet u*."""
    assert_allclose(rig.torque_gain, 0.8, atol=0.01)


def test_ziegler_nichols_reaction_curve_rules():
    """Eqs 7.4, 7.6 on the identified plant (eqs 7.1-7.3): Kp ~ 0.72, Ti = 9e-5 s."""
    c = CurrentController.ziegler_nichols(Ko=46.3, tau_o=3.0e-5, nu_o=1.1e-3)
    assert_allclose(c.Kp, 0.9 * 1.1e-3 / (46.3 * 3.0e-5))
    assert_allclose(c.Kp, 0.72, rtol=0.015)
    assert_allclose(c.Ti, 9e-5)


def test_dsp_gains_are_eqs_7_8_to_7_11():
    """Kp_dsp = Kp 2^5 = 23 and Ki_dsp = Kp/Ti 2^12 ts = 327, truncated."""
    assert dsp_gains(Kp=0.72, Ti=9e-5, f_s=100e3) == (23, 327)
    kp, kits = CurrentController(fixed_point=True).gains
    assert_allclose(kp, 23 / 32)
    assert_allclose(kits, 327 / 4096)
    assert_allclose(kits, 0.72 * 1e-5 / 9e-5, rtol=0.003)  # the same loop as floating point


def test_schieber_brake_reproduces_fig_B2_range():
    """Eq. B.1, five poles: 3-9 Nm at 0.5 Hz over the conductivity and flux ranges."""
    w = 2 * math.pi * 0.5
    low = Brake(sigma=1.734e7, B_z=0.8).torque(w)
    high = Brake(sigma=2.764e7, B_z=1.1).torque(w)
    assert 2.5 < low < 3.5
    assert 8.0 < high < 9.5


def test_default_brake_values_lie_in_the_thesis_ranges(rig):
    assert 1.734e7 <= rig.brake.sigma <= 2.764e7
    assert 0.8 <= rig.brake.B_z <= 1.1


def test_brake_torque_is_proportional_to_speed(rig):
    """Eq. B.1: T = c omega, c independent of speed; strength scales it."""
    w = np.array([0.5, 1.0, 2.0, 4.0]) * 2 * math.pi
    T = rig.brake.torque(w)
    assert_allclose(T / w, rig.brake.c)
    assert_allclose(rig.brake.torque(w, 0.25), 0.25 * T)
    with pytest.raises(ValueError, match="strength"):
        rig.brake.torque(w, 1.5)


def test_default_brake_capability_is_5_nm_at_half_hertz(rig):
    """§7.3: the largest torque at 0.5 Hz was 5 Nm."""
    assert_allclose(rig.max_torque(0.5), 5.0, rtol=0.005)


@pytest.mark.parametrize(
    ("factory", "kwargs", "match"),
    [
        (Plant, {"Ko": -1.0}, "Ko"),
        (Plant, {"nu_o": 0.0}, "nu_o"),
        (Plant, {"duty_max": 1.5}, "duty_max"),
        (CurrentController, {"Kp_dsp": 0}, "Kp_dsp"),
        (CurrentController, {"Ti": float("nan")}, "Ti"),
        (CurrentSensor, {"e_lem": (0.0, 0.7, 0.0)}, "gain errors"),
        (CurrentSensor, {"e_div": (0.0, 0.0)}, "one per phase"),
        (TorqueSensor, {"f_n": -756.0}, "f_n"),
        (Mechanics, {"J_rotor": 0.0}, "J_rotor"),
        (Brake, {"m": 0.09}, "disk"),
    ],
)
def test_invalid_parameters_are_rejected(factory, kwargs, match):
    with pytest.raises(ValueError, match=match):
        factory(**kwargs)


def test_rig_rejects_a_delay_outside_the_sampling_range():
    with pytest.raises(ValueError, match="tau_o"):
        Rig(plant=Plant(tau_o=1e-6))
    with pytest.raises(ValueError, match="plant"):
        Rig(plant="not a plant")


def test_preset_is_the_cdu_rig():
    """PRESETS["cdu"] builds the cdu rig; rigs compare by their parts' values, so a rig
    with one part changed (the housing resonance of appendix B.2) is another rig."""
    from dataclasses import replace

    from ripplelab.sim.rig import PRESETS

    rig = cdu_rig()
    assert PRESETS["cdu"]() == rig and rig.name == "cdu"
    assert rig.torque_sensor.f_n == 756.0
    assert replace(rig, torque_sensor=replace(rig.torque_sensor, f_n=700.0)) != rig


def test_cdu_winding_is_the_one_its_chain_identifies_as_46_3_A():
    """Eq. 7.1's 46.3 A was read through phase a's uncalibrated chain (1/alpha_a of the
    truth): the preset's winding is 46.3 alpha_a of its own chain, and another chain gives
    another winding through the same rule."""
    from ripplelab.sim.rig import CurrentSensor, cdu_rig
    from ripplelab.sim.rig.params import KO_IDENTIFIED, winding_gain
    from ripplelab.sim.rig.tolerance import with_chain

    rig = cdu_rig()
    assert_allclose(rig.plant.Ko, KO_IDENTIFIED * rig.alpha[0], rtol=1e-15)
    assert rig.plant.Ko == Rig().plant.Ko
    other = CurrentSensor(e_lem=(0.005, 0.0, 0.0), n_os=(0.0, 0.0, 0.0))
    r2 = with_chain(rig, other)
    assert r2.plant.Ko == winding_gain(other, rig.estimates)
    assert_allclose(r2.plant.Ko / r2.alpha[0], 46.3, rtol=1e-15)
    assert abs(r2.plant.Ko - rig.plant.Ko) > 0.1  # 0.5 % less gain in phase a
