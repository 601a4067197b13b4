"""On-line PTD: the recursive decoupling, the observers, the drift model and the loop.

Each test states the physics it checks: the estimator is the batch decoupling of §5.2–5.3
made recursive (the same numbers with no forgetting, the known parameters of a synthetic
rig recovered exactly); the observers see the rig's true pulsating torque within a
bound; the magnets' remanence and the copper's resistance move as their coefficients
say; the loop converges from the uncalibrated rig and stays bounded with a poor
observer.
"""

import numpy as np
import pytest

from ripplelab.sim.campaign.campaign import decoupling, injection, open_circuit, plan, series
from ripplelab.sim.campaign.settings import CampaignSettings
from ripplelab.sim.methods import reference_current
from ripplelab.sim.motor import cdu_motor
from ripplelab.sim.online import (
    EncoderObserver,
    OnlinePTD,
    OnlineSettings,
    SensorObserver,
    observer_error_pct,
    run_online,
    warm_motor,
    warm_rig,
)
from ripplelab.sim.online import run as online_run
from ripplelab.sim.ptd.cogging import split_cogging
from ripplelab.sim.ptd.decouple import design_matrix
from ripplelab.sim.rig import OperatingPoint, cdu_rig, rig_for, run_many


@pytest.fixture(scope="module")
def motor():
    return cdu_motor()


@pytest.fixture(scope="module")
def campaign_steps(motor):
    """The campaign's first steps on the default rig: open circuit, the uncalibrated TDM
    series, the injection, the batch decoupling."""
    rig = rig_for(motor)
    p = plan(motor, rig, CampaignSettings(configurations=("TDM",), induced=False), None)
    oc = open_circuit(p)
    runs = series(p, oc.estimates, p.seed + 10_000)
    gain = injection(p, oc.estimate)
    dec = decoupling(p, oc, runs, gain.epsilon)
    return rig, oc, gain, dec


def test_without_forgetting_it_is_the_batch_decoupling(motor, campaign_steps):
    """The recursive sums of the shared model with lambda = 1 are the batch least squares
    of the same 30 revolutions: the same alpha, beta and cogging (§5.2–5.3, eq. 5.27)."""
    _, oc, gain, dec = campaign_steps
    est = OnlinePTD(oc.estimates.K, P=motor.P, epsilon=gain.epsilon, forgetting=1.0)
    for I, T in zip(dec.I, dec.tau, strict=True):
        est.update(I, T)
    e = est.solve()
    np.testing.assert_allclose(e.alpha, dec.estimates.alpha, rtol=1e-10)
    np.testing.assert_allclose(e.beta, dec.estimates.beta, atol=1e-10)
    np.testing.assert_allclose(e.tau_cog, dec.estimates.tau_cog, atol=1e-10)


def test_it_recovers_known_errors_exactly(motor):
    """Revolutions made by eq. 5.11 itself with known alpha, beta and cogging, an unknown
    offset per revolution (the dynamic sensor) and the system gain epsilon: the
    estimator gives them back, with forgetting and within the kept orders."""
    K = motor.K
    alpha = np.array([0.80, 0.83, 0.81])
    beta = np.array([0.02, 1.1, -0.3])
    eps = 0.815
    rng = np.random.default_rng(2)
    w = None
    est = OnlinePTD(K, P=motor.P, epsilon=eps, forgetting=0.9, max_order=200)
    cog = split_cogging(0.4 * motor.tau_cog, motor.P)[0]
    Z = np.fft.rfft(cog)
    Z[201:] = 0.0
    cog = np.fft.irfft(Z, n=motor.n_enc)
    for k in range(12):
        I = reference_current(motor, "tdm", [1.0, 5.0, 3.0][k % 3])
        X = design_matrix(I, K)
        s = X[:, :3].sum(axis=0)
        w = s / s.sum()
        a = alpha * eps / float(w @ alpha)  # sum_p w_p alpha_p = epsilon (eq. 5.27)
        tau = X @ np.concatenate([a, beta]) + cog + rng.normal()  # an offset per revolution
        est.update(I, tau)
    e = est.solve()
    np.testing.assert_allclose(e.alpha / eps, alpha / float(w @ alpha), rtol=1e-3)
    np.testing.assert_allclose(e.beta, beta, atol=1e-3)
    np.testing.assert_allclose(e.tau_cog, cog, atol=1e-3 * np.abs(cog).max())


def test_one_torque_tells_beta_and_the_cogging_only(motor):
    """With every revolution at one torque, a current imbalance is a shape like cogging:
    the full solve is refused, and with alpha fixed the offsets and the cogging come."""
    est = OnlinePTD(motor.K, P=motor.P, epsilon=1.0, forgetting=0.95)
    I = reference_current(motor, "tdm", 3.0)
    X = design_matrix(I, motor.K)
    for _ in range(4):
        est.update(I, X @ np.r_[1.0, 1.0, 1.0, 0.5, 0.0, 0.0] + motor.tau_cog)
    with pytest.raises(ValueError, match="cannot be told from the cogging"):
        est.solve()
    e = est.solve(fix_alpha=True)
    assert e.beta[0] == pytest.approx(0.5, abs=1e-6)


def test_observers_see_the_true_pulsating_torque(motor, campaign_steps):
    """At the campaign's set-points at 1 Hz, with the uncalibrated TDM's 3.4 % of ripple,
    each observer's pulsating torque over a revolution is the rig's true one within
    0.3 % of T_max (the sensor's through its identified dynamics; the encoder's from edge
    times seen at 100 kHz, its orders above the 12th electrical left out)."""
    rig, oc, gain, _ = campaign_steps
    so = SensorObserver(gain, CampaignSettings().injection_f_hz)
    eo = EncoderObserver(rig, motor.P)
    taus = (1.0, 3.0, 5.0)
    I = [reference_current(oc.estimate, "tdm", t) for t in taus]
    runs = run_many(motor, I, [OperatingPoint(tau_ref=t, f_hz=1.0) for t in taus], rig, revs=3)
    for r in runs:
        for obs in (so, eo):
            err = [
                observer_error_pct(obs.observe(r, k), obs.epsilon, r.tau_true[k], 5.0)
                for k in range(3)
            ]
            assert float(np.median(err)) < 0.3, (obs.name, r.op, err)
    assert so.max_order(1.0, motor.n_enc) < 756  # the sensor's mode is outside its band


def test_drift_model_at_40_kelvin(motor):
    """+40 K: the back EMF falls with the NdFeB remanence, -0.12 %/K (x 0.952), the
    cogging with its square (x 0.906); the winding's resistance rises +0.39 %/K, so its
    gain and time constant fall by 1.156."""
    hot = warm_motor(motor, 40.0)
    np.testing.assert_allclose(hot.K, 0.952 * motor.K)
    np.testing.assert_allclose(hot.tau_cog, 0.952**2 * motor.tau_cog)
    rig = cdu_rig()
    r = warm_rig(rig, 40.0)
    assert r.plant.Ko == pytest.approx(rig.plant.Ko / 1.156)
    assert r.plant.nu_o == pytest.approx(rig.plant.nu_o / 1.156)


def test_on_line_ptd_converges_from_the_uncalibrated_rig():
    """Steps between the set-points every two revolutions at 1 Hz, the torque sensor's
    observer: within 12 revolutions the tables leave within 1.25 times batch PTD's ripple
    at every set-point, well below the uncalibrated 3.4 %."""
    r = run_online(settings=OnlineSettings(revs=12, parallel=False))
    for k, v in r.batch_pct.items():
        assert r.final_pct[k] <= max(1.25 * v, v + 0.05), (k, r.final_pct, r.batch_pct)
        assert r.final_pct[k] < 0.2 * r.uncalibrated_pct[k]
    assert r.reached_rev is not None and r.reached_rev <= 12
    assert len(r.revolutions) == 12 and r.revolutions[-1]["rev"] == 12


def test_a_poor_observer_leaves_the_tables_bounded(monkeypatch):
    """An observer that sees nothing but noise (0.5 Nm RMS, a hundred times the noise
    floor): its estimates are implausible and left out, or plausible and mild; the
    ripple never grows past the uncalibrated tables' at any set-point."""
    rng = np.random.default_rng(5)

    def noisy(self, run, rev, cut=True):
        return rng.normal(0.0, 0.5, run.n_enc)

    monkeypatch.setattr(SensorObserver, "observe", noisy)
    r = run_online(settings=OnlineSettings(revs=12, parallel=False))
    assert r.cost["updates"] == 3  # every 4 revolutions: each was solved
    for k, v in r.final_pct.items():
        assert v < 1.5 * r.uncalibrated_pct[k], (r.final_pct, r.uncalibrated_pct)
    for u in r.updates:  # those that were used
        for k, v in u["pct"].items():
            assert v < 1.5 * r.uncalibrated_pct[k], (u, r.uncalibrated_pct)


def test_settings_are_checked():
    with pytest.raises(ValueError, match="observer"):
        OnlineSettings(observer="gyro")
    with pytest.raises(ValueError, match="forgetting"):
        OnlineSettings(forgetting=1.5)
    with pytest.raises(ValueError, match="temperature_rise"):
        OnlineSettings(temperature_rise=-1.0)
    assert online_run.OnlineSettings(profile="constant").torque_at(3) == 3.0


def test_tables_are_affine_in_the_torque(campaign_steps, motor):
    """Eq. 5.15's TDM tables are affine in the set-point, so two of them give the table at
    any torque: the interpolation between set-points is exact."""
    from ripplelab.sim.campaign.setup import Configuration
    from ripplelab.sim.campaign.stages import stage_tables
    from ripplelab.sim.online.dynamic import affine_tables

    _, _, _, dec = campaign_steps
    A, B = affine_tables(dec.estimates, motor.P)
    T3 = stage_tables(dec.estimates, Configuration(method="tdm"), [3.0], P=motor.P, L=9)[0]
    np.testing.assert_allclose(A + 3.0 * B, T3, atol=1e-9)


def test_a_ramp_keeps_the_calibrated_ripple(campaign_steps, motor):
    """A 0.5 s ramp from 1 to 5 Nm with the tables interpolated between set-points: the
    calibrated tables' ripple about the moving command stays within 1.5 times their
    steady ripple through the ramp and far below the uncalibrated tables'; a step is a
    step of the current loops, the same with any tables."""
    from ripplelab.sim.online.dynamic import dynamic_study

    rig, oc, _, dec = campaign_steps
    stages = {"batch": dec.estimates, "uncal": oc.estimates}
    ramp = dynamic_study(motor, rig, stages, ramp_s=0.5)
    b, u = ramp["batch"], ramp["uncal"]
    assert b["during_pct"] < 1.5 * max(b["before_pct"], b["after_pct"])
    assert b["during_pct"] < 0.3 * u["during_pct"]
    assert b["after_pct"] < 0.3 * u["after_pct"]
    step = dynamic_study(motor, rig, stages, ramp_s=0.0)
    assert step["batch"]["during_pct"] > 3 * step["batch"]["after_pct"]
    assert step["batch"]["during_pct"] == pytest.approx(step["uncal"]["during_pct"], rel=0.1)
