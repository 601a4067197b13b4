"""The production-line study (§8.2.2): motors with manufacturing spread, each calibrated by
PTD from a brief test run on the simulated rig and measured before and after."""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ripplelab.cli import main
from ripplelab.sim.campaign.motor_test import MotorResult, _open_circuit_estimates, run_motor
from ripplelab.sim.campaign.production import (
    LIMITS_PCT,
    _run_chunk,
    collect,
    distribution,
    production_study,
)
from ripplelab.sim.campaign.production_settings import ProductionSettings
from ripplelab.sim.campaign.production_spread import ProductionSpread
from ripplelab.sim.motor import cdu_motor
from ripplelab.sim.rig import cdu_rig, open_circuit_tests
from ripplelab.sim.rig.tolerance import PartTolerances

SMALL = ProductionSettings(revs=1, setpoints=2, eval_torques=(1.0, 5.0))
"""The reduced test: 1 revolution at 2 set-points, measured at 1 and 5 Nm."""


def _noiseless(rig):
    return rig.replace(
        current_sensor=rig.current_sensor.replace(noise=0.0),
        torque_sensor=rig.torque_sensor.replace(noise=0.0),
        daq=rig.daq.replace(v_noise=0.0),
    )


@pytest.fixture(scope="module")
def line():
    """Six motors with the default spread, and a search over two tests."""
    return production_study(6, SMALL, search=((1, 2), (1, 3)))


def test_a_line_without_spread_is_the_nominal_motor_on_the_nominal_chain():
    """Hand check: no spread draws exactly the cdu motor, every phase's chain on nominal
    parts (the same scaling and offset on the three phases, within eq. 7.16's and 7.19's
    rounding of the datasheet values: 22.8 counts/A and 2276 counts) and the bench's
    nominal sensor."""
    rig = cdu_rig()
    motor, bench = ProductionSpread.none().draw(np.random.default_rng(5), rig)
    ref = cdu_motor()
    assert_allclose(motor.K, ref.K, rtol=0, atol=1e-12)
    assert_allclose(motor.tau_cog, ref.tau_cog, rtol=0, atol=1e-12)
    assert np.ptp(bench.alpha) == 0 and np.ptp(bench.beta) == 0
    assert abs(bench.alpha[0] - 1.0) < 0.003 and abs(bench.beta[0]) < 0.03
    assert bench.torque_sensor.share == rig.torque_sensor.share


def test_a_line_without_spread_gives_every_motor_the_same_result_exactly():
    """No spread on a noiseless bench: every motor's test, calibration and measurement are
    the same, to the last bit (the motor's seeds only drive the noise)."""
    st = production_study(3, SMALL, ProductionSpread.none(), _noiseless(cdu_rig()))
    for name, v in st.arrays().items():
        if name.startswith("search"):
            continue
        assert np.all(v == v[:1]), name
    # and the calibration does its job on the nominal motor
    assert st.after_pct[0] < st.before_pct[0] / 3


def test_with_noise_motors_differ_only_by_the_bench_noise():
    """Without spread but with the rig's noise the motors differ, slightly."""
    st = production_study(2, SMALL, ProductionSpread.none())
    assert st.before_pct[0] != st.before_pct[1]
    assert_allclose(st.before_pct[0], st.before_pct[1], rtol=0.05)


def test_calibration_lowers_the_pulsating_torque_of_nearly_every_motor(line):
    """PTD takes out what the spread and the parts put in: every motor of the line ends
    below 1 % of T_max and well below where it started (uncalibrated, §7.4)."""
    assert line.n == 6
    assert line.improved_share >= 5 / 6
    assert np.all(line.after_pct < LIMITS_PCT[0])
    assert np.median(line.after_pct) < np.median(line.before_pct) / 3
    # uncalibrated motors sit around the thesis's uncalibrated PRCW band (3-4 %, §7.6.1)
    assert 1.0 < np.median(line.before_pct) < 8.0
    # each bench's gain found near the sensor's 0.8 (§7.5.1), tracking the bench's own
    assert np.all(np.abs(line.epsilon - line.torque_gain) < 0.1)
    assert np.corrcoef(line.epsilon, line.torque_gain)[0, 1] > 0.8


def test_summary_statistics_are_those_of_the_per_motor_arrays(line):
    s = line.summary()
    p = np.percentile(line.after_pct, [10, 50, 90])
    assert_allclose([s["after"]["p10"], s["after"]["p50"], s["after"]["p90"]], p)
    assert s["after"]["worst"] == line.after_pct.max()
    assert s["before"]["share_under_1_pct"] == np.mean(line.before_pct < 1.0)
    assert s["after"]["share_under_0.5_pct"] == np.mean(line.after_pct < 0.5)
    assert s["motors"] == 6 and s["test"]["test_revs"] == 2
    # the search's (1, 2) is the main test: the same numbers
    assert_allclose(line.search_after_pct[:, 0], line.after_pct)
    assert s["shortest_test"]["revs"] == 1 and s["shortest_test"]["setpoints"] == 2
    d = json.loads(json.dumps(line.to_dict()))
    assert len(d["before_pct"]) == 6 and len(d["search"]) == 2


def test_a_motor_does_not_depend_on_the_line_it_was_run_in(line):
    """Motor k's result is a function of (seed, k) alone: run by itself it is the same."""
    r = run_motor(4, SMALL)
    assert r.before_pct == line.before_pct[4]
    assert r.after_pct == line.after_pct[4]
    assert_allclose(r.alpha, line.alpha[4], rtol=0, atol=0)


def test_a_worker_process_chunk_gives_the_same_motors(line):
    """What each worker process runs (its motors, every batch on one core) gives the
    in-process line's motors bit for bit: where a motor ran does not change it."""
    rs = _run_chunk([1, 3], SMALL, ProductionSpread(), None, ((1, 2), (1, 3)))
    for r, k in zip(rs, (1, 3), strict=True):
        assert r.before_pct == line.before_pct[k] and r.after_pct == line.after_pct[k]
        assert np.array_equal(r.search_after_pct, line.search_after_pct[k])
        assert np.array_equal(r.beta, line.beta[k])


def test_the_line_split_into_tasks_equals_the_line_in_one_process(line):
    """Under a distributed mapper (as on Dask) the motors go out as chunks, one task each;
    the study put back together is the in-process line's, motor for motor."""
    from ripplelab.sim.dispatch import LOCAL, LocalMapper, use_mapper

    class Recording(LocalMapper):
        distributed = True
        pieces = 0

        def map(self, fn, items, *, on_done=None):
            self.pieces += len(items)
            with use_mapper(LOCAL):  # inside a task the mapper is local again
                return super().map(fn, items, on_done=on_done)

    mapper = Recording()
    with use_mapper(mapper):
        split = production_study(6, SMALL, search=((1, 2), (1, 3)))
    assert mapper.pieces == 6  # 6 motors over the 8 workers a cluster is assumed: 1 each
    for name in ("before_pct", "after_pct", "alpha", "beta", "search_after_pct"):
        assert np.array_equal(getattr(split, name), getattr(line, name)), name


def test_the_spread_is_drawn_as_stated():
    """Back-EMF amplitude, per-phase scale, sensor gain: sample spreads near the stated
    standard deviations; every current chain within its datasheet limits."""
    sp = ProductionSpread(k_amplitude=0.02, k_scale=0.01, sensor_gain=0.03)
    rig = cdu_rig()
    ref = cdu_motor()
    amp, scale_b, share = [], [], []
    for k in range(80):
        m, bench = sp.draw(np.random.default_rng([1, k]), rig)
        amp.append(np.max(np.abs(m.K)) / np.max(np.abs(ref.K)))
        scale_b.append(np.std(m.K[:, 1]) / np.std(m.K[:, 0]))
        share.append(bench.torque_sensor.share / rig.torque_sensor.share)
        assert PartTolerances().violations(bench.current_sensor) == []
    assert 0.013 < np.std(amp) < 0.03
    assert 0.008 < np.std(scale_b) < 0.02  # two phases' independent 1 % scales, ratio
    assert 0.02 < np.std(share) < 0.04
    assert abs(np.mean(share) - 1.0) < 0.01


def test_open_circuit_estimates_are_those_of_the_open_circuit_test():
    """The line's open-circuit step gives open_circuit_tests's back EMF and cogging."""
    motor, rig = cdu_motor(), cdu_rig()
    s = ProductionSettings()
    K, tau = _open_circuit_estimates(motor, rig, s, 11)
    emf, cog = open_circuit_tests(motor, rig, speeds_hz=s.oc_speeds_hz, revs=s.oc_revs, seed=11)
    assert_allclose(K, emf.k_mean, rtol=1e-12, atol=1e-15)
    assert_allclose(tau, cog.tau_mean, rtol=1e-12, atol=1e-15)


def _result(after_search):
    return MotorResult(
        before_pct=3.0,
        after_pct=after_search[0],
        before_meas_pct=2.5,
        after_meas_pct=0.5,
        epsilon=0.8,
        alpha=np.ones(3),
        beta=np.zeros(3),
        torque_gain=0.8,
        search_after_pct=np.asarray(after_search),
    )


def test_the_shortest_test_is_the_fewest_revolutions_that_meets_95_percent():
    """Hand-made line of 20 motors: (1, 2) has 2 motors over 1 % (90 %), (2, 2) one (95 %),
    (1, 5) none; the shortest meeting 95 % is (2, 2) with 4 revolutions."""
    search = ((1, 2), (2, 2), (1, 5))
    rows = [_result([0.5, 0.5, 0.4]) for _ in range(17)]
    rows += [_result([1.5, 0.5, 0.4]), _result([1.5, 1.2, 0.4]), _result([0.5, 0.5, 0.4])]
    st = collect(rows, SMALL, ProductionSpread(), search, 0.0)
    table = st.search_table()
    assert [r["share_under_1_pct"] for r in table] == [0.9, 0.95, 1.0]
    assert [r["meets_target"] for r in table] == [False, True, True]
    assert st.shortest_test()["revs"] == 2 and st.shortest_test()["setpoints"] == 2
    none = collect([_result([1.5]), _result([0.5])], SMALL, ProductionSpread(), search[:1], 0.0)
    assert none.shortest_test() is None


def test_distribution_names_its_percentiles_and_shares():
    d = distribution(np.array([0.2, 0.4, 0.6, 1.2]))
    assert d["worst"] == 1.2 and d["share_under_1_pct"] == 0.75
    assert d["share_under_0.5_pct"] == 0.5


@pytest.mark.parametrize(
    "bad",
    [
        {"setpoints": 1},
        {"revs": 0},
        {"torque_range": (5.0, 1.0)},
        {"configuration": "SIN"},
        {"oc_speeds_hz": (1.0,)},
        {"seed": -1},
    ],
)
def test_bad_settings_are_refused(bad):
    with pytest.raises(ValueError):
        ProductionSettings(**bad)


def test_bad_spread_and_line_are_refused():
    with pytest.raises(ValueError, match="k_amplitude"):
        ProductionSpread(k_amplitude=-0.1)
    with pytest.raises(ValueError, match="sensor_gain"):
        ProductionSpread(sensor_gain=0.5)
    with pytest.raises(ValueError, match="n_motors"):
        production_study(0)
    with pytest.raises(ValueError, match="setpoints"):
        production_study(1, search=((1, 1),))


def test_production_cli_plot(tmp_path):
    out = tmp_path / "line.html"
    assert main(["production", "--motors", "1", "--setpoints", "2", "--plot", str(out)]) == 0
    text = out.read_text()
    assert "before calibration from a brief test run" in text and "after calibration" in text


def test_production_cli(capsys):
    rc = main(["production", "--motors", "2", "--setpoints", "2", "--json"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert d["summary"]["motors"] == 2 and len(d["after_pct"]) == 2
    assert d["settings"]["setpoints"] == 2
    assert main(["production", "--motors", "0"]) == 2
    assert "at least one motor" in capsys.readouterr().err
    assert main(["production", "--motors", "1", "--setpoints", "1"]) == 2
    assert "setpoints" in capsys.readouterr().err
