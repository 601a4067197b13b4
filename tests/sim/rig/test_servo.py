"""The drive mode: a servo drive's cascaded motion controller on the simulated rig.

Each test states the physics of the loops it checks, on a motor without cogging (a
balanced sinusoidal back EMF) so that the shaft sees only the drive's torque, the
bearings and the brake: the velocity loop's step response against its design, the
position hold's stiffness, the torque limit, and the drive's measured q current.
"""

import math

import numpy as np
import pytest

from ripplelab.sim.methods import torque_constant
from ripplelab.sim.motor import sinusoidal
from ripplelab.sim.rig import cdu_rig
from ripplelab.sim.rig.params import ideal_current_sensors
from ripplelab.sim.rig.servo import Servo, run_servo


@pytest.fixture(scope="module")
def smooth():
    """8 pole pairs, 4096 states, the cdu motor's fundamental (about 0.14 V·s/rad), no
    cogging."""
    return sinusoidal(P=8, k_peak=0.14, n_enc=4096, name="smooth")


@pytest.fixture(scope="module")
def true_rig():
    """The rig with current chains that read true, and no bearing friction."""
    r = ideal_current_sensors(cdu_rig())
    return r.replace(mechanics=r.mechanics.replace(T_c=0.0, b=0.0))


J = cdu_rig().mechanics.J


def _design_step_rate(servo: Servo, t: np.ndarray) -> float:
    """``1 / t63`` of the velocity loop's design: ``tau = Kv (w* - w_est)`` on an inertia
    ``J``, with the drive's estimator a type-2 PLL whose speed follows the shaft's as
    ``ki / (s^2 + kp s + ki)``; so ``w / w* = Kv (s^2 + kp s + ki) / (J s (s^2 + kp s +
    ki) + Kv ki)``."""
    from scipy import signal

    kv, kp, ki = servo.vel_gain, servo.pll_kp, servo.pll_ki
    num = np.polymul([kv], [1.0, kp, ki])
    den = np.polyadd(np.polymul([J, 0.0], [1.0, kp, ki]), [kv * ki])
    _, y = signal.step((num, den), T=t)
    return 1.0 / float(t[np.argmax(y >= 1.0 - math.exp(-1.0))])


def test_velocity_step_matches_the_loop_design(smooth, true_rig):
    """A proportional velocity loop ``tau = Kv (w* - w)`` on an inertia ``J`` follows a
    step as a first-order lag of bandwidth ``Kv / J`` (60 rad/s here); the drive's
    estimator (a 1000 rad/s PLL) makes the loop of the design a little faster at first
    (68 rad/s to 1 - 1/e of the step). The simulated drive, with its 8 kHz tick, the
    encoder's 4096 states and the 100 kHz current loops, matches the design's rate
    within 10 %, and settles on the set speed (no friction, no steady error)."""
    wc = 60.0
    servo = Servo(vel_gain=J * wc, vel_int_gain=0.0, pos_gain=0.0, torque_limit=20.0)
    step = 3.0
    r = run_servo(
        smooth, servo, rig=true_rig, mode="velocity", vel_set=step, duration=0.2, log_hz=20000
    )
    t, w = r.log["t"], r.log["omega"]
    final = float(np.mean(w[t > 0.15]))
    assert final == pytest.approx(step, rel=0.02)
    measured = 1.0 / float(t[np.argmax(w >= (1 - math.exp(-1)) * final)])
    design = _design_step_rate(servo, np.linspace(0.0, 0.2, 200001))
    assert 60.0 < design < 75.0
    assert measured == pytest.approx(design, rel=0.10)
    assert r.stats["n_limited"] == 0


def test_position_hold_stiffness_is_the_cascade_gain(smooth, true_rig):
    """Without the integrator, a position hold against a torque ``tau0`` (here the
    drive's feed-forward, which a load of ``-tau0`` would balance) settles where the
    cascade's torque ``Kp Kv (p* - p)`` cancels it: a deflection of ``tau0 / (Kp Kv)``,
    the hold's stiffness ``Kp Kv`` Nm/rad. With the integrator the deflection is
    integrated away."""
    kv, kp, tau0 = J * 80.0, 20.0, 0.5
    servo = Servo(vel_gain=kv, vel_int_gain=0.0, pos_gain=kp)
    r = run_servo(
        smooth,
        servo,
        rig=true_rig,
        mode="position",
        pos_set=0.01,
        torque_ff=tau0,
        position=0.01,
        duration=0.6,
    )
    defl = float(np.mean(r.log["theta"][r.log["t"] > 0.4])) - 0.01
    assert tau0 / defl == pytest.approx(kp * kv, rel=0.05)
    servo_i = servo.replace(vel_int_gain=kv * 20.0)
    r = run_servo(
        smooth,
        servo_i,
        rig=true_rig,
        mode="position",
        pos_set=0.01,
        torque_ff=tau0,
        position=0.01,
        duration=1.5,
    )
    late = r.log["theta"][r.log["t"] > 1.2] - 0.01
    assert abs(float(np.mean(late))) < 0.1 * defl
    assert float(np.mean(r.log["vel_int"][r.log["t"] > 1.2])) == pytest.approx(-tau0, rel=0.05)


def test_torque_limit_holds_the_acceleration(smooth, true_rig):
    """A velocity step far beyond what the torque limit allows saturates the command:
    the motor then gives the limit (through ``K_t`` and current loops that read true)
    and the shaft accelerates at ``T_lim / J``."""
    tlim = 2.0
    servo = Servo(
        vel_gain=J * 200.0, vel_int_gain=0.0, pos_gain=0.0, torque_limit=tlim, vel_limit=100.0
    )
    r = run_servo(smooth, servo, rig=true_rig, mode="velocity", vel_set=50.0, duration=0.1)
    t, lg = r.log["t"], r.log
    mid = (t > 0.01) & (t < 0.08)
    assert np.all(np.abs(lg["torque_cmd"][mid]) == pytest.approx(tlim))
    assert float(np.mean(lg["tau_true"][mid])) == pytest.approx(tlim, rel=0.02)
    slope = np.polyfit(t[mid], lg["omega"][mid], 1)[0]
    assert slope == pytest.approx(tlim / J, rel=0.02)
    assert r.stats["n_limited"] > 0.8 * 0.07 * servo.f_ctrl


def test_measured_q_current_and_torque_constant(smooth, true_rig):
    """The drive's torque command becomes ``tau / K_t`` of q current, with ``K_t =
    3/2 mean(k_q)`` (eq. 2.42): on true sensors its measured q current is that, and the
    motor's torque is the command."""
    kt = torque_constant(smooth)
    assert kt == pytest.approx(1.5 * 0.14, rel=1e-3)  # amplitude invariant, balanced
    r = run_servo(
        smooth, Servo(), rig=true_rig, mode="torque", torque_ff=1.0, duration=0.05, brake=0.5
    )
    late = r.log[r.log["t"] > 0.02]
    assert float(np.mean(late["iq_cmd"])) == pytest.approx(1.0 / kt, rel=1e-9)
    assert float(np.mean(late["iq_meas"])) == pytest.approx(1.0 / kt, rel=0.01)
    assert float(np.mean(late["tau_true"])) == pytest.approx(1.0, rel=0.01)


def test_control_rate_ticks(smooth, true_rig):
    """The drive ticks at its own rate: 8 kHz on the rig's 100 kHz gives 8 ticks in
    100 samples; 30 kHz, 3 in 10."""
    for f, n_exp in ((8000.0, 800), (30000.0, 3000)):
        r = run_servo(smooth, Servo(f_ctrl=f), rig=true_rig, mode="velocity", duration=0.1)
        assert r.stats["n_ticks"] == n_exp


def test_bad_inputs_are_refused(smooth):
    with pytest.raises(ValueError, match="mode must be"):
        run_servo(smooth, Servo(), mode="speed", duration=0.1)
    with pytest.raises(ValueError, match="exceeds the rig's current loop"):
        run_servo(smooth, Servo(f_ctrl=2e5), duration=0.1)
    with pytest.raises(ValueError, match="Servo.vel_gain"):
        Servo(vel_gain=-1.0)
    with pytest.raises(ValueError, match="comp_map"):
        run_servo(smooth, Servo(), duration=0.1, comp="iq_linear", comp_map=np.zeros(3))


def test_torque_ramp_and_table_commutation(smooth, true_rig):
    """The drive's torque command moves from 1 to 3 Nm over a 0.1 s ramp from t = 0.05 s;
    commutating by tables ``A + B tau`` with ``A = 0`` and ``B`` the sinusoidal currents
    per Nm gives the same torque as the drive's own sinusoidal commutation."""
    from ripplelab.sim.methods import q_axis

    B = q_axis(smooth) / torque_constant(smooth)
    kw = dict(
        rig=true_rig,
        mode="torque",
        torque_ff=1.0,
        torque_to=(3.0, 0.05, 0.1),
        duration=0.25,
        brake=0.6,
        log_hz=10000,
    )
    foc = run_servo(smooth, Servo(), **kw)
    tab = run_servo(smooth, Servo(), tables=(np.zeros_like(B), B), **kw)
    t, cmd = foc.log["t"], foc.log["torque_cmd"]
    assert np.all(cmd[t < 0.05] == pytest.approx(1.0))
    assert float(np.interp(0.1, t, cmd)) == pytest.approx(2.0, abs=0.01)
    assert np.all(cmd[t > 0.151] == pytest.approx(3.0))
    late = t > 0.2
    assert float(np.mean(tab.log["tau_true"][late])) == pytest.approx(3.0, rel=0.01)
    np.testing.assert_allclose(tab.log["tau_true"], foc.log["tau_true"], atol=0.02)
    with pytest.raises(ValueError, match="tables"):
        run_servo(smooth, Servo(), duration=0.01, tables=(B[:10], B))
