"""The drives' calibration procedures, each as its firmware does it, on the simulated rig.

Each test states what the procedure does and checks it on a rig where the answer is known:
current chains that read true and no bearing friction (so that the torque a hold needs
is the cogging's), or a known friction (which the directions should cancel).
"""

import math

import numpy as np
import pytest

from ripplelab.sim.methods import torque_constant
from ripplelab.sim.motor import cdu_motor, sinusoidal
from ripplelab.sim.peers import (
    LearntMap,
    against_cogging,
    calibrate_moteus,
    calibrate_odrive,
    learn_online,
    moteus_servo,
    odrive_servo,
)
from ripplelab.sim.peers.maps import Cost
from ripplelab.sim.peers.moteus import histogram, quantise
from ripplelab.sim.rig import cdu_rig
from ripplelab.sim.rig.params import ideal_current_sensors


@pytest.fixture(scope="module")
def motor():
    return cdu_motor()


@pytest.fixture(scope="module")
def true_rig():
    """Current chains that read true, no bearing friction."""
    r = ideal_current_sensors(cdu_rig())
    return r.replace(mechanics=r.mechanics.replace(T_c=0.0, b=0.0))


@pytest.fixture(scope="module")
def odrive_on_true_rig(motor, true_rig):
    return calibrate_odrive(motor, true_rig, odrive_servo(true_rig))


def test_odrive_map_is_the_holding_torque(motor, true_rig, odrive_on_true_rig):
    """ODrive's map holds, at each of 3600 bins, the velocity integrator's torque once the
    position loop has settled there: with true sensors and no friction that is what
    holds the rotor against its cogging, ``-tau_cog``. The firmware samples on the first
    tick within one count of the target at (snapped) zero estimated speed, while the
    rotor still approaches from below, and applies bin k over [k, k+1)/3600 turn: the map
    is ``-tau_cog`` about two encoder states late. Measured: correlation 0.984, RMS error
    17.8 % of the cogging's; with that shift fitted out, 6.8 %. (The goal of 5 %
    without the shift is not reached: the lag is the firmware's sampling rule.)"""
    L = odrive_on_true_rig
    assert L.values.shape == (3600,)
    assert L.cost.revolutions == pytest.approx(1.0, abs=0.15)  # one pass, forwards
    assert 30.0 < L.cost.sim_s < 300.0  # the guide's "about 1 minute" on a small motor
    comp = L.per_state(motor.n_enc)
    v = against_cogging(comp, motor.tau_cog)
    assert v["correlation"] > 0.98
    assert v["rms_error_pct"] < 20.0
    g = np.gradient(motor.tau_cog)  # Nm per state
    e = comp + motor.tau_cog
    A = np.c_[g, np.ones_like(g)]
    (lag, _), *_ = np.linalg.lstsq(A, e, rcond=None)
    resid = e - A @ np.linalg.lstsq(A, e, rcond=None)[0]
    assert 1.0 < lag < 3.5  # states late
    assert np.sqrt(np.mean(resid**2)) < 0.08 * np.sqrt(np.mean(motor.tau_cog**2))


def test_odrive_map_keeps_its_mean(odrive_on_true_rig):
    """The firmware removes nothing from the map (``remove_anticogging_bias`` is left to
    the user): its mean is the stored holding torques' mean, small but not zero."""
    L = odrive_on_true_rig
    assert L.detail["map_mean_nm"] == pytest.approx(float(np.mean(L.values)))
    assert abs(L.detail["map_mean_nm"]) < 0.2


def test_moteus_directions_cancel_friction(true_rig):
    """moteus's q current at constant speed carries the bearing friction with the sign of
    the motion; the table is the mean of the two directions, so a Coulomb friction of
    0.2 Nm on a motor without cogging shows in each pass (about ±0.2 / K_t A) and not in
    the table."""
    smooth = sinusoidal(P=8, k_peak=0.14, n_enc=4096, name="smooth")
    rig = true_rig.replace(mechanics=true_rig.mechanics.replace(T_c=0.2))
    L = calibrate_moteus(smooth, rig, moteus_servo(rig))
    i_f = 0.2 / torque_constant(smooth)
    fwd, rev = np.asarray(L.detail["forward_a"]), np.asarray(L.detail["reverse_a"])
    assert float(np.mean(fwd)) == pytest.approx(i_f, rel=0.1)
    assert float(np.mean(rev)) == pytest.approx(-i_f, rel=0.1)
    assert abs(float(np.mean(L.values))) < 0.05 * i_f
    assert L.cost.revolutions == pytest.approx(2 * (2.0 + 8 * 8) / 8, rel=0.05)


def test_moteus_table_on_a_cogging_motor(motor, true_rig):
    """At one electrical revolution a second the PD's q current follows the cogging: the
    table correlates with ``-tau_cog / K_t``."""
    L = calibrate_moteus(motor, true_rig, moteus_servo(true_rig))
    v = against_cogging(L.per_state(motor.n_enc), motor.tau_cog)
    assert v["correlation"] > 0.95
    assert len(L.detail["table_int8"]) == 1024


def test_int8_quantisation_error_bound():
    """``scale = max|x| / 127`` and ``int(x / scale)``: the largest entry is ±127, every
    entry is at most one step below the value in magnitude (truncation towards zero)."""
    rng = np.random.default_rng(3)
    x = rng.normal(0.0, 1.0, 1024)
    scale, q = quantise(x)
    assert q.dtype == np.int8 and int(np.max(np.abs(q))) == 127
    err = x - q * scale
    assert np.all(np.abs(err) < scale)
    assert np.all(np.sign(err[np.abs(err) > 1e-12]) == np.sign(x[np.abs(err) > 1e-12]))
    with pytest.raises(ValueError, match="every bin"):
        quantise(np.zeros(8))


def test_histogram_leaves_out_the_first_sample_and_the_outside():
    """The firmware's histogram: the first sample of a capture is not counted, samples
    outside the window are left out, each bin is a mean."""
    x = np.array([0.0, 0.0, 0.0005, 0.2, 0.1249, 0.1249])
    y = np.array([100.0, 1.0, 3.0, 50.0, 2.0, 4.0])
    h = histogram(x, y, 0.0, 0.125)
    assert h[0] == pytest.approx(2.0)  # (1 + 3) / 2: the first sample (100) left out
    assert h[127] == pytest.approx(3.0)  # 0.1249 -> bin 127; 0.2 is outside
    assert np.isnan(h[50])


def test_online_learning_converges_to_the_cogging(motor, true_rig):
    """auto-anticog: each tick adds ``gain v_err dt`` to the two bins around the count,
    split by the fraction. A bin's integral stops where the speed error there averages
    zero, i.e. where the map cancels the torque that disturbs the speed at zero load:
    with true sensors and no friction, the cogging. 40 turns at 0.25 rev/s."""
    L = learn_online(motor, true_rig, odrive_servo(true_rig))
    v = against_cogging(L.per_state(motor.n_enc), motor.tau_cog)
    assert v["correlation"] > 0.98
    assert v["rms_error_pct"] < 25.0
    assert np.all(np.abs(L.values) <= 5.0)  # cogmap_max_current
    assert L.cost.revolutions == pytest.approx(40.0, rel=0.01)


def test_online_learning_clamps_each_bin(motor, true_rig):
    """Each bin is clamped to ``±cogmap_max_current`` (5 A): with a gain far too high the
    map saturates at the clamp and no further."""
    L = learn_online(motor, true_rig, odrive_servo(true_rig), gain=1e6, revolutions=2)
    assert float(np.max(np.abs(L.values))) == pytest.approx(5.0)


def test_maps_apply_as_their_firmware():
    """ODrive's 3600 bins: the bin of the state's middle, no interpolation; moteus's 1024:
    linear interpolation at the state's middle; auto-anticog's: at the raw count."""
    c = Cost(revolutions=0.0, sim_s=0.0, wall_s=0.0)
    bins = LearntMap(values=np.arange(3600.0), apply="torque_bins", kt=1.0, cost=c)
    per = bins.per_state(4096)
    assert per[0] == 0.0 and per[1] == 1.0  # state 1's middle at 1.5/4096 turn: bin 1
    assert per[4095] == 3599.0
    lin = LearntMap(values=np.arange(1024.0), apply="iq_linear", kt=2.0, cost=c)
    assert lin.per_state(4096)[1] == pytest.approx(2.0 * 1.5 / 4)
    raw = LearntMap(values=np.arange(1024.0), apply="iq_count", kt=2.0, cost=c)
    assert raw.per_state(4096)[1] == pytest.approx(2.0 * 1 / 4)
    assert math.isclose(raw.per_state(4096)[4095], 2.0 * (0.25 * 1023 + 0.75 * 0))
