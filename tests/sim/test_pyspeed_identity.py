"""The fast paths around the rig kernel give the numbers of the direct formulas, bit for bit.

Each cache returns exactly what a fresh computation gives (checked with the caches
emptied), and each rewritten formula (phase by phase instead of numpy's reduction over a
last axis of three; term-by-term compiled projections instead of einsum) makes the same
floating-point operations in the same order as the formula it replaces, which the tests
write out as the slow reference. ``benchmarks/python_time.py --compare`` checks the whole
campaign and production outputs against a saved run of another tree.
"""

import dataclasses
import importlib

import numpy as np
import pytest

from ripplelab.sim import memo
from ripplelab.sim.campaign import CampaignSettings, ProductionSettings, run_campaign, run_motor
from ripplelab.sim.methods import fdm_current, park, plm_current, q_axis, sin_current, tdm_current
from ripplelab.sim.motor import Motor, cdu_motor
from ripplelab.sim.ptd import compensate, injection_tables
from ripplelab.sim.ptd.gain import injection_pattern
from ripplelab.sim.rig import (
    OperatingPoint,
    cdu_rig,
    check_loop_stable,
    loop_poles,
    open_circuit_tests,
    run_many,
)
from ripplelab.sim.rig.tolerance import PartTolerances, with_chain

methods = importlib.import_module("ripplelab.sim.methods")
decouple_mod = importlib.import_module("ripplelab.sim.ptd.decouple")
campaign_mod = importlib.import_module("ripplelab.sim.campaign.analysis")
startup = importlib.import_module("ripplelab.sim.rig.startup")
params = importlib.import_module("ripplelab.sim.rig.params")


def _clear_caches() -> None:
    memo.clear_all()
    startup._resonator_of.cache_clear()
    params._loop_radius.cache_clear()


def _same(a, b, path="") -> None:
    """Every leaf of two results equal bit for bit (NaN where NaN)."""
    if dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            _same(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
    elif isinstance(a, dict):
        assert set(a) == set(b), path
        for k in a:
            _same(a[k], b[k], f"{path}[{k!r}]")
    elif isinstance(a, list | tuple):
        assert len(a) == len(b), path
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{path}[{k}]")
    elif isinstance(a, np.ndarray | float | np.floating):
        assert np.array_equal(a, b, equal_nan=True), path
    else:
        assert a == b, path


@pytest.fixture(scope="module")
def motors():
    """The cdu motor and one with a lopsided random back EMF and cogging."""
    rng = np.random.default_rng(7)
    n = 1024
    th = 2 * np.pi * np.arange(n) / n * 4
    K = np.stack([np.sin(th - s) for s in (0.0, 2.1, -2.05)], axis=1) * [0.1, 0.12, 0.09]
    K = K + 0.004 * rng.standard_normal(K.shape)
    return [cdu_motor(), Motor(P=4, K=K, tau_cog=0.05 * rng.standard_normal(n))]


# ---- the order of a sum over the phases -------------------------------------------------


def test_numpy_sums_a_last_axis_of_three_left_to_right():
    """np.sum(x, axis=-1) over phases a, b, c is (a + b) + c: the order the phase-by-phase
    formulas (controller errors, RMS current, TDM's sum_p k_p^2) use."""
    rng = np.random.default_rng(0)
    x = rng.standard_normal((2, 4096, 3)) * np.array([1.0, 1e3, 1e-3])
    wide = rng.standard_normal((3, 512, 6)) * 1e2
    for y in (x, x[0], wide[..., :3], np.asfortranarray(x[0])):
        left = (y[..., 0] + y[..., 1]) + y[..., 2]
        assert np.array_equal(np.sum(y, axis=-1), left)
    assert not np.array_equal(np.sum(x, axis=-1), x[..., 0] + (x[..., 1] + x[..., 2]))


# ---- methods ------------------------------------------------------------------------------


@pytest.mark.parametrize("star", [False, True])
def test_tdm_table_is_eq_2_27_and_2_39_on_whole_tables(motors, star):
    """Eq. 2.27 ``tau k_p / sum k^2`` and eq. 2.39 ``tau (3 k_p - sum k) / (3 sum k^2 -
    (sum k)^2)`` written on (n_enc, 3) arrays give the phase-by-phase table exactly."""
    for m in motors:
        K = m.K
        ref = np.full(m.n_enc, 2.5) - m.tau_cog
        s2 = np.sum(K * K, axis=1)
        if star:
            s1 = np.sum(K, axis=1)
            want = ref[:, None] * (3.0 * K - s1[:, None]) / (3.0 * s2 - s1 * s1)[:, None]
        else:
            want = ref[:, None] * K / s2[:, None]
        got = tdm_current(m, 2.5, star=star, tau_cog=m.tau_cog)
        assert np.array_equal(got, want) and got.flags.c_contiguous


def test_sin_plm_and_fdm_tables_from_the_kept_frame_equal_fresh_ones(motors):
    """SIN (I = 2/3 tau / mean k_q along the q axis) and PLM (eqs 2.43-2.44) from the
    alignment kept per back-EMF table equal the tables computed from scratch."""
    for m in motors:
        memo.clear_all()
        al = methods._alignment(m)
        u = q_axis(m, al)
        k_q = park(m, m.K, al)[:, 1]
        want_sin = ((2.0 / 3.0) * (3.0 - float(np.mean(m.tau_cog))) / np.mean(k_q)) * u
        want_plm = ((2.0 / 3.0) * (3.0 - m.tau_cog) / k_q)[:, None] * u
        fdm_cold = fdm_current(m, 3.0, tau_cog=m.tau_cog, L=5, N=7)
        for _ in range(2):  # cold, then from the cache
            assert np.array_equal(sin_current(m, 3.0, tau_cog=m.tau_cog), want_sin)
            assert np.array_equal(plm_current(m, 3.0, tau_cog=m.tau_cog), want_plm)
        assert np.array_equal(fdm_current(m, 3.0, tau_cog=m.tau_cog, L=5, N=7), fdm_cold)
        assert methods.alignment(m) == al
    out = sin_current(motors[0], 1.0)
    out[0, 0] = 99.0  # the caller's own table; the kept frame is read-only
    assert sin_current(motors[0], 1.0)[0, 0] != 99.0
    assert not any(a.flags.writeable for a in methods._q_frame(motors[0]))


def test_compensation_is_eq_5_15_on_whole_tables(motors):
    """Eq. 5.15 ``(I_tau - I_cog - beta) / alpha`` with alpha, beta broadcast over the
    phases equals the column-by-column tables."""
    a, b = np.array([1.013, 0.987, 1.021]), np.array([0.31, -0.12, 0.05])
    m = motors[0]
    I_tau = tdm_current(m, 3.0)
    I_all = tdm_current(m, 3.0, tau_cog=m.tau_cog)
    I_cog = I_tau - I_all
    t = compensate(m, "tdm", 3.0, alpha=a, beta=b)
    assert np.array_equal(t.I_ref, (I_tau - I_cog - b) / a)
    assert np.array_equal(t.I_torque, (I_tau - b) / a)
    assert np.array_equal(t.I_cog, I_cog / a)


# ---- PTD ------------------------------------------------------------------------------------


@pytest.mark.parametrize("k", [6, 3, 1])
@pytest.mark.parametrize("runs", [1, 3, 30])
def test_projection_equals_einsum(runs, k):
    """The decoupling's projection Q (Q^T A) onto span{1, K} equals numpy's einsum of it."""
    rng = np.random.default_rng(runs * 10 + k)
    Q = decouple_mod._orth(rng.standard_normal((4096, 4)))
    A = rng.standard_normal((runs, 4096, k)) * rng.choice([1e-3, 1.0, 1e3], size=k)
    want = np.einsum("ni,...ik->...nk", Q, np.einsum("ni,...nk->...ik", Q, A))
    assert np.array_equal(decouple_mod._project(Q, A), want)


def test_injection_tables_are_the_sum_of_sines_of_section_5_4_2(motors):
    """``tau_ref - tau_cog* + sum_m a sin(m theta + phi_m)`` with the phases of each table
    drawn in turn: the kept pattern equals the direct sum, table by table."""
    _clear_caches()
    m = motors[0]
    n, orders = m.n_enc, np.arange(1, 141)
    rng = np.random.default_rng(5)
    theta = 2 * np.pi * np.arange(n) / n
    want = []
    for _ in range(3):
        ph = rng.uniform(0.0, 2.0 * np.pi, orders.size)
        want.append(0.05 * np.sin(orders[None, :] * theta[:, None] + ph[None, :]).sum(axis=1))
    for _ in range(2):
        pat = injection_pattern(n, amplitude=0.05, n_tables=3, seed=5)
        assert np.array_equal(pat, np.stack(want)) and not pat.flags.writeable
    I, tau_em = injection_tables(m, tau_ref=3.0, n_tables=3, seed=5)
    for j in range(3):
        assert np.array_equal(I[j], tdm_current(m, 3.0, tau_cog=m.tau_cog - want[j]))
    g = np.random.default_rng(1)  # a generator is drawn from afresh each time
    assert not np.array_equal(
        injection_pattern(64, n_tables=1, seed=g), injection_pattern(64, n_tables=1, seed=g)
    )


# ---- the rig --------------------------------------------------------------------------------


def test_resonator_and_loop_radius_are_the_direct_ones():
    """Appendix B.2's ZOH resonator is expm of the mode's matrix; the loop radius is the
    largest |pole| of eqs 7.1-7.11; both kept per rig, and an unstable loop still raises."""
    from scipy.linalg import expm

    _clear_caches()
    rig = cdu_rig()
    tsn, ts = rig.torque_sensor, rig.controller.ts
    wn = 2 * np.pi * tsn.f_n
    M = np.array([[0.0, 1.0, 0.0], [-(wn**2), -2 * tsn.zeta * wn, wn**2], [0.0, 0.0, 0.0]])
    E = expm(M * ts)
    for _ in range(2):
        Phi, Gamma = startup._resonator(rig)
        assert np.array_equal(Phi, E[:2, :2]) and np.array_equal(Gamma, E[:2, 2])
        assert check_loop_stable(rig) == float(np.max(np.abs(loop_poles(rig))))
    bad = rig.replace(controller=rig.controller.replace(Kp_dsp=96))  # Kp = 3 duty/A
    for _ in range(2):
        with pytest.raises(ValueError, match="unstable"):
            check_loop_stable(bad)


def test_open_circuit_test_does_not_involve_the_current_chain():
    """With the bridge off no current flows: two rigs that differ only in their current
    chains (and the windings those chains identify as 46.3 A) measure the same back EMF
    and cogging bit for bit, each computed afresh; the kept result equals a fresh one and
    every call gets its own copy."""
    chains = PartTolerances().draw_many(2, seed=99)
    rigs = [with_chain(cdu_rig(), cs) for cs in chains]
    assert rigs[0].plant.Ko != rigs[1].plant.Ko
    fresh = []
    for r in rigs:
        _clear_caches()
        fresh.append(open_circuit_tests(None, r, speeds_hz=(0.8, 1.0), revs=1, seed=4))
    _same(fresh[0], fresh[1])
    kept = open_circuit_tests(None, rigs[0], speeds_hz=(0.8, 1.0), revs=1, seed=4)
    _same(kept, fresh[1])
    kept[0].k_mean[0, 0] = 1e9
    again = open_circuit_tests(None, rigs[1], speeds_hz=(0.8, 1.0), revs=1, seed=4)
    assert again[0].k_mean[0, 0] == fresh[1][0].k_mean[0, 0]
    other = open_circuit_tests(None, rigs[1], speeds_hz=(0.8, 1.0), revs=1, seed=5)
    assert not np.array_equal(other[1].tau_mean, fresh[1][1].tau_mean)  # the seed counts


def test_controller_errors_and_rms_current_equal_the_whole_table_formulas():
    """Fig. 8.1's ``sum_p mean_rev(i_fb - i_ref)_p k*_p`` and ``(i_true - alpha i_ref -
    beta) • K``, and the RMS current ``sqrt(mean(sum_p i_p^2))``, on (revs, n_enc, 3)
    arrays equal the column-by-column ones (three revolutions logged)."""
    from ripplelab.sim.evaluate import T_MAX_RIG, pulsating_pct

    m, rig = cdu_motor(), cdu_rig()
    ops = [OperatingPoint(tau_ref=t, f_hz=1.0) for t in (1.0, 4.0)]
    runs = run_many(m, [tdm_current(m, o.tau_ref) for o in ops], ops, rig, revs=3, seeds=2)
    K_est = m.K * 1.01
    fb, tr = campaign_mod._controller_errors(runs, K_est, m.K, rig.alpha, rig.beta)
    for j, r in enumerate(runs):
        e_fb = np.sum((r.i_fb - r.i_ref).mean(axis=0) * K_est, axis=-1)
        e_tr = np.sum((r.i_true - (rig.alpha * r.i_ref + rig.beta)).mean(axis=0) * m.K, axis=-1)
        assert fb[j] == pulsating_pct(e_fb, T_MAX_RIG)
        assert tr[j] == pulsating_pct(e_tr, T_MAX_RIG)
        assert r.rms_current == float(np.sqrt(np.mean(np.sum(r.i_true**2, axis=-1))))


# ---- whole studies, caches cold and warm -----------------------------------------------------


def test_a_campaign_with_warm_caches_equals_one_from_cold_caches():
    """The campaign on a second tolerance-study rig, run with what the first rig's left
    in the caches (its open-circuit test, uncalibrated tables, injection), equals the
    same rig's campaign from cold caches in every output (SIN, FDM and PLM tables)."""
    s = CampaignSettings(
        speeds_hz=(0.5, 1.0),
        torques=(1.0, 5.0),
        configurations=("SIN", "FDM", "PLM"),
        decouple_with="PLM",
        revs=1,
        oc_revs=1,
        injection_tables=4,
        injection_revs=1,
        induced=False,
    )
    first, second = (with_chain(cdu_rig(), cs) for cs in PartTolerances().draw_many(2, seed=3))
    _clear_caches()
    run_campaign(rig=first, settings=s)
    warm = run_campaign(rig=second, settings=s)
    stats = memo.stats()
    assert stats["open_circuit_tests"]["hits"] == 1
    assert stats["campaign uncalibrated tables"]["hits"] == 3
    _clear_caches()
    cold = run_campaign(rig=second, settings=s)
    d_c, d_w = cold.to_dict(), warm.to_dict()
    for d in (d_c, d_w):
        d.pop("timings")
        d.pop("wall_s")
    _same(d_c, d_w)
    _same(cold.arrays(), warm.arrays())
    _same(cold.replay, warm.replay)


def test_a_production_motor_with_warm_caches_equals_one_from_cold_caches():
    """A line motor's test, calibration and measurement with the line's test program
    kept equal the same motor computed with every cache emptied."""
    s = ProductionSettings(parallel=False)
    _clear_caches()
    cold = run_motor(3, s, search=((1, 2),))
    run_motor(4, s)
    _same(cold, run_motor(3, s, search=((1, 2),)))


def test_memo_keeps_the_latest_and_stores_no_failure():
    m = memo.Memo("test memo", 2)
    calls = []

    def f(v):
        calls.append(v)
        return v

    for v in (1, 2, 1, 3):
        m.get(memo.content_key(v), lambda v=v: f(v))
    assert calls == [1, 2, 3] and len(m) == 2  # 2 was the least recently used
    m.get(memo.content_key(2), lambda: f(2))
    assert calls == [1, 2, 3, 2]
    with pytest.raises(ZeroDivisionError):
        m.get(memo.content_key("x"), lambda: 1 / 0)
    assert memo.content_key("x") not in m._store
    assert memo.content_key(0.0) != memo.content_key(-0.0)  # bit for bit
    with pytest.raises(ValueError):
        memo.Memo("bad", 0)
