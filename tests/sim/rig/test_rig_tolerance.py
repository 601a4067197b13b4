"""The current chain's part tolerances (LTS 25-NP, divider, F2812 ADC) and rigs drawn in them."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ripplelab.sim.methods import reference_current
from ripplelab.sim.rig import CurrentSensor, OperatingPoint, cdu_rig, run
from ripplelab.sim.rig.tolerance import PartTolerances

NOMINAL = dict(e_lem=0.0, e_div=0.0, e_adc=0.0, V_os=0.0, n_os=0.0)


def test_draws_stay_within_and_fill_the_datasheet_limits():
    """Uniform within each limit: no draw outside, and 300 draws come near every limit."""
    tol = PartTolerances()
    draws = tol.draw_many(300, seed=1)
    assert all(tol.violations(cs) == [] for cs in draws)
    lem = np.array([cs.e_lem for cs in draws])
    vos = np.array([cs.V_os for cs in draws])
    adc = np.array([cs.e_adc for cs in draws])
    nos = np.array([np.mean(cs.n_os) for cs in draws])
    assert 0.9 * 0.007 < np.max(np.abs(lem)) <= 0.007
    assert 0.9 * 0.025 < np.max(np.abs(vos)) <= 0.025
    assert 0.9 * 200 / 4096 < np.max(np.abs(adc)) <= 200 / 4096
    assert 0.85 * 80 < np.max(np.abs(nos)) <= 88
    # independent phases: the LEM offsets of two phases are uncorrelated
    assert abs(np.corrcoef(vos[:, 0], vos[:, 1])[0, 1]) < 0.2


def test_violations_name_the_part_outside_its_limit():
    tol = PartTolerances()
    assert tol.violations(CurrentSensor(**NOMINAL)) == []
    bad = CurrentSensor(**{**NOMINAL, "V_os": (0.0, 0.03, 0.0)})
    assert any(v.startswith("V_os") for v in tol.violations(bad))
    bad = CurrentSensor(**{**NOMINAL, "n_os": (0.0, 20.0, 0.0)})
    assert any("spread" in v for v in tol.violations(bad))
    with pytest.raises(ValueError, match="non-negative"):
        PartTolerances(lem_gain=-0.01)


def test_the_default_chain_is_draw_median_draw_of_the_study_seed():
    """Provenance of the default chain: draw MEDIAN_DRAW (103) of draw_many(200,
    seed=12345). That it is still the study's median is checked against the recorded study
    in tests/sim/campaign/test_campaign_tolerance.py."""
    from ripplelab.sim.campaign.tolerance import MEDIAN_DRAW, STUDY_DRAWS, STUDY_SEED

    d = PartTolerances().draw_many(STUDY_DRAWS, seed=STUDY_SEED)[MEDIAN_DRAW]
    cs = cdu_rig().current_sensor
    for name in ("e_lem", "e_div", "V_os"):
        assert_allclose(getattr(cs, name), getattr(d, name), atol=1e-8)
    assert_allclose(cs.e_adc, d.e_adc, atol=1e-8)
    assert_allclose(cs.n_os, d.n_os, atol=1e-5)


def test_adc_gain_error_moves_the_zero_of_every_phase():
    """The F2812 gain error scales the 1.67 V bias too: the zero-current reading of
    2275.6 counts becomes 2275.6 (1 + e), so -2 % of gain is 45.5 counts, +2.06 A of offset in
    every phase (eq. 7.19's 2276 counts no longer mean 0 A)."""
    rig = cdu_rig()
    cs = CurrentSensor(**{**NOMINAL, "e_adc": -0.02})
    r = rig.replace(current_sensor=cs)
    bias = 2.5 * (2 / 3) * 4096 / 3  # counts
    assert_allclose(r.beta, (2276 - bias * 0.98) / cs.G, rtol=1e-9)
    assert_allclose(r.beta, 2.06, atol=0.01) and np.ptp(r.beta) < 1e-9


def test_differential_offsets_make_torque_at_the_electrical_fundamental(motor):
    """§3.3.2: an offset beta_p in phase p adds beta_p k_p(theta) to the torque (eq. 5.5);
    with sum beta = 0 only the back EMF's fundamental and its non-triplen harmonics show,
    and the fundamental's amplitude is |sum_p beta_p c_p| with c_p phase p's complex
    fundamental. A 50 mV LEM offset split +-25 mV gives about 0.3 Nm on this motor, and
    (sum beta is only the 0.02 A of 2276 against 2275.6 counts) almost no triplen torque."""
    rig = cdu_rig()
    cs = CurrentSensor(**{**NOMINAL, "V_os": (0.025, -0.025, 0.0), "noise": 0.0})
    r_rig = rig.replace(current_sensor=cs)
    op = OperatingPoint(tau_ref=3.0, f_hz=0.75)
    I = reference_current(motor, "tdm", 3.0)
    tau = run(motor, I, op, r_rig, revs=2).tau_true.mean(axis=0)
    ref = run(motor, I, op, rig.replace(current_sensor=CurrentSensor(**NOMINAL)), revs=2)
    d = tau - ref.tau_true.mean(axis=0)  # what the offsets add
    n, P = motor.n_enc, motor.P
    c = np.fft.rfft(motor.K, axis=0)[P] * 2 / n  # complex fundamental per phase
    predicted = abs(np.sum(np.asarray(r_rig.beta) * c))
    measured = abs(np.fft.rfft(d)[P] * 2 / n)
    assert_allclose(measured, predicted, rtol=0.03)
    assert 0.2 < predicted < 0.4
    third = abs(np.fft.rfft(d)[3 * P] * 2 / n)
    assert third < 0.02 * measured
