"""One motor's brief test run on the bench, its PTD calibration and its measurement (§8.2.2).

1. **The brief test run (the campaign's PTD path, §7.4–7.5).** An open-circuit test with
   the external drive gives the back EMF and the cogging as measured (§7.1.1, §7.4.3);
   harmonic injection gives the system gain epsilon (§5.4, §7.5.1); the uncalibrated TDM at
   ``S`` torque set-points for ``R`` revolutions each is decoupled into alpha, beta and
   the cogging (§5.2–5.3, eqs 5.22–5.27, the dynamic sensor), and eqs 5.12–5.15 give the
   calibrated tables (:func:`~sim.campaign.stages.stage_tables`).
2. **Measured before and after.** The uncalibrated and the calibrated tables run at the
   evaluation set-points (default 1, 3, 5 Nm at 1 Hz); the motor's pulsating torque is the
   mean over them of the RMS of the revolution-averaged torque about its mean, % of
   ``T_max = 5 Nm`` (eq. 2.45). The headline is the motor's true torque (what the customer
   gets); the torque as the bench's sensor reads it (datasheet scaling, eq. 7.23) is kept
   beside it.

Motor ``k`` carries its own seeds: its spread comes from ``numpy.random.default_rng([seed,
k])`` and its bench runs' noise from seeds made of ``seed`` and ``k``, so its result does
not depend on the number of motors, their order, or the process its runs were computed
in. The test program (the injection's random phases) is the line's, the same for every
motor. A motor's powered runs go through :func:`sim.rig.run_many` in two batches per
revolution count: the uncalibrated tables (injection, PTD test, before), then the
calibrated ones (after); the open-circuit test through :func:`sim.rig.run_open_circuit`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..methods import reference_current
from ..motor import Motor
from ..ptd import decouple, system_gain
from ..ptd.gain import injection_pattern
from ..rig import OperatingPoint, Rig, cdu_rig, run_many, run_open_circuit
from ..torque import electromagnetic_torque
from .production_settings import ProductionSettings
from .production_spread import ProductionSpread
from .setup import FDM_L, Configuration
from .stages import StageEstimates, stage_tables


def _seed(seed: int, k: int, step: int) -> int:
    """The base noise seed of step ``step`` of motor ``k``'s test: 32 random bits of
    ``(seed, k, step)`` shifted by 16 bits: the points of a step (offsets below 2**16) stay
    inside the step's own range of seeds."""
    return int(np.random.SeedSequence([seed, k, step]).generate_state(1, np.uint32)[0]) << 16


@dataclass(frozen=True, kw_only=True, slots=True)
class MotorResult:
    """One motor's test and its measurements (pulsating torque in % of T_max)."""

    before_pct: float
    after_pct: float
    before_meas_pct: float
    after_meas_pct: float
    epsilon: float
    alpha: np.ndarray
    beta: np.ndarray
    torque_gain: float
    search_after_pct: np.ndarray


def _batches(motor, bench, items, seed: int, parallel: bool) -> list:
    """Run ``items`` (reference table, operating point, revolutions) through
    :func:`sim.rig.run_many`, one batch per number of revolutions; the runs in item order.
    The batch of ``revs`` revolutions gives its point j the noise seed
    ``seed + 4096 revs + j``."""
    out: list = [None] * len(items)
    for revs in sorted({it[2] for it in items}):
        idx = [i for i, it in enumerate(items) if it[2] == revs]
        runs = run_many(
            motor,
            [items[i][0] for i in idx],
            [items[i][1] for i in idx],
            bench,
            revs=revs,
            seeds=seed + 4096 * revs,
            parallel=parallel,
        )
        for i, r in zip(idx, runs, strict=True):
            out[i] = r
    return out


def _ops(torques, f_hz: float) -> list[OperatingPoint]:
    return [OperatingPoint(tau_ref=float(t), f_hz=f_hz) for t in torques]


def _decoupled(runs, est: StageEstimates, eps: float, P: int) -> StageEstimates:
    """The PTD decoupling of a test's uncalibrated runs (§5.2–5.3, §7.5.2, eqs 5.22–5.27:
    a dynamic sensor, one cogging for all runs) as the calibrated stage's estimates."""
    I_dec = np.stack([r.i_ref[0] for r in runs])  # the tables as the DSP holds them
    T_dec = np.stack([r.tau_meas_avg for r in runs])
    d = decouple(I_dec, T_dec, est.K, P=P, sensor="dynamic", epsilon=eps, model="shared")
    return StageEstimates(
        stage="calibrated",
        K=est.K,
        tau_cog=d.tau_cog,
        alpha=d.alpha,
        beta=d.beta,
        epsilon=eps,
        fdm_N=est.fdm_N,
    )


def _pulsating(runs) -> tuple[float, float]:
    """Mean pulsating torque (true, measured) of runs, % of T_max (eq. 2.45)."""
    return (
        float(np.mean([r.pulsating_pct_true for r in runs])),
        float(np.mean([r.pulsating_pct for r in runs])),
    )


def _open_circuit_estimates(motor: Motor, bench: Rig, s: ProductionSettings, seed: int):
    """Back EMF and cogging as the open-circuit test measures them (§7.1.1, §7.4.3): the
    phase voltages over the instantaneous speed, and the reaction torque less its mean,
    each averaged per position over the revolutions and the speeds (the ``k_mean`` and
    ``tau_mean`` of :func:`sim.rig.open_circuit_tests`, without its error analysis)."""
    runs = run_open_circuit(motor, s.oc_speeds_hz, bench, revs=s.oc_revs, seed=seed)
    K = np.mean([(r.v / r.omega_measured()[:, :, None]).mean(axis=0) for r in runs], axis=0)
    tau = np.stack([r.tau_meas.mean(axis=0) for r in runs])
    tau = (tau - tau.mean(axis=1, keepdims=True)).mean(axis=0)
    return K, tau


def run_motor(
    k: int,
    settings: ProductionSettings | None = None,
    spread: ProductionSpread | None = None,
    rig: Rig | None = None,
    *,
    search: Sequence[tuple[int, int]] = (),
) -> MotorResult:
    """Draw motor ``k`` off the line, test, calibrate and measure it (module docstring).

    Parameters
    ----------
    k : int
        The motor's index on the line (its seeds derive from it and ``settings.seed``).
    settings : ProductionSettings, optional
    spread : ProductionSpread, optional
    rig : Rig, optional
        The nominal bench and drive (default :func:`sim.rig.cdu_rig`).
    search : sequence of (R, S)
        Further PTD tests to calibrate the same motor with; the pulsating torque after each
        is in ``search_after_pct``.

    Returns
    -------
    MotorResult
    """
    s = ProductionSettings() if settings is None else settings
    sp = ProductionSpread() if spread is None else spread
    base = cdu_rig() if rig is None else rig
    if isinstance(k, bool) or int(k) != k or k < 0:
        raise ValueError(f"motor index k must be a non-negative integer, got {k!r}")
    k = int(k)
    motor, bench = sp.draw(np.random.default_rng([s.seed, k]), base)
    cfg = Configuration.parse(s.configuration)
    # 1. open-circuit test: back EMF and cogging as measured (§7.1.1, §7.4.2, §7.4.3)
    K_est, cog_est = _open_circuit_estimates(motor, bench, s, _seed(s.seed, k, 0))
    est_u = StageEstimates(
        stage="uncalibrated",
        K=K_est,
        tau_cog=cog_est,
        alpha=np.ones(3),
        beta=np.zeros(3),
        epsilon=1.0,
        fdm_N=FDM_L,
    )
    # 2. the uncalibrated batch: injection, the PTD tests and the before measurement
    tests = [(int(s.revs), int(s.setpoints))]
    tests += [t for t in search if t != tests[0]]
    u = _uncalibrated_batch(motor, bench, est_u, cfg, s, tests, _seed(s.seed, k, 1))
    # 3. each test's decoupling, and the calibrated tables measured (eqs 5.12-5.15, §7.5)
    cals = [_decoupled(runs, est_u, u.epsilon, motor.P) for runs in u.tests]
    afters = _calibrated_batch(motor, bench, cals, cfg, s, _seed(s.seed, k, 2))
    after, after_m = afters[0]
    cal = cals[0]
    more = [afters[tests.index(t)][0] for t in search]
    return MotorResult(
        before_pct=u.before_pct,
        after_pct=after,
        before_meas_pct=u.before_meas_pct,
        after_meas_pct=after_m,
        epsilon=float(u.epsilon),
        alpha=np.asarray(cal.alpha),
        beta=np.asarray(cal.beta),
        torque_gain=float(bench.torque_gain),
        search_after_pct=np.asarray(more, dtype=float),
    )


@dataclass(frozen=True, kw_only=True, slots=True)
class UncalibratedBatch:
    """The uncalibrated runs of one motor's test, as found.

    Parameters
    ----------
    epsilon : float
        The system gain of the harmonic injection (§5.4, §7.5.1).
    before_pct, before_meas_pct : float
        Pulsating true and measured torque of the uncalibrated tables at the evaluation
        set-points (% of T_max).
    tests : tuple of list of RigRun
        Each PTD test's runs, in the order of the tests.
    """

    epsilon: float
    before_pct: float
    before_meas_pct: float
    tests: tuple[list, ...]


def _injection(K_est: np.ndarray, P: int, n: int, cfg: Configuration, s: ProductionSettings):
    """The harmonic injection's tables and the electromagnetic torque each commands
    (§5.4.2, fig. 7.17), on the back EMF alone (injection_tables' cogging=False): the
    open-circuit cogging estimate carries the measurement's noise at every order, common
    to all tables, which a short injection cannot tell from the injected orders by
    coherence (eq. 5.30)."""
    m_k = Motor(P=P, K=K_est)
    inj = injection_pattern(  # the line's test program (§5.4.2, fig. 7.17)
        n, amplitude=s.injection_amplitude, n_tables=s.injection_tables, seed=s.seed
    )
    I_inj = [
        reference_current(m_k, cfg.method, s.injection_tau, star=cfg.star, tau_cog=-x) for x in inj
    ]
    return I_inj, [electromagnetic_torque(I, K_est) for I in I_inj]  # eq. 2.2


def _uncalibrated_batch(
    motor: Motor,
    bench: Rig,
    est_u: StageEstimates,
    cfg: Configuration,
    s: ProductionSettings,
    tests: list[tuple[int, int]],
    seed: int,
) -> UncalibratedBatch:
    """The uncalibrated batch (§7.4): the harmonic injection for the system gain (§5.4,
    §7.5.1), each PTD test at S set-points for R revolutions (§7.5.2) and, unless the
    first test is itself at the evaluation set-points for as many revolutions, the before
    measurement."""
    P, n = motor.P, motor.n_enc
    I_inj, tau_em = _injection(est_u.K, P, n, cfg, s)
    items = [
        (I, op, s.injection_revs)
        for I, op in zip(I_inj, _ops([s.injection_tau] * len(I_inj), s.f_hz), strict=True)
    ]
    main = np.linspace(*s.torque_range, s.setpoints)
    before_is_test = s.revs == s.eval_revs and np.array_equal(main, s.eval_torques)
    spans: list[tuple[int, int]] = []
    b0 = -1
    for j, (R, S) in enumerate(tests):
        torques = np.linspace(*s.torque_range, S)
        tabs = stage_tables(est_u, cfg, torques, P=P, L=FDM_L)
        spans.append((len(items), len(items) + S))
        items += [(I, op, R) for I, op in zip(tabs, _ops(torques, s.f_hz), strict=True)]
        if j == 0 and not before_is_test:  # ahead of the search: its seeds stay the same
            tabs = stage_tables(est_u, cfg, s.eval_torques, P=P, L=FDM_L)
            b0 = len(items)
            items += [
                (I, op, s.eval_revs)
                for I, op in zip(tabs, _ops(s.eval_torques, s.f_hz), strict=True)
            ]
    runs = _batches(motor, bench, items, seed, s.parallel)
    A = np.concatenate([np.repeat(t[None], s.injection_revs, axis=0) for t in tau_em])
    B = np.concatenate([r.tau_meas for r in runs[: len(I_inj)]])
    eps = system_gain(A, B, n_enc=n, P=P).epsilon  # eqs 5.29-5.30
    r_before = (
        runs[spans[0][0] : spans[0][1]] if before_is_test else runs[b0 : b0 + len(s.eval_torques)]
    )
    before, before_m = _pulsating(r_before)
    return UncalibratedBatch(
        epsilon=eps,
        before_pct=before,
        before_meas_pct=before_m,
        tests=tuple(runs[i:j] for i, j in spans),
    )


def _calibrated_batch(
    motor: Motor,
    bench: Rig,
    cals: list[StageEstimates],
    cfg: Configuration,
    s: ProductionSettings,
    seed: int,
) -> list[tuple[float, float]]:
    """The calibrated tables of each test measured at the evaluation set-points (eqs
    5.12-5.15, §7.5): pulsating (true, measured) torque per test, % of T_max."""
    ops = _ops(s.eval_torques, s.f_hz)
    items = [
        (I, op, s.eval_revs)
        for c in cals
        for I, op in zip(stage_tables(c, cfg, s.eval_torques, P=motor.P, L=FDM_L), ops, strict=True)
    ]
    runs = _batches(motor, bench, items, seed, s.parallel)
    m = len(ops)
    return [_pulsating(runs[i * m : (i + 1) * m]) for i in range(len(cals))]
