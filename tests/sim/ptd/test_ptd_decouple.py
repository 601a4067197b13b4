"""Pulsating torque decoupling (§5.2–5.3) on synthetic data with known alpha, beta, cogging."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from ptd_helpers import rel_rms, weighted_alpha

from ripplelab.sim.ptd import CurrentScaling, compensate, decouple, measured_torque, split_cogging


@pytest.mark.parametrize("sensor", ["full", "dynamic"])
def test_shared_model_recovers_alpha_beta_and_cogging_exactly(
    motor, table71, uncompensated, sensor
):
    """Noise-free, several set-points in one X (§5.2.2): alpha within 2 %, beta within
    0.02 A and the cogging within 3 % — in fact to rounding, because cogging does not
    scale with current and has no part along the back-EMF shapes."""
    T = measured_torque(motor, table71, uncompensated, sensor=sensor)
    eps = weighted_alpha(uncompensated, motor.K, table71.alpha) if sensor == "dynamic" else None
    d = decouple(uncompensated, T, motor.K, P=8, sensor=sensor, epsilon=eps)
    assert_allclose(d.alpha, table71.alpha, rtol=1e-6)
    assert_allclose(d.beta, table71.beta, atol=1e-6)
    assert rel_rms(d.tau_cog, motor.tau_cog) < 1e-6
    assert d.cogging_spread_pct() < 1e-3  # every set-point sees the same cogging (fig. 7.22)
    assert d.rest_rms < 1e-9


def test_full_sensor_epsilon_is_the_torque_weighted_alpha(motor, table71, uncompensated):
    """A sensor that measures the average torque needs no epsilon; the gain it implies is
    sum_p w_p alpha_p, what harmonic injection would measure (§5.4)."""
    T = measured_torque(motor, table71, uncompensated)
    d = decouple(uncompensated, T, motor.K, P=8)
    assert_allclose(d.epsilon, weighted_alpha(uncompensated, motor.K, table71.alpha), rtol=1e-9)
    assert_allclose(d.y, np.r_[table71.alpha, table71.beta], rtol=1e-6, atol=1e-9)  # eq. 5.8


def test_dynamic_y_is_alpha_minus_epsilon(motor, table71, uncompensated):
    """Eq. 5.27: with a dynamic sensor y = [alpha - epsilon; beta]."""
    T = measured_torque(motor, table71, uncompensated, sensor="dynamic")
    eps = weighted_alpha(uncompensated, motor.K, table71.alpha)
    d = decouple(uncompensated, T, motor.K, P=8, sensor="dynamic", epsilon=eps)
    assert_allclose(d.y[:3], table71.alpha - eps, atol=1e-6)
    assert_allclose(
        d.offset.mean(),
        -np.mean(np.sum((uncompensated * table71.alpha + table71.beta) * motor.K, axis=-1)),
        rtol=1e-6,
    )


def test_per_run_average_equals_eq_5_27_for_a_constant_command(motor, table71, uncompensated):
    """With a constant commanded torque the per-run unknown average and the thesis's
    eq. 5.24 give the same alpha, beta and cogging."""
    T = measured_torque(motor, table71, uncompensated, sensor="dynamic")
    eps = weighted_alpha(uncompensated, motor.K, table71.alpha)
    a = decouple(uncompensated, T, motor.K, P=8, sensor="dynamic", epsilon=eps, model="residual")
    b = decouple(
        uncompensated,
        T,
        motor.K,
        P=8,
        sensor="dynamic",
        epsilon=eps,
        model="residual",
        average="eq5.24",
    )
    assert_allclose(a.alpha, b.alpha, rtol=1e-9)
    assert_allclose(a.beta, b.beta, atol=1e-9)
    assert_allclose(a.tau_cog, b.tau_cog, atol=1e-9)


def test_thesis_residual_model_is_biased_by_cogging_like_table_71(motor, table71, uncompensated):
    """The residual is orthogonal to X (eq. 5.11), so cogging in the span of the alpha
    columns moves alpha: a few % as in Table 7.1 (-3.5 %, -1.3 %, -2.6 %); beta (odd
    harmonics, orthogonal to cogging) is exact."""
    T = measured_torque(motor, table71, uncompensated)
    d = decouple(uncompensated, T, motor.K, P=8, model="residual")
    err = 100 * (d.alpha / table71.alpha - 1)
    assert 0.5 < np.max(np.abs(err)) < 5.0
    assert_allclose(d.beta, table71.beta, atol=1e-6)
    single_1 = decouple(uncompensated[0], T[0], motor.K, P=8, model="residual")
    single_5 = decouple(uncompensated[4], T[4], motor.K, P=8, model="residual")
    assert np.max(np.abs(single_1.alpha - table71.alpha)) > np.max(
        np.abs(single_5.alpha - table71.alpha)
    )  # the bias falls with the torque


def test_noisy_recovery_within_table_71(motor, table71, uncompensated):
    """With 0.05 Nm RMS torque noise per sample (1 % of T_max, the rig's floor), 10
    revolutions per set-point: alpha within Table 7.1's 3.5 % and beta within its 0.12 A
    (here far better: the synthetic noise is white and the shared model unbiased)."""
    rng = np.random.default_rng(7)
    T = measured_torque(
        motor, table71, uncompensated, sensor="dynamic", noise_rms=0.05, n_rev=10, rng=rng
    )
    eps = weighted_alpha(uncompensated, motor.K, table71.alpha)
    d = decouple(uncompensated, T, motor.K, P=8, sensor="dynamic", epsilon=eps)
    assert np.max(np.abs(d.alpha / table71.alpha - 1)) < 0.02
    assert np.max(np.abs(d.beta - table71.beta)) < 0.02
    assert rel_rms(d.tau_cog, motor.tau_cog) < 0.03
    assert np.max(np.abs(d.alpha / table71.alpha - 1)) < 0.035  # Table 7.1
    assert np.max(np.abs(d.beta - table71.beta)) < 0.121


def test_compensating_tables_eq_5_24_fails_and_per_run_average_holds(motor):
    """Round two of a calibration: the tables compensate a cogging estimate 20 % low, so
    the commanded torque is tau_ref - tau_cog*(θ), not constant. Eq. 5.24 then folds the
    commanded compensation into the alpha columns and the cogging estimate collapses; the
    per-run unknown average with one shared cogging recovers everything."""
    truth = CurrentScaling(alpha=[0.8, 0.82, 0.79], beta=[0.3, -0.2, 0.1])
    est = motor.with_cogging(0.8 * motor.tau_cog)
    tabs = [compensate(est, "tdm", t) for t in (1.0, 2.0, 3.0, 4.0, 5.0)]
    I = np.stack([t.I_ref for t in tabs])
    Ic = np.stack([t.I_cog for t in tabs])
    T = measured_torque(motor, truth, I, sensor="dynamic")
    eps = weighted_alpha(I, motor.K, truth.alpha)
    good = decouple(I, T, motor.K, P=8, sensor="dynamic", epsilon=eps)
    assert_allclose(good.alpha, truth.alpha, rtol=1e-3)
    assert_allclose(good.beta, truth.beta, atol=1e-3)
    assert rel_rms(good.tau_cog, motor.tau_cog) < 0.01
    literal = decouple(
        I, T, motor.K, P=8, sensor="dynamic", epsilon=eps, model="residual", average="eq5.24"
    )
    assert rel_rms(literal.tau_cog, motor.tau_cog) > 0.3
    incremental = decouple(
        I, T, motor.K, P=8, sensor="dynamic", epsilon=eps, model="residual", I_cog=Ic
    )
    assert rel_rms(incremental.tau_cog, motor.tau_cog) < 0.05


def test_cogging_split_keeps_multiples_of_the_second_electrical(motor):
    """Fig. 7.19: the residual's multiples of the 2nd electrical are cogging, the rest is
    'rest'."""
    theta = motor.theta
    other = 0.02 * np.sin(3 * theta) + 0.01 * np.cos(8 * 5 * theta)  # once-per-rev, 5th el.
    cog, rest = split_cogging(motor.tau_cog + other, 8)
    assert_allclose(cog, motor.tau_cog, atol=1e-12)
    assert_allclose(rest, other, atol=1e-12)


def test_rank_deficiency_explains_itself(motor, table71, uncompensated):
    """What becomes rank deficient, said in the error: the common mode of alpha without
    epsilon (dynamic sensor), and the imbalance against cogging with one set-point under
    the shared model."""
    T = measured_torque(motor, table71, uncompensated, sensor="dynamic")
    with pytest.raises(ValueError, match="epsilon"):
        decouple(uncompensated, T, motor.K, P=8, sensor="dynamic")
    T1 = measured_torque(motor, table71, uncompensated[2])
    with pytest.raises(ValueError, match="two set-points"):
        decouple(uncompensated[2], T1, motor.K, P=8, model="shared")
    I0 = uncompensated.copy()
    I0[..., 1] = 0.0
    with pytest.raises(ValueError, match="rank-deficient"):
        decouple(I0, measured_torque(motor, table71, I0), motor.K, P=8)
    with pytest.raises(ValueError, match="epsilon applies only"):
        decouple(uncompensated, T, motor.K, P=8, epsilon=0.8)


@settings(max_examples=15, deadline=None)
@given(
    alpha=st.lists(st.floats(0.7, 1.3), min_size=3, max_size=3),
    beta=st.lists(st.floats(-1.5, 1.5), min_size=3, max_size=3),
    cog=st.floats(0.0, 2.0),
)
def test_any_errors_are_recovered(motor, uncompensated, alpha, beta, cog):
    """Whatever the current errors and the cogging's size, the full-sensor shared model
    recovers them from five set-points."""
    truth = CurrentScaling(alpha=alpha, beta=beta)
    plant = motor.with_cogging(cog * motor.tau_cog)
    d = decouple(uncompensated, measured_torque(plant, truth, uncompensated), motor.K, P=8)
    assert_allclose(d.alpha, alpha, rtol=1e-6)
    assert_allclose(d.beta, beta, atol=1e-6)
    assert_allclose(d.tau_cog, plant.tau_cog, atol=1e-6)
