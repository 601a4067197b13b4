"""A production line of motors, each calibrated by PTD from a brief test run (§8.2.2).

§8.2.2: relaxing manufacturing tolerances "would lead to variations in motor parameters
between individual motors. To overcome this problem would require a brief test run of the
motor on a torque test bench to determine the unique motor parameters", as part of the
final testing of each motor. This module builds that line on the simulated rig:

1. **A motor off the line.** The cdu motor (:func:`sim.motor.cdu_motor`, 4096 states,
   P = 8) with manufacturing spread (:class:`ProductionSpread`): back-EMF amplitude,
   harmonic content, per-phase scale and shift (§4.3.3); cogging amplitude and the
   amplitude and phase of each cogging harmonic (magnet placement); its drive's current
   chain drawn within the parts' datasheets (:class:`~sim.rig.tolerance.PartTolerances`,
   with the winding that chain identifies as eq. 7.1's 46.3 A); the test bench's torque
   sensor gain (§7.5.1: the share of the housing torque the piezos carry).
2. **The brief test run (the campaign's PTD path, §7.4–7.5).** An open-circuit test with
   the external drive gives the back EMF and the cogging as measured (§7.1.1, §7.4.3);
   harmonic injection gives the system gain epsilon (§5.4, §7.5.1); the uncalibrated TDM at
   ``S`` torque set-points for ``R`` revolutions each is decoupled into alpha, beta and
   the cogging (§5.2–5.3, eqs 5.22–5.27, the dynamic sensor), and eqs 5.12–5.15 give the
   calibrated tables (:func:`~sim.campaign.campaign.stage_tables`).
3. **Measured before and after.** The uncalibrated and the calibrated tables run at the
   evaluation set-points (default 1, 3, 5 Nm at 1 Hz); the motor's pulsating torque is the
   mean over them of the RMS of the revolution-averaged torque about its mean, % of
   ``T_max = 5 Nm`` (eq. 2.45). The headline is the motor's true torque (what the customer
   gets); the torque as the bench's sensor reads it (datasheet scaling, eq. 7.23) is kept
   beside it.

Every motor ``k`` carries its own seeds: its spread comes from
``numpy.random.default_rng([seed, k])`` and its bench runs' noise from seeds made of
``seed`` and ``k``, so a motor's result does not depend on the number of motors, their
order, or the process its runs were computed in (``workers``). The test program (the
injection's random phases) is the line's, the same for every motor. A motor's powered runs
go through :func:`sim.rig.run_many` in two batches per revolution count: the uncalibrated
tables (injection, PTD test, before), then the calibrated ones (after); the open-circuit
test through :func:`sim.rig.run_open_circuit`.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields

import numpy as np

from ..dispatch import ProcessMapper, current_mapper
from ..evaluate import T_MAX_RIG
from ..methods import reference_current
from ..motor import (
    CDU_COGGING_HARMONICS,
    CDU_COGGING_MINOR,
    CDU_COGGING_RMS,
    CDU_EMF_HARMONICS,
    Motor,
    cogging_from_harmonics,
    emf_from_harmonics,
)
from ..plain import plain as _plain
from ..ptd import decouple, system_gain
from ..ptd.gain import injection_pattern
from ..rig import OperatingPoint, Rig, cdu_rig, run_many, run_open_circuit
from ..rig.tolerance import PartTolerances, with_chain
from .campaign import StageEstimates, stage_tables
from .setup import FDM_L, Configuration

Progress = Callable[[float, str], None]
"""``progress(fraction, message)``: fraction of the motors done (0..1) and the latest one."""

P_CDU = 8
N_ENC = 4096
K_PEAK = 0.13  # fig. 7.3, as sim.motor.cdu_motor
EMF_SCALE = (1.0, 0.996, 1.003)  # the cdu preset's winding imbalance (sim.motor.cdu_motor)
EMF_SHIFT_DEG = (0.0, 0.25, -0.15)
LIMITS_PCT = (1.0, 0.5)
"""Shares of motors reported under these pulsating torques (% of T_max)."""
TARGET_SHARE = 0.95
"""The shortest test keeps this share of the motors under 1 % of T_max."""
DEFAULT_SEARCH = ((1, 2), (1, 3), (2, 2), (1, 5), (2, 3), (2, 5))
"""The (R, S) grid of the shortest-test search, by test length R × S."""


@functools.lru_cache(maxsize=1)
def _nominal_emf_harmonics() -> tuple[tuple[int, float, float], ...]:
    """The cdu preset's back-EMF harmonics in V·s/rad (as :func:`sim.motor.cdu_motor`)."""
    raw = emf_from_harmonics(P=P_CDU, harmonics=CDU_EMF_HARMONICS, n_enc=8192)
    amp = K_PEAK / np.max(np.abs(raw[:, 0]))
    return tuple((n, float(a * amp), ph) for n, a, ph in CDU_EMF_HARMONICS)


@functools.lru_cache(maxsize=1)
def _nominal_cogging_harmonics() -> tuple[tuple[int, float, float], ...]:
    """The cdu preset's cogging harmonics in Nm (as :func:`sim.motor.cdu_motor`)."""
    ch = [(n, a if n == 6 else CDU_COGGING_MINOR * a, ph) for n, a, ph in CDU_COGGING_HARMONICS]
    fine = cogging_from_harmonics(P=P_CDU, harmonics=ch, n_enc=8192)
    g = CDU_COGGING_RMS / np.std(fine)
    return tuple((n, float(a * g), ph) for n, a, ph in ch)


def _zero_parts() -> PartTolerances:
    return PartTolerances(
        lem_gain=0.0,
        lem_offset_V=0.0,
        resistor=0.0,
        adc_gain_lsb=0.0,
        adc_offset_lsb=0.0,
        channel_gain_lsb=0.0,
        channel_offset_lsb=0.0,
    )


@dataclass(frozen=True, kw_only=True, slots=True)
class ProductionSpread:
    """Manufacturing spread of the motors off the line (docs/production.md justifies each).

    Relative spreads and angles are standard deviations of normal draws; the current
    chain's parts are drawn uniformly within their datasheet limits
    (:meth:`~sim.rig.tolerance.PartTolerances.draw`).

    Parameters
    ----------
    k_amplitude : float
        Back-EMF amplitude, common to all harmonics and phases (relative): magnet
        remanence and air gap.
    k_harmonics : float
        Each back-EMF harmonic above the fundamental (relative to its own amplitude):
        magnet shape and magnetisation.
    k_scale : float
        Each phase's back-EMF scale (relative), §4.3.3 "magnitude variation".
    k_shift_deg : float
        Each phase's back-EMF shift (electrical degrees), §4.3.3 "phase variation".
    cog_amplitude : float
        Cogging amplitude, common to its harmonics (relative).
    cog_harmonics : float
        Each cogging harmonic's amplitude (relative to its own): magnet placement.
    cog_phase_deg : float
        Each cogging harmonic's phase (degrees of its own period): magnet placement.
    sensor_gain : float
        The bench's torque sensor gain (relative): the share of the housing torque the
        piezos carry (§6.5.2, §7.5.1), set again each time a motor is clamped.
    parts : PartTolerances
        Datasheet limits of the drive's current chain (§6.4.2, §7.4.1).
    """

    k_amplitude: float = 0.015
    k_harmonics: float = 0.10
    k_scale: float = 0.005
    k_shift_deg: float = 0.3
    cog_amplitude: float = 0.15
    cog_harmonics: float = 0.10
    cog_phase_deg: float = 10.0
    sensor_gain: float = 0.025
    parts: PartTolerances = PartTolerances()

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "parts":
                if not isinstance(self.parts, PartTolerances):
                    raise ValueError("ProductionSpread.parts must be a PartTolerances")
                continue
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
                raise ValueError(f"ProductionSpread.{f.name} must be a finite number, got {v!r}")
            if v < 0:
                raise ValueError(f"ProductionSpread.{f.name} must be >= 0, got {v!r}")
        for name in ("k_amplitude", "k_harmonics", "k_scale", "cog_amplitude", "cog_harmonics"):
            if getattr(self, name) > 0.5:
                raise ValueError(f"ProductionSpread.{name}: a relative spread above 0.5")
        if self.sensor_gain > 0.2:
            raise ValueError("ProductionSpread.sensor_gain: a relative spread above 0.2")
        if self.k_shift_deg > 10 or self.cog_phase_deg > 90:
            raise ValueError("ProductionSpread: shifts beyond 10° (back EMF) or 90° (cogging)")

    @classmethod
    def none(cls) -> ProductionSpread:
        """No spread at all: every motor is the nominal cdu motor on the nominal chain."""
        return cls(
            k_amplitude=0.0,
            k_harmonics=0.0,
            k_scale=0.0,
            k_shift_deg=0.0,
            cog_amplitude=0.0,
            cog_harmonics=0.0,
            cog_phase_deg=0.0,
            sensor_gain=0.0,
            parts=_zero_parts(),
        )

    def to_dict(self) -> dict:
        """Plain dict (the parts as their own dict)."""
        out = {f.name: _plain(getattr(self, f.name)) for f in fields(self) if f.name != "parts"}
        out["parts"] = {f.name: _plain(getattr(self.parts, f.name)) for f in fields(self.parts)}
        return out

    def draw(self, rng: np.random.Generator, rig: Rig) -> tuple[Motor, Rig]:
        """One motor off the line and the bench rig it is tested on (its drive's chain).

        Parameters
        ----------
        rng : numpy.random.Generator
            The motor's own generator.
        rig : Rig
            The nominal bench and drive.

        Returns
        -------
        (Motor, Rig)
        """
        emf = _nominal_emf_harmonics()
        a = 1.0 + self.k_amplitude * rng.standard_normal()
        h = 1.0 + self.k_harmonics * rng.standard_normal(len(emf))
        h[0] = 1.0  # the fundamental carries only the common amplitude
        harmonics = [(n, A * a * h[j], ph) for j, (n, A, ph) in enumerate(emf)]
        scale = np.asarray(EMF_SCALE) * (1.0 + self.k_scale * rng.standard_normal(3))
        shift = np.asarray(EMF_SHIFT_DEG) + self.k_shift_deg * rng.standard_normal(3)
        K = emf_from_harmonics(  # §4.3.3: per-phase scale and shift
            P=P_CDU, harmonics=harmonics, n_enc=N_ENC, scale=scale, shift_deg=shift
        )
        cog = _nominal_cogging_harmonics()
        c = 1.0 + self.cog_amplitude * rng.standard_normal()
        ch = 1.0 + self.cog_harmonics * rng.standard_normal(len(cog))
        cph = self.cog_phase_deg * rng.standard_normal(len(cog))
        cogging = [(n, A * c * ch[j], ph + cph[j]) for j, (n, A, ph) in enumerate(cog)]
        tau_cog = cogging_from_harmonics(P=P_CDU, harmonics=cogging, n_enc=N_ENC)
        motor = Motor(P=P_CDU, K=K, tau_cog=tau_cog, name="line motor")
        cs = self.parts.draw(rng, base=rig.current_sensor)
        g = 1.0 + self.sensor_gain * rng.standard_normal()
        ts = rig.torque_sensor
        bench = with_chain(rig, cs).replace(torque_sensor=ts.replace(share=ts.share * g))
        return motor, bench


@dataclass(frozen=True, kw_only=True, slots=True)
class ProductionSettings:
    """The brief test run and the measurement of each motor.

    Parameters
    ----------
    revs : int
        R: revolutions logged at each PTD set-point.
    setpoints : int
        S: torque set-points of the PTD run, evenly over ``torque_range`` (at least 2:
        the decoupling needs two torques, §5.3).
    torque_range : (float, float)
        Lowest and highest PTD set-point (Nm), §7.5.2's 1–5 Nm.
    f_hz : float
        Speed of every powered run (Hz), the top of §7.5.2's range.
    configuration : str
        The PRCW configuration calibrated (``"TDM"``, the thesis's best, §8.3).
    oc_speeds_hz : tuple of float
        Speeds of the open-circuit test (§7.4.3 compares two or more).
    oc_revs : int
        Revolutions per speed of the open-circuit test.
    injection_tau : float
        Set-point of the harmonic injection (Nm), §7.5.1.
    injection_tables, injection_revs : int
        Tables with independent phases, revolutions logged per table.
    injection_amplitude : float
        Peak of each injected harmonic (Nm).
    eval_torques : tuple of float
        Set-points the pulsating torque is measured at, before and after (Nm).
    eval_revs : int
        Revolutions logged per evaluation set-point.
    seed : int
        The line's seed: motor k draws from ``default_rng([seed, k])``.
    parallel : bool
        Spread each batch of runs over the cores.
    """

    revs: int = 1
    setpoints: int = 3
    torque_range: tuple[float, float] = (1.0, 5.0)
    f_hz: float = 1.0
    configuration: str = "TDM"
    oc_speeds_hz: tuple[float, ...] = (0.8, 1.0)
    oc_revs: int = 1
    injection_tau: float = 3.0
    injection_tables: int = 2
    injection_revs: int = 1
    injection_amplitude: float = 0.05
    eval_torques: tuple[float, ...] = (1.0, 3.0, 5.0)
    eval_revs: int = 1
    seed: int = 0
    parallel: bool = True

    def __post_init__(self) -> None:
        for name in ("revs", "oc_revs", "injection_tables", "injection_revs", "eval_revs"):
            _positive_int(name, getattr(self, name))
        _positive_int("setpoints", self.setpoints)
        if self.setpoints < 2:
            raise ValueError("ProductionSettings.setpoints: PTD decoupling needs at least 2")
        if isinstance(self.seed, bool) or int(self.seed) != self.seed or self.seed < 0:
            raise ValueError(f"ProductionSettings.seed must be >= 0, got {self.seed!r}")
        lo, hi = (float(x) for x in self.torque_range)
        if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
            raise ValueError(
                f"ProductionSettings.torque_range must be 0 < low < high, got {(lo, hi)}"
            )
        object.__setattr__(self, "torque_range", (lo, hi))
        object.__setattr__(self, "eval_torques", tuple(float(t) for t in self.eval_torques))
        object.__setattr__(self, "oc_speeds_hz", tuple(float(f) for f in self.oc_speeds_hz))
        if not self.eval_torques:
            raise ValueError("ProductionSettings.eval_torques: at least one set-point is needed")
        if len(self.oc_speeds_hz) < 2:
            raise ValueError("ProductionSettings.oc_speeds_hz: the open-circuit test needs two")
        if self.injection_tables * self.injection_revs < 2:
            raise ValueError("ProductionSettings: the injection needs two revolutions or more")
        cfg = Configuration.parse(self.configuration)
        if not cfg.compensates_cogging:
            raise ValueError("ProductionSettings.configuration: calibrate a PRCW method, not SIN")
        object.__setattr__(self, "configuration", cfg.name)

    @property
    def torques(self) -> np.ndarray:
        """The PTD set-points (Nm)."""
        return np.linspace(*self.torque_range, self.setpoints)

    @property
    def test_revs(self) -> int:
        """Revolutions of the PTD run, R × S."""
        return self.revs * self.setpoints

    def replace(self, **changes) -> ProductionSettings:
        import dataclasses

        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return {f.name: _plain(getattr(self, f.name)) for f in fields(self)}


def _positive_int(name: str, v) -> None:
    if isinstance(v, bool) or int(v) != v or v < 1:
        raise ValueError(f"ProductionSettings.{name} must be a positive integer, got {v!r}")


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
    P, n = motor.P, motor.n_enc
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
    # 2. the uncalibrated batch (§7.4): the harmonic injection for the system gain (§5.4,
    # §7.5.1), the PTD test at S set-points for R revolutions (§7.5.2) and, unless the
    # test is itself at the evaluation set-points for as many revolutions, the before
    # measurement. The injection runs on the back EMF alone (injection_tables' cogging=
    # False): the open-circuit cogging estimate carries the measurement's noise at every
    # order, common to all tables, which a short injection cannot tell from the injected
    # orders by coherence (eq. 5.30).
    m_k = Motor(P=P, K=K_est)
    inj = injection_pattern(  # the line's test program (§5.4.2, fig. 7.17)
        n, amplitude=s.injection_amplitude, n_tables=s.injection_tables, seed=s.seed
    )
    I_inj = [
        reference_current(m_k, cfg.method, s.injection_tau, star=cfg.star, tau_cog=-x) for x in inj
    ]
    tau_em = [np.sum(I * K_est, axis=-1) for I in I_inj]
    tests = [(int(s.revs), int(s.setpoints))]
    tests += [t for t in search if t != tests[0]]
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
    runs = _batches(motor, bench, items, _seed(s.seed, k, 1), s.parallel)
    A = np.concatenate([np.repeat(t[None], s.injection_revs, axis=0) for t in tau_em])
    B = np.concatenate([r.tau_meas for r in runs[: len(I_inj)]])
    eps = system_gain(A, B, n_enc=n, P=P).epsilon  # eqs 5.29-5.30
    r_before = (
        runs[spans[0][0] : spans[0][1]] if before_is_test else runs[b0 : b0 + len(s.eval_torques)]
    )
    before, before_m = _pulsating(r_before)
    # 3. each test's decoupling, and the calibrated tables measured (eqs 5.12-5.15, §7.5)
    cals = [_decoupled(runs[i:j], est_u, eps, P) for i, j in spans]
    ops = _ops(s.eval_torques, s.f_hz)
    items = [
        (I, op, s.eval_revs)
        for c in cals
        for I, op in zip(stage_tables(c, cfg, s.eval_torques, P=P, L=FDM_L), ops, strict=True)
    ]
    runs = _batches(motor, bench, items, _seed(s.seed, k, 2), s.parallel)
    m = len(ops)
    afters = [_pulsating(runs[i * m : (i + 1) * m]) for i in range(len(cals))]
    after, after_m = afters[0]
    cal = cals[0]
    more = [afters[tests.index(t)][0] for t in search]
    return MotorResult(
        before_pct=before,
        after_pct=after,
        before_meas_pct=before_m,
        after_meas_pct=after_m,
        epsilon=float(eps),
        alpha=np.asarray(cal.alpha),
        beta=np.asarray(cal.beta),
        torque_gain=float(bench.torque_gain),
        search_after_pct=np.asarray(more, dtype=float),
    )


def distribution(v: np.ndarray) -> dict:
    """p10, p50, p90 and the worst of a set of pulsating torques (%), and the share of
    them under each of :data:`LIMITS_PCT`."""
    v = np.asarray(v, dtype=float)
    p = np.percentile(v, [10, 50, 90])
    out = {"p10": float(p[0]), "p50": float(p[1]), "p90": float(p[2]), "worst": float(v.max())}
    for lim in LIMITS_PCT:
        out[f"share_under_{lim:g}_pct"] = float(np.mean(v < lim))
    return out


@dataclass(frozen=True, kw_only=True, slots=True)
class ProductionStudy:
    """The line's distribution of pulsating torque before and after calibration.

    Parameters
    ----------
    settings : ProductionSettings
    spread : ProductionSpread
    before_pct, after_pct : ndarray (n,)
        Each motor's pulsating true torque, uncalibrated and PTD-calibrated (% of T_max).
    before_meas_pct, after_meas_pct : ndarray (n,)
        The same as the bench's sensor reads it (datasheet scaling, eq. 7.23).
    epsilon : ndarray (n,)
        System gain found on each motor's bench (§7.5.1).
    torque_gain : ndarray (n,)
        The bench's true measured/true gain (§7.5.1).
    alpha, beta : ndarray (n, 3)
        The PTD's current scaling (1) and offset (A) of each motor as decoupled (eq.
        5.15), referred to the bench's sensor: alpha's torque-weighted mean is epsilon
        (eq. 5.27).
    search : tuple of (R, S)
        The PTD tests of the shortest-test search.
    search_after_pct : ndarray (n, n_search)
        Each motor's pulsating true torque after each search test.
    wall_s : float
    """

    settings: ProductionSettings
    spread: ProductionSpread
    before_pct: np.ndarray
    after_pct: np.ndarray
    before_meas_pct: np.ndarray
    after_meas_pct: np.ndarray
    epsilon: np.ndarray
    torque_gain: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    search: tuple[tuple[int, int], ...]
    search_after_pct: np.ndarray
    wall_s: float

    @property
    def n(self) -> int:
        return int(self.before_pct.size)

    @property
    def improved_share(self) -> float:
        """Share of the motors whose pulsating torque calibration lowered."""
        return float(np.mean(self.after_pct < self.before_pct))

    def search_table(self) -> list[dict]:
        """One row per searched test: R, S, revolutions R × S and the share under 1 %."""
        rows = []
        for j, (R, S) in enumerate(self.search):
            v = self.search_after_pct[:, j]
            rows.append(
                {
                    "revs": int(R),
                    "setpoints": int(S),
                    "test_revs": int(R * S),
                    **distribution(v),
                    "meets_target": bool(np.mean(v < LIMITS_PCT[0]) >= TARGET_SHARE),
                }
            )
        return rows

    def shortest_test(self) -> dict | None:
        """The searched test with the fewest revolutions (R × S, then fewer set-points)
        that keeps :data:`TARGET_SHARE` of the motors under 1 % of T_max; None if none."""
        ok = [r for r in self.search_table() if r["meets_target"]]
        if not ok:
            return None
        return min(ok, key=lambda r: (r["test_revs"], r["setpoints"]))

    def summary(self) -> dict:
        return {
            "motors": self.n,
            "t_max_nm": T_MAX_RIG,
            "before": distribution(self.before_pct),
            "after": distribution(self.after_pct),
            "before_measured": distribution(self.before_meas_pct),
            "after_measured": distribution(self.after_meas_pct),
            "improved_share": self.improved_share,
            "epsilon": distribution(self.epsilon) | {"mean": float(np.mean(self.epsilon))},
            "test": {
                "revs": self.settings.revs,
                "setpoints": self.settings.setpoints,
                "test_revs": self.settings.test_revs,
            },
            "target_share": TARGET_SHARE,
            "shortest_test": self.shortest_test(),
        }

    def to_dict(self) -> dict:
        return {
            "settings": self.settings.to_dict(),
            "spread": self.spread.to_dict(),
            "summary": self.summary(),
            "search": self.search_table(),
            "before_pct": self.before_pct.tolist(),
            "after_pct": self.after_pct.tolist(),
            "wall_s": self.wall_s,
        }

    def arrays(self) -> dict[str, np.ndarray]:
        """Per-motor arrays by name (for an .npz artifact)."""
        return {
            "before_pct": self.before_pct,
            "after_pct": self.after_pct,
            "before_meas_pct": self.before_meas_pct,
            "after_meas_pct": self.after_meas_pct,
            "epsilon": self.epsilon,
            "torque_gain": self.torque_gain,
            "alpha": self.alpha,
            "beta": self.beta,
            "search_revs_setpoints": np.asarray(self.search, dtype=int).reshape(-1, 2),
            "search_after_pct": self.search_after_pct,
        }


def _chunk_task(item: tuple) -> list[MotorResult]:
    """A chunk of :func:`production_study`'s motors: ``(ks, settings, spread, rig,
    search)`` in, their results out (a task of a distributed mapper)."""
    return _run_chunk(*item)


def _run_chunk(ks, settings, spread, rig, search) -> list[MotorResult]:
    """Motors ``ks`` in one worker process (each batch on one core)."""
    s = settings.replace(parallel=False)
    return [run_motor(k, s, spread, rig, search=search) for k in ks]


def production_study(
    n_motors: int,
    settings: ProductionSettings | None = None,
    spread: ProductionSpread | None = None,
    rig: Rig | None = None,
    *,
    search: Sequence[tuple[int, int]] = (),
    workers: int = 1,
    progress: Progress | None = None,
) -> ProductionStudy:
    """Test, calibrate and measure ``n_motors`` motors off the line (module docstring).

    Parameters
    ----------
    n_motors : int
    settings : ProductionSettings, optional
    spread : ProductionSpread, optional
    rig : Rig, optional
        The nominal bench and drive (default :func:`sim.rig.cdu_rig`).
    search : sequence of (R, S)
        PTD tests of the shortest-test search (e.g. :data:`DEFAULT_SEARCH`); each
        calibrates every motor once more.
    workers : int
        Processes the motors are spread over (1: this process, each batch of runs over
        the cores if ``settings.parallel``). A motor's result is the same either way.
    progress : callable, optional
        ``progress(fraction, message)`` as the motors finish.

    Returns
    -------
    ProductionStudy
    """
    if isinstance(n_motors, bool) or int(n_motors) != n_motors or n_motors < 1:
        raise ValueError(f"n_motors must be a positive integer, got {n_motors!r}")
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    s = ProductionSettings() if settings is None else settings
    sp = ProductionSpread() if spread is None else spread
    grid = tuple(_check_search(search))
    t0 = time.perf_counter()
    n = int(n_motors)

    def told(done: int, r: MotorResult) -> None:
        if progress is not None:
            progress(
                done / n,
                f"motor {done}/{n}: {r.before_pct:.2f} % -> {r.after_pct:.2f} % of T_max",
            )

    # the motors as independent pieces (sim.dispatch): under a distributed mapper (Dask)
    # or over ``workers`` local processes, chunks of motors, each chunk on one core
    mapper = current_mapper()
    if not mapper.distributed and workers > 1:
        mapper = ProcessMapper(int(workers))
    if not mapper.distributed or n == 1:
        res = []
        for k in range(n):
            res.append(run_motor(k, s, sp, rig, search=grid))
            told(k + 1, res[-1])
        return collect(res, s, sp, grid, time.perf_counter() - t0)
    spread_over = getattr(mapper, "workers", 8)  # a Dask cluster: chunks for about 8
    size = max(1, min(20, n // (4 * int(spread_over))))
    chunks = [list(range(i, min(i + size, n))) for i in range(0, n, size)]

    def chunk_done(done_chunks: int, total: int) -> None:
        if progress is not None:
            progress(
                min(n, done_chunks * size) / n,
                f"motors: {done_chunks}/{total} chunks of {size} done",
            )

    parts = mapper.map(_chunk_task, [(c, s, sp, rig, grid) for c in chunks], on_done=chunk_done)
    res = [r for part in parts for r in part]
    return collect(res, s, sp, grid, time.perf_counter() - t0)


def _check_search(search) -> list[tuple[int, int]]:
    out = []
    for item in search:
        try:
            R, S = item
        except (TypeError, ValueError):
            raise ValueError(f"search: expected (revs, setpoints) pairs, got {item!r}") from None
        for name, v, low in (("revs", R, 1), ("setpoints", S, 2)):
            if isinstance(v, bool) or int(v) != v or v < low:
                raise ValueError(f"search: {name} must be an integer >= {low}, got {v!r}")
        out.append((int(R), int(S)))
    return out


def collect(
    results: Sequence[MotorResult],
    settings: ProductionSettings,
    spread: ProductionSpread,
    search: Sequence[tuple[int, int]],
    wall_s: float,
) -> ProductionStudy:
    """The study from its motors' results, in motor order."""
    if not results:
        raise ValueError("collect: no motor results")

    def col(name):
        return np.asarray([getattr(r, name) for r in results], dtype=float)

    return ProductionStudy(
        settings=settings,
        spread=spread,
        before_pct=col("before_pct"),
        after_pct=col("after_pct"),
        before_meas_pct=col("before_meas_pct"),
        after_meas_pct=col("after_meas_pct"),
        epsilon=col("epsilon"),
        torque_gain=col("torque_gain"),
        alpha=np.stack([r.alpha for r in results]),
        beta=np.stack([r.beta for r in results]),
        search=tuple((int(R), int(S)) for R, S in search),
        search_after_pct=np.stack([r.search_after_pct for r in results]).reshape(
            len(results), len(search)
        ),
        wall_s=float(wall_s),
    )
