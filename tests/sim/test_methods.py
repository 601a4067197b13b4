"""The PRCW methods of chapter 2: physics checks and property tests over random motors."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from ripplelab.sim.evaluate import pulsating_rms, rms_current, torque
from ripplelab.sim.methods import METHODS, alignment, park, reference_current
from ripplelab.sim.motor import Motor, emf_from_harmonics, sinusoidal, trapezoidal

N_ENC = 768


@st.composite
def motors(draw, *, balanced=False, with_cogging=True):
    """Random back EMFs (fundamental plus small harmonics, per-phase imbalance) and cogging."""
    P = draw(st.sampled_from([1, 2, 4, 8]))
    amp = draw(st.floats(0.05, 2.0))
    terms = [(1, amp, draw(st.floats(-180, 180)))]
    for n in range(2, 10):
        a = draw(st.floats(0.0, 0.06))
        terms.append((n, a * amp, draw(st.floats(-180, 180))))
    scale = (1.0, 1.0, 1.0) if balanced else tuple(draw(st.floats(0.95, 1.05)) for _ in range(3))
    shift = (0.0, 0.0, 0.0) if balanced else tuple(draw(st.floats(-4, 4)) for _ in range(3))
    K = emf_from_harmonics(P=P, harmonics=terms, n_enc=N_ENC, scale=scale, shift_deg=shift)
    tau_cog = None
    if with_cogging:
        rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
        n = rng.integers(1, 40, size=4)
        theta = 2 * np.pi * np.arange(N_ENC) / N_ENC
        tau_cog = sum(rng.uniform(0, 0.3) * np.sin(k * theta + rng.uniform(0, 6.3)) for k in n)
    return Motor(P=P, K=K, tau_cog=tau_cog)


torques = st.floats(0.2, 10.0)
prop = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@prop
@given(motors(), torques, st.booleans())
def test_tdm_torque_equals_the_reference_at_every_encoder_state(motor, tau_ref, star):
    """eqs 2.27 and 2.39: with cogging compensated the motor torque (eq. 2.3) is tau_ref."""
    I = reference_current(motor, "tdm", tau_ref, star=star)
    assert_allclose(torque(motor, I), tau_ref, rtol=1e-9, atol=1e-9)


@prop
@given(motors(), torques)
def test_star_results_sum_to_zero_at_every_state(motor, tau_ref):
    """eq. 2.28: star-constrained currents (and SIN, PLM by construction) sum to zero."""
    for name in ("sin", "mcm", "fdm", "tdm", "plm"):
        I = reference_current(motor, name, tau_ref, star=True)
        scale = np.max(np.abs(I))
        assert_allclose(I.sum(axis=1), 0.0, atol=1e-9 * scale, err_msg=name)


@prop
@given(motors(), torques, st.integers(0, 2**32 - 1))
def test_tdm_uses_the_least_current_of_any_zero_ripple_current(motor, tau_ref, seed):
    """TDM is the per-state least-norm solution, so no current that reaches zero ripple
    under the same constraint uses less RMS current: not PLM (star), and not TDM plus
    any torque-free perturbation."""
    for star in (False, True):
        i_tdm = rms_current(reference_current(motor, "tdm", tau_ref, star=star))
        if star:
            I = reference_current(motor, "plm", tau_ref)
            assert pulsating_rms(torque(motor, I)) < 1e-9 * max(tau_ref, 1.0)
            assert i_tdm <= rms_current(I) * (1 + 1e-12)
        # any current with the same torque: TDM plus a perturbation orthogonal to k
        rng = np.random.default_rng(seed)
        d = rng.normal(size=motor.K.shape)
        K = np.asarray(motor.K)
        if star:
            d -= d.mean(axis=1, keepdims=True)
            K0 = K - K.mean(axis=1, keepdims=True)
            d -= (np.sum(d * K0, axis=1) / np.sum(K0 * K0, axis=1))[:, None] * K0
        else:
            d -= (np.sum(d * K, axis=1) / np.sum(K * K, axis=1))[:, None] * K
        I = reference_current(motor, "tdm", tau_ref, star=star) + 0.1 * d
        assert_allclose(torque(motor, I), tau_ref, rtol=1e-9, atol=1e-9)
        assert i_tdm < rms_current(I)


@prop
@given(motors(balanced=True), torques)
def test_tdm_uses_no_more_current_than_a_zero_ripple_fdm(motor, tau_ref):
    """On balanced phases whose cogging the FDM can reach (multiples of 3 electrical), the
    FDM also gives zero ripple (§2.5.1), and the TDM never needs more current."""
    P, th = motor.P, motor.theta_e
    m = motor.with_cogging(0.2 * np.sin(3 * th) + 0.1 * np.sin(6 * th + 1.0))
    for star in (False, True):
        I = reference_current(m, "fdm", tau_ref, star=star, L=9, N=10)
        assert pulsating_rms(torque(m, I)) < 1e-9 * max(tau_ref, 1.0), star
        i_tdm = rms_current(reference_current(m, "tdm", tau_ref, star=star))
        assert i_tdm <= rms_current(I) * (1 + 1e-12), star
    del P


@prop
@given(
    st.sampled_from([1, 2, 4, 8]),
    st.floats(0.05, 2.0),
    st.floats(-180, 180),
    torques,
)
def test_for_a_sinusoidal_back_emf_every_method_returns_the_same_sinusoid(P, amp, ph, tau_ref):
    """Table 4.1, fig. 4.1: all methods give one sinusoidal current aligned with the EMF."""
    K = emf_from_harmonics(P=P, harmonics=[(1, amp, ph)], n_enc=N_ENC)
    motor = Motor(P=P, K=K)
    expected = tau_ref * K / (1.5 * amp**2)  # sum_p k_p^2 = 3/2 amp^2 for a sinusoid
    for name in METHODS:
        for star in (False, True):
            I = reference_current(motor, name, tau_ref, star=star)
            assert_allclose(I, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())


def test_plm_is_the_park_like_transform_with_zero_d_and_0_currents():
    """eqs 2.40–2.44: i_d = i_0 = 0 and 3/2 k_q i_q is the reference torque."""
    m = trapezoidal(P=4, n_enc=1024)
    I = reference_current(m, "plm", 2.0, cogging=False)
    dq0 = park(m, I)
    assert_allclose(dq0[:, 0], 0.0, atol=1e-12)
    assert_allclose(dq0[:, 2], 0.0, atol=1e-12)
    k_q = park(m, m.K)[:, 1]
    assert_allclose(1.5 * k_q * dq0[:, 1], 2.0, rtol=1e-12)
    assert_allclose(torque(m, I), 2.0, rtol=1e-12)  # eq. 2.3 directly


def test_plm_refuses_a_back_emf_whose_q_component_reaches_zero():
    """§2.7.2: eq. 2.43 divides by k_q."""
    K = emf_from_harmonics(P=2, harmonics=[(1, 1.0, 0.0), (3, 0.0, 0.0), (5, 1.2, 0.0)], n_enc=512)
    with pytest.raises(ValueError, match="q-component"):
        reference_current(Motor(P=2, K=K), "plm", 1.0)


@pytest.mark.parametrize(("L", "N"), [(9, 7), (9, 9), (6, 6)])
def test_fdm_refuses_under_constrained_harmonic_limits(L, N):
    """§2.5.3: N >= L, and N = L only when L is not a multiple of three."""
    m = trapezoidal(P=8)
    with pytest.raises(ValueError, match="under-constrained"):
        reference_current(m, "fdm", 1.0, L=L, N=N)


def test_fdm_refuses_limits_beyond_the_encoder():
    m = trapezoidal(P=8, n_enc=512)  # 32 electrical orders below Nyquist
    with pytest.raises(ValueError, match="encoder"):
        reference_current(m, "fdm", 1.0, L=17, N=17)


def test_fdm_star_current_has_no_triplen_harmonics():
    """§2.5.5: the star constraint removes the current harmonics that are multiples of 3."""
    m = trapezoidal(P=8)
    I = reference_current(m, "fdm", 5.0, star=True, L=17, N=17)
    spec = np.abs(np.fft.rfft(I[:, 0])) / m.n_enc
    assert spec[3 * 8 * np.arange(1, 6)].max() < 1e-12 * spec[8]


def test_fdm_cancels_cogging_only_at_multiples_of_three():
    """Table 2.1, eq. 2.16: balanced phases make only triplen torque harmonics."""
    base = trapezoidal(P=8)
    theta = base.theta
    for h, cancellable in ((6, True), (4, False)):
        m = base.with_cogging(0.3 * np.sin(h * 8 * theta))
        tau = torque(m, reference_current(m, "fdm", 5.0, star=True, L=17, N=17))
        assert (pulsating_rms(tau) < 1e-9) is cancellable


def test_alignment_finds_the_fundamental_and_the_phase_sequence():
    m = sinusoidal(P=2, k_peak=0.7, n_enc=512)
    al = alignment(m)
    assert al.sequence == 1 and al.amplitude == pytest.approx(0.7)
    # sin(x) = cos(x - 90°)
    assert np.rad2deg(al.phi) == pytest.approx(90.0)
    rev = Motor(P=2, K=m.K[:, [0, 2, 1]])
    assert alignment(rev).sequence == -1
    I = reference_current(rev, "sin", 1.0)
    assert_allclose(torque(rev, I), 1.0, rtol=1e-9)


def test_unknown_method_and_options_are_clear_errors():
    m = trapezoidal(P=8, n_enc=1024)
    with pytest.raises(ValueError, match="unknown method"):
        reference_current(m, "dq", 1.0)
    with pytest.raises(ValueError, match="not known"):
        reference_current(m, "tdm", 1.0, L=9)
    with pytest.raises(ValueError, match="finite"):
        reference_current(m, "tdm", float("nan"))


def test_trailing_star_in_the_name_means_star():
    m = trapezoidal(P=8, n_enc=1024)
    assert_allclose(reference_current(m, "tdm*", 1.0), reference_current(m, "tdm", 1.0, star=True))


def test_fdm_on_a_coarse_encoder_and_zero_torque():
    """Regression: FDM's coefficient lookup on a 512-state table; a zero reference gives
    zero current and an undefined (None) current increase rather than a crash."""
    from ripplelab.sim.evaluate import waveform
    from ripplelab.sim.motor import cdu_motor

    w = waveform(cdu_motor(n_enc=512), "fdm", 5.0, L=9, N=13)
    assert np.isfinite(w.I_ref).all() and w.pulsating_pct < 2.0  # imbalance, L = 9 cut
    z = waveform(cdu_motor(), "tdm", 0.0, cogging=False, full_scale="t_max")
    assert np.abs(z.I_ref).max() == 0.0 and z.metrics()["increase_over_mcm_pct"] is None


def test_default_fdm_limit_follows_the_sensor_accuracy_rule():
    """§7.4.2: the back EMF is cut where its truncation error falls below the current
    sensor's 0.7 % accuracy — after the 9th on the thesis-like motor."""
    from ripplelab.sim.harmonic_limits import fdm_limits, harmonic_limit
    from ripplelab.sim.motor import cdu_motor

    m = cdu_motor()
    assert harmonic_limit(m.K[:, 0], m.P) == 9
    assert fdm_limits(None, None, m) == (9, 10, 19)
    noisy = m.K[:, 0] + 1e-3 * np.sin(m.theta)  # once-per-revolution content is ignored
    assert harmonic_limit(noisy, m.P) == 9
