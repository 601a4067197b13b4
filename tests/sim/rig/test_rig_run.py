"""Running the rig: logs, reproducibility, batching, and bad input caught up front."""

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import ripplelab.sim.rig.kernel as kn
from ripplelab.sim.methods import reference_current
from ripplelab.sim.motor import sinusoidal
from ripplelab.sim.rig import OperatingPoint, Rig, run, run_many, run_method, run_open_circuit


@pytest.fixture(scope="module")
def tdm3(motor):
    return reference_current(motor, "tdm", 3.0)


def test_logs_have_the_position_based_shapes(motor, rig, tdm3):
    r = run(motor, tdm3, OperatingPoint(tau_ref=3.0, f_hz=1.0), rig, revs=2)
    assert r.revs == 2 and r.n_enc == 4096
    for name in ("t", "omega", "tau_meas", "tau_true"):
        assert getattr(r, name).shape == (2, 4096)
    for name in ("i_ref", "i_fb", "i_true", "duty", "v"):
        assert getattr(r, name).shape == (2, 4096, 3)
    m = r.metrics()
    assert {"pulsating_pct", "rms_current", "f_hz_mean"} <= set(m)
    assert np.isfinite(list(v for v in m.values() if isinstance(v, float))).all()


def test_same_seed_same_run_other_seed_other_noise(motor, rig, tdm3):
    op = OperatingPoint(tau_ref=3.0, f_hz=1.0)
    a = run(motor, tdm3, op, rig, revs=1, seed=5)
    b = run(motor, tdm3, op, rig, revs=1, seed=5)
    c = run(motor, tdm3, op, rig, revs=1, seed=6)
    assert_array_equal(a.tau_meas, b.tau_meas)
    assert_array_equal(a.i_fb, b.i_fb)
    assert not np.array_equal(a.tau_meas, c.tau_meas)


def test_batched_runs_equal_single_runs_serial_or_parallel(motor, rig, tdm3):
    ops = [OperatingPoint(tau_ref=3.0, f_hz=1.0), OperatingPoint(tau_ref=1.5, f_hz=0.6)]
    tables = [tdm3, reference_current(motor, "sin", 1.5)]
    batch = run_many(motor, tables, ops, rig, revs=1, seeds=[11, 12])
    par = run_many(motor, tables, ops, rig, revs=1, seeds=[11, 12], parallel=True)
    for k in range(2):
        single = run(motor, tables[k], ops[k], rig, revs=1, seed=11 + k)
        assert_array_equal(batch[k].tau_meas, single.tau_meas)
        assert_array_equal(par[k].i_true, single.i_true)


def test_more_points_than_lanes_each_equal_its_run_alone(motor, rig, tdm3):
    """The kernel runs up to LANES points side by side and hands a lane to the next point
    when one ends: with more points than lanes and runs of different lengths (speeds),
    every point's logs and counters equal the point run alone, bit for bit."""
    n = kn.LANES + 3
    speeds = np.linspace(1.0, 2.0, n)
    ops = [OperatingPoint(tau_ref=2.0 + 0.1 * k, f_hz=float(f)) for k, f in enumerate(speeds)]
    seeds = list(range(40, 40 + n))
    batch = run_many(motor, [tdm3] * n, ops, rig, revs=1, seeds=seeds)
    for k in (0, kn.LANES - 1, kn.LANES, n - 1):
        single = run(motor, tdm3, ops[k], rig, revs=1, seed=seeds[k])
        assert batch[k].n_samples == single.n_samples
        assert_array_equal(batch[k].tau_meas, single.tau_meas)
        assert_array_equal(batch[k].i_fb, single.i_fb)
        assert_array_equal(batch[k].duty, single.duty)


def test_lane_groups_split_by_parameters_and_balance_the_cores():
    """Points that differ in more than their brake and drive set-point go to separate
    compiled calls; within one, the longest runs go first, dealt to the least loaded core."""
    from ripplelab.sim.rig.records import INIT, PARAMS
    from ripplelab.sim.rig.startup import lane_groups

    prm = np.zeros(5, PARAMS)
    prm["c_brake"] = [0.1, 0.2, 0.3, 0.4, 0.5]
    prm["Ko"] = [46.3, 46.3, 46.3, 46.3, 40.0]
    init = np.zeros(5, INIT)
    init["n_steps"] = [100, 400, 200, 300, 50]
    orders = lane_groups(prm, init, n_groups=2)
    assert len(orders) == 2
    assert orders[0].tolist() == [[1, 0], [3, 2]]  # 400 | 300, then 200 -> core 1, 100 -> 0
    assert orders[1].tolist() == [[4]]


def test_trace_is_returned_only_when_asked(motor, rig, tdm3):
    op = OperatingPoint(tau_ref=3.0, f_hz=1.0)
    r = run(motor, tdm3, op, rig, revs=1, trace=True)
    assert r.trace is not None and r.trace.i_true.shape == (r.n_samples, 3)
    assert run(motor, tdm3, op, rig, revs=1).trace is None
    np.testing.assert_allclose(r.trace.omega.mean(), r.omega_mean, rtol=0.01)


def test_run_method_and_star(motor, rig):
    r = run_method(motor, "tdm*", OperatingPoint(tau_ref=2.0, f_hz=0.7), rig, revs=1)
    np.testing.assert_allclose(r.i_ref.sum(axis=-1), 0.0, atol=3 * 0.044)


def test_prcw_beats_sin_on_the_rig(motor, rig):
    """With exact motor knowledge TDM cancels the ripple and cogging that SIN leaves, except
    what the current chain's own alpha and beta make (eq. 5.5); with those compensated too
    (eq. 5.15 with the rig's truth) it is below 1 %."""
    from ripplelab.sim.ptd import compensate

    op = OperatingPoint(tau_ref=3.0, f_hz=0.75)
    exact = compensate(motor, "tdm", 3.0, alpha=rig.alpha, beta=rig.beta).I_ref
    sin, tdm, tdm_exact = run_many(
        motor,
        [reference_current(motor, m, 3.0) for m in ("sin", "tdm")] + [exact],
        [op, op, op],
        rig,
        revs=2,
    )
    assert sin.pulsating_pct > 3.0
    assert tdm.pulsating_pct < sin.pulsating_pct / 2
    assert tdm_exact.pulsating_pct < 1.0
    assert tdm_exact.pulsating_pct < tdm.pulsating_pct / 3


@pytest.fixture
def no_kernel(monkeypatch):
    """Fail loudly if a simulation starts: bad input must be refused before."""

    def boom(*a, **k):
        raise AssertionError("the kernel ran")

    monkeypatch.setattr(kn, "simulate_batch", boom)
    monkeypatch.setattr(kn, "simulate_batch_parallel", boom)


@pytest.mark.parametrize("f_hz", [0.0, -1.0, float("nan")])
def test_non_positive_speed_is_refused(f_hz):
    with pytest.raises(ValueError, match="positive"):
        OperatingPoint(tau_ref=3.0, f_hz=f_hz)


def test_bad_input_is_refused_before_any_simulation(motor, rig, tdm3, no_kernel):
    op = OperatingPoint(tau_ref=3.0, f_hz=1.0)
    with pytest.raises(ValueError, match="shape"):
        run(motor, tdm3[:100], op, rig)
    with pytest.raises(ValueError, match="encoder states"):
        run(sinusoidal(P=8, k_peak=0.13, n_enc=2048), tdm3[::2], op, rig)
    with pytest.raises(ValueError, match="brake cannot hold"):
        run(motor, reference_current(motor, "tdm", 6.0), OperatingPoint(tau_ref=6.0, f_hz=0.5))
    with pytest.raises(ValueError, match="friction"):
        run(motor, tdm3, OperatingPoint(tau_ref=0.01, f_hz=1.0), rig)
    unstable = rig.replace(controller=rig.controller.replace(Kp_dsp=64))
    with pytest.raises(ValueError, match="unstable"):
        run(motor, tdm3, op, unstable)
    with pytest.raises(ValueError, match="ADC range"):
        run(motor, 10 * tdm3, op, rig)
    with pytest.raises(ValueError, match="NaN"):
        run(motor, np.full_like(tdm3, np.nan), op, rig)
    with pytest.raises(ValueError, match="above the rig's limit"):
        run(motor, tdm3, OperatingPoint(tau_ref=3.0, f_hz=50.0), rig)
    with pytest.raises(ValueError, match="revs"):
        run(motor, tdm3, op, rig, revs=0)
    with pytest.raises(ValueError, match="seed"):
        run(motor, tdm3, op, rig, seed=-1)
    with pytest.raises(ValueError, match="reference tables"):
        run_many(motor, [tdm3], [op, op], rig)
    with pytest.raises(ValueError, match="speed must be positive"):
        run_open_circuit(motor, [0.5, 0.0], rig)
    with pytest.raises(ValueError, match="rig"):
        run(motor, tdm3, op, rig="cdu")
    # and one bad point in a batch stops the whole batch before it starts
    with pytest.raises(ValueError, match="brake cannot hold"):
        run_many(motor, [tdm3, tdm3], [op, OperatingPoint(tau_ref=3.0, f_hz=0.2)], rig)


def test_rig_with_another_encoder_resolution_runs(rig):
    from ripplelab.sim.rig import Encoder

    m = sinusoidal(P=8, k_peak=0.13, n_enc=1024)
    r = run(
        m,
        reference_current(m, "sin", 2.0),
        OperatingPoint(tau_ref=2.0, f_hz=1.0),
        Rig(encoder=Encoder(n_states=1024)),
        revs=1,
    )
    assert r.t.shape == (1, 1024)
