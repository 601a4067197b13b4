"""Any motor on the rig: pole count and encoder resolution follow the motor's tables.

The 10-pole example motor (5 pole pairs) on 4000 states — not a power of two, so a
binary absolute encoder — and an 8-pole motor on 1024 states (a 10-bit Gray-code
encoder, §6.5.2) run on the cdu rig's other parts. The physics checked: the rig's true
torque is eq. 2.3 with the currents the sensor chains really make of the reference,
``alpha i_ref + beta`` (eqs 5.1–5.2); SIN leaves the pulsating torque at the 6th
electrical order and its multiples (Table 2.1), 6·k·P mechanical; TDM removes those
orders and leaves only what the rig's current errors make; the mean torque is the
set-point (the brake holds it, eq. B.1); the reference follows the encoder state
exactly across the whole revolution.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from ripplelab.sim.methods import reference_current
from ripplelab.sim.rig import (
    Encoder,
    OperatingPoint,
    check_rig_request,
    reference_counts,
    rig_for,
    run_method,
    to_gray,
)
from ripplelab.sim.spec import load_motor, motor_from_spec

EXAMPLES = Path(__file__).resolve().parents[3] / "examples"
TAU = 3.0
F_HZ = 1.0


@pytest.fixture(scope="module")
def ten_pole():
    return load_motor(EXAMPLES / "ten-pole.json")


@pytest.fixture(scope="module")
def ten_pole_runs(ten_pole):
    rig = rig_for(ten_pole)
    op = OperatingPoint(tau_ref=TAU, f_hz=F_HZ)
    return rig, {m: run_method(ten_pole, m, op, rig, revs=1, seed=3) for m in ("sin", "tdm")}


def _amp(x: np.ndarray, order: int) -> float:
    """Amplitude of mechanical order ``order`` of one revolution's series (Nm)."""
    return float(np.abs(np.fft.rfft(x))[order] * 2.0 / x.size)


def _predicted(motor, rig, i_ref: np.ndarray) -> np.ndarray:
    """Eq. 2.3 with the true currents ``alpha i_ref + beta`` (eqs 5.1–5.2)."""
    return np.sum((rig.alpha * i_ref + rig.beta) * motor.K, axis=1) + motor.tau_cog


def test_the_encoder_follows_the_table_length(ten_pole):
    """4000 states: binary output; 4096 and 1024: Gray code (§6.5.2)."""
    rig = rig_for(ten_pole)
    assert rig.encoder.n_states == 4000 and not rig.encoder.gray
    assert rig.encoder.bits is None
    assert Encoder().gray and Encoder().bits == 12
    assert Encoder(n_states=1024).bits == 10
    # a reflected binary code is cyclic only over 2^n states: over 4000 the wrap
    # 3999 -> 0 changes several bits, which is why such an encoder outputs binary
    assert bin(int(to_gray(3999)) ^ int(to_gray(0))).count("1") > 1
    assert bin(int(to_gray(4095)) ^ int(to_gray(0))).count("1") == 1
    # the rest of the rig is the cdu rig's
    assert rig.replace(encoder=Encoder()) == rig_for(load_motor(EXAMPLES / "trapezoid.json"))


@pytest.mark.parametrize("n", [4000, 4096, 1000, 12])
def test_encoder_state_is_the_floor_of_the_angle(n):
    """state = floor(theta N / 2 pi) mod N, at both sides of every edge and for angles
    past a revolution either way."""
    enc = Encoder(n_states=n)
    s = np.arange(n)
    edge = 2 * np.pi * s / n
    eps = 1e-9
    assert_array_equal(enc.state(edge + eps), s)
    assert_array_equal(enc.state(edge - eps), (s - 1) % n)
    assert_array_equal(enc.state(edge + 0.5 * 2 * np.pi / n + 2 * np.pi * 3), s)
    assert_array_equal(enc.state(edge + 0.5 * 2 * np.pi / n - 2 * np.pi), s)


def test_reference_follows_the_state_exactly(ten_pole_runs, ten_pole):
    """Every one of the 4000 logged rows carries the table entry of its own state (in
    ADC counts through the controller's estimate, §6.4.3), across the wrap 3999 -> 0."""
    rig, runs = ten_pole_runs
    r = runs["tdm"]
    I = reference_current(ten_pole, "tdm", TAU)
    counts = reference_counts(I, rig, 4000)
    want = (counts - rig.estimates.o_star) * rig.estimates.w_star
    assert r.i_ref.shape == (1, 4000, 3)
    assert_allclose(r.i_ref[0], want, rtol=0, atol=1e-12)
    # the state edges are where the true angle crosses k 2 pi / N: their spacing gives
    # the true speed
    dt = np.diff(r.t[0])
    omega_edges = 2 * np.pi / 4000 / dt
    omega_mid = 0.5 * (r.omega[0, 1:] + r.omega[0, :-1])
    assert_allclose(omega_edges, omega_mid, rtol=2e-3)


def test_rig_torque_is_eq_2_3_with_the_true_currents(ten_pole_runs, ten_pole):
    """The rig's true torque is sum (alpha i + beta) k + tau_cog: within 2 % of SIN's
    pulsating torque (the rest is current tracking, dead time and ADC quantisation)."""
    rig, runs = ten_pole_runs
    for name, r in runs.items():
        pred = _predicted(ten_pole, rig, r.i_ref[0])
        err = np.std(r.tau_true[0] - pred)
        assert err < 0.02 * np.std(runs["sin"].tau_true[0]), name


def test_sin_pulsates_at_six_k_electrical_orders(ten_pole_runs, ten_pole):
    """SIN on a back EMF with 5th, 7th and 11th harmonics and cogging at the 6th and 12th
    electrical: torque at 6 P = 30 and 12 P = 60 mechanical, of the size the tables
    predict for the ideal current (Table 2.1)."""
    _, runs = ten_pole_runs
    P = ten_pole.P
    I = reference_current(ten_pole, "sin", TAU)
    ideal = np.sum(I * ten_pole.K, axis=1) + ten_pole.tau_cog
    tt = runs["sin"].tau_true[0]
    for k in (1, 2):
        order = 6 * k * P
        assert _amp(ideal, order) > 0.02
        assert_allclose(_amp(tt, order), _amp(ideal, order), rtol=0.03)
    # no other order of the ideal SIN torque below the 12th electrical
    others = [o for o in range(1, 12 * P) if o % (6 * P)]
    assert max(_amp(ideal, o) for o in others) < 1e-6


def test_tdm_removes_them_and_leaves_the_rig_errors(ten_pole_runs, ten_pole):
    """TDM takes the 6·k·P orders below 5 % of SIN's; what stays is what the rig's
    current errors make (alpha, beta: the 1st electrical order P and the offsets times
    the 5th and 7th back-EMF harmonics, 5P and 7P)."""
    rig, runs = ten_pole_runs
    P = ten_pole.P
    sin, tdm = runs["sin"].tau_true[0], runs["tdm"].tau_true[0]
    for k in (1, 2):
        assert _amp(tdm, 6 * k * P) < 0.05 * _amp(sin, 6 * k * P)
    pred = _predicted(ten_pole, rig, runs["tdm"].i_ref[0])
    for o in (P, 5 * P, 7 * P):
        assert_allclose(_amp(tdm, o), _amp(pred, o), rtol=0.05)
    assert runs["tdm"].metrics()["pulsating_pct_true"] < runs["sin"].metrics()["pulsating_pct_true"]
    # the measured torque (piezos, datasheet gain) shows the same, well below resonance
    meas = runs["sin"].tau_meas[0] / rig.torque_gain
    assert_allclose(_amp(meas, 6 * P), _amp(sin, 6 * P), rtol=0.03)


def test_mean_torque_is_the_set_point(ten_pole_runs, ten_pole):
    """The brake is set for the set-point (eq. B.1); the motor's mean torque is the
    set-point scaled by the rig's current gain errors (alpha about 1.015)."""
    rig, runs = ten_pole_runs
    for r in runs.values():
        tt = r.tau_true[0]
        assert_allclose(tt.mean(), TAU, rtol=0.03)
        assert_allclose(tt.mean(), _predicted(ten_pole, rig, r.i_ref[0]).mean(), rtol=1e-3)
        assert_allclose(r.metrics()["f_hz_mean"], F_HZ, rtol=0.03)


def _eight_pole_1024():
    return motor_from_spec(
        {
            "name": "eight-pole 1024",
            "pole_pairs": 4,
            "encoder_states": 1024,
            "back_emf": {
                "harmonics": [
                    {"order": 1, "amplitude": 0.2, "phase_deg": 0},
                    {"order": 5, "amplitude": 0.01, "phase_deg": 0},
                ]
            },
            "cogging": {"harmonics": [{"order": 6, "amplitude": 0.1, "phase_deg": 0}]},
        }
    )


def test_a_gray_coded_1024_state_motor_runs():
    """An 8-pole motor on a 10-bit Gray-code encoder: SIN's 6th electrical order (24th
    mechanical) as predicted, TDM removes it to the current loop's tracking error (under
    0.01 Nm, as on the 10-pole motor), the reference follows the state."""
    m = _eight_pole_1024()
    rig = rig_for(m)
    assert rig.encoder.gray and rig.encoder.n_states == 1024
    op = OperatingPoint(tau_ref=2.0, f_hz=1.0)
    sin = run_method(m, "sin", op, rig, revs=1, seed=5)
    tdm = run_method(m, "tdm", op, rig, revs=1, seed=5)
    I = reference_current(m, "sin", 2.0)
    ideal = np.sum(I * m.K, axis=1) + m.tau_cog
    assert_allclose(_amp(sin.tau_true[0], 24), _amp(ideal, 24), rtol=0.05)
    assert _amp(tdm.tau_true[0], 24) < 0.1 * _amp(sin.tau_true[0], 24)
    assert abs(_amp(tdm.tau_true[0], 24) - _amp(_predicted(m, rig, tdm.i_ref[0]), 24)) < 0.01
    want = (reference_counts(I, rig, 1024) - rig.estimates.o_star) * rig.estimates.w_star
    assert_allclose(sin.i_ref[0], want, rtol=0, atol=1e-12)


def test_six_poles_on_1024_states_is_refused_with_the_fix():
    """3 pole pairs do not divide 1024 states: electrical revolutions would differ."""
    with pytest.raises(ValueError, match="not divisible by the 3 pole pairs"):
        motor_from_spec(
            {
                "pole_pairs": 3,
                "encoder_states": 1024,
                "back_emf": {"harmonics": [{"order": 1, "amplitude": 0.2, "phase_deg": 0}]},
            }
        )
    with pytest.raises(ValueError, match=r"motor: 1024 encoder states .* e\.g\. 1023 or 1026"):
        check_rig_request(pole_pairs=3, n_enc=1024)
    check_rig_request(pole_pairs=3, n_enc=1026, speeds_hz=[1.0], torques=[3.0])


def test_refusals_name_field_and_fix():
    """§6.3.2: the first pulsating order 6 P f must stay below f_n / 5; the brake
    holds at most its eq. B.1 torque plus friction; the encoder must resolve 2L = 18
    electrical orders."""
    from ripplelab.sim.rig import resonance_speed_hz

    f_res = resonance_speed_hz(5)
    assert_allclose(f_res, 756.0 / (5 * 6 * 5))
    check_rig_request(pole_pairs=5, n_enc=4000, speeds_hz=[0.99 * f_res], torques=[3.0])
    with pytest.raises(ValueError, match=r"f_hz: at 5\.1 Hz .* at 153 Hz.*run at 5\.04 Hz or less"):
        check_rig_request(pole_pairs=5, n_enc=4000, speeds_hz=[5.1], names={"speed": "f_hz"})
    with pytest.raises(ValueError, match=r"--torque: 7 Nm at 0\.5 Hz is beyond the brake"):
        check_rig_request(
            pole_pairs=5, n_enc=4000, speeds_hz=[0.5], torques=[7.0], names={"torque": "--torque"}
        )
    with pytest.raises(ValueError, match="too coarse.*give at least 296 states"):
        check_rig_request(pole_pairs=8, n_enc=256)
    with pytest.raises(ValueError, match="states per control sample"):
        check_rig_request(pole_pairs=1, n_enc=1 << 20, speeds_hz=[0.5])
    assert math.isclose(resonance_speed_hz(8), 3.15)
