"""The kernel's records and the couplings between the kernel and the rig's checks."""

import math
import pickle

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from ripplelab.sim.methods import reference_current
from ripplelab.sim.motor import sinusoidal
from ripplelab.sim.rig import Encoder, OperatingPoint, Plant, Rig, run, run_locked, startup
from ripplelab.sim.rig import kernel as kn
from ripplelab.sim.rig.records import DELAY_MAX, DELAY_RING, INIT, LOG, PARAMS, STATS, TRACE


def test_integer_quantities_are_integer_fields():
    """The DSP's gains and shifts, the delay, the ADC range, the modes, the seed, the
    logging window and the counters are integers in the records, not floats."""
    for dt, names in (
        (PARAMS, ("D", "Kp_dsp", "Ki_dsp", "q_shift", "pwm_m", "pwm_s", "pwm_bias", "n_max")),
        (PARAMS, ("loop", "mech")),
        (INIT, ("acc_q", "seed", "s_log0", "n_log", "n_steps")),
        (STATS, ("n_samples", "n_logged", "n_saturated")),
    ):
        for name in names:
            assert dt[name].base.kind == "i", name
    assert PARAMS["fixed_point"].kind == "b"
    for dt in (LOG, TRACE):
        assert {dt[f].base.kind for f in dt.names} == {"f"}


def test_rig_params_carry_the_rig(rig):
    """The PARAMS record holds the rig's numbers under their symbols (eqs 7.1-7.11)."""
    p = startup.rig_params(rig)
    ctl = rig.controller
    assert p["Ko"] == rig.plant.Ko
    assert p["Kp_dsp"] == ctl.Kp_dsp and p["Ki_dsp"] == ctl.Ki_dsp
    assert p["q_shift"] == ctl.i_shift - ctl.p_shift
    assert (p["D"], p["w1"]) == rig.plant.transport(ctl.ts)
    assert_array_equal(p["G"], rig.current_sensor.G)
    assert p["n_max"] == 4095


def test_a_batch_pickles_and_runs_the_same(motor, rig):
    """A batch is plain arrays: after a pickle round trip (as to a worker process) it
    gives the same logs, bit for bit."""
    op = OperatingPoint(tau_ref=2.0, f_hz=8.0)
    ref = startup.reference_counts(reference_current(motor, "tdm", 2.0), rig, motor.n_enc)
    tabs = startup.tables(motor)
    prm, init, _, _ = startup.powered_start(
        motor, ref, op, rig, 1, 3, startup.rig_params(rig), tabs
    )
    batch = startup.make_batch([prm], [init], ref[None], tabs)
    blob = pickle.dumps(batch)
    again = pickle.loads(blob)
    assert again.prm.dtype == PARAMS and again.init.dtype == INIT
    logs, _, stats = startup.simulate(batch)
    logs2, _, stats2 = startup.simulate(again)
    assert stats[0]["done"] and stats[0]["n_logged"] == motor.n_enc
    assert_array_equal(logs, logs2)
    assert_array_equal(stats, stats2)


def test_the_delay_ring_holds_the_longest_delay_the_rig_accepts(quiet_rig):
    """The rig accepts a transport delay up to DELAY_MAX whole samples behind the PWM
    hold (eq. 7.2), and the ring buffer of DELAY_RING duties really delays by that much:
    after a duty step the current stays zero for DELAY_MAX samples, then rises."""
    ts = quiet_rig.controller.ts
    assert DELAY_MAX + 2 <= DELAY_RING
    longest = quiet_rig.replace(plant=quiet_rig.plant.replace(tau_o=(DELAY_MAX + 0.5) * ts))
    assert longest.plant.transport(ts)[0] == DELAY_MAX
    k0 = 50
    duty = np.where(np.arange(200) < k0, 0.0, 0.3)
    tr = run_locked(longest, n_samples=200, duty=duty)
    i = tr.i_true[:, 0]
    assert np.all(i[: k0 + DELAY_MAX] == 0.0)
    assert i[k0 + DELAY_MAX] > 0.0
    with pytest.raises(ValueError, match=f"{DELAY_MAX + 0.5:g} samples"):
        Rig(plant=Plant(tau_o=(DELAY_MAX + 0.6) * ts))


@pytest.fixture
def no_kernel(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("the kernel ran")

    monkeypatch.setattr(kn, "simulate_batch", boom)
    monkeypatch.setattr(kn, "simulate_batch_parallel", boom)


def test_a_speed_past_one_encoder_state_per_sample_is_refused(no_kernel):
    """The kernel takes one encoder state change per control sample (§6.5.1): with a
    16384-state encoder, 10 Hz would be 1.6 states per sample and is refused before
    anything runs, though it is under F_HZ_MAX."""
    m = sinusoidal(P=8, k_peak=0.13, n_enc=16384)
    fine = Rig(encoder=Encoder(n_states=16384))
    f = 10.0
    assert f * 16384 * fine.controller.ts > 1.0
    assert f <= startup.F_HZ_MAX
    with pytest.raises(ValueError, match="states per control sample"):
        run(m, reference_current(m, "sin", 2.0), OperatingPoint(tau_ref=2.0, f_hz=f), fine)
    assert math.isclose(startup.F_HZ_MAX * 4096 * fine.controller.ts, 0.8192)
