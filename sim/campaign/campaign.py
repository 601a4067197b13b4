"""The experimental comparison of chapter 7 on the simulated rig (§7.4–7.6, §8.3.1).

The campaign follows the thesis step by step:

1. **Uncalibrated estimates (§7.4).** The current chain is taken at its datasheet scaling
   (22.8 counts/A about 2276 counts, eqs 7.16, 7.19: the rig converts every table to ADC
   counts with them); the back EMF and the cogging come from the open-circuit test with
   the external drive (§7.1.1, §7.4.3), the cogging read through the torque sensor's
   datasheet gain (so about 0.8 of the true one, §7.5.1).
2. **Uncalibrated series.** Every configuration (SIN, FDM, TDM, PLM, FDM*, TDM*) at every
   set-point of the operating range (0.5–1.0 Hz × 1–5 Nm).
3. **PTD calibration (§7.5).** The system gain epsilon from injected torque harmonics
   (§5.4, §7.5.1, figs 7.17–7.18); then alpha, beta and the cogging estimate decoupled from
   the uncalibrated TDM series over the whole range (§5.2–5.3, §7.5.2).
4. **Calibrated series.** Every configuration again with the compensated tables of eqs
   5.12–5.15.

The pulsating torque of a run is the RMS of the revolution-averaged measured torque about
its mean in % of ``T_max = 5 Nm`` (eq. 2.45). The measured torque is in the torque
sensor's datasheet units (eq. 7.23), as the thesis's figures are: with the sensor's
overall gain of about 0.8 it under-reads the true torque, which is reported beside it.

The calibrated tables are eq. 5.15 at the set-point as the sensor reads it, ``epsilon
tau_ref``, so the true mean torque stays at the set-point (:mod:`sim.campaign.stages`).

The run is its steps, each a function of the campaign's :class:`Plan` returning a small
result: :func:`open_circuit` (step 1), :func:`series` (steps 2 and 4), :func:`injection`
and :func:`decoupling` (step 3), :func:`induced` (Table 7.1); :func:`run_campaign` times
them and gathers their results (:mod:`sim.campaign.analysis`) into a
:class:`~sim.campaign.result.CampaignResult`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..memo import Memo, content_key
from ..motor import Motor, cdu_motor
from ..ptd import decouple, injection_tables, system_gain
from ..ptd.decouple import Decoupling
from ..ptd.gain import SystemGain
from ..rig import OperatingPoint, Rig, open_circuit_tests, rig_for, run_many
from ..rig.limits import ptd_refusals
from .analysis import N_ORDERS, Measured, measure
from .induced import InducedCheck, induced_error_check
from .progress import Meter, Progress
from .replay import replay_logs
from .result import CampaignResult
from .settings import CampaignSettings
from .setup import Configuration, fdm_harmonic_limit
from .stages import StageEstimates, read_only, recurring_tables, stage_tables

_INJECTION: Memo[tuple[np.ndarray, np.ndarray]] = Memo("campaign injection tables", 4)


@dataclass(frozen=True, kw_only=True, slots=True)
class Plan:
    """What every step of one campaign works with.

    Parameters
    ----------
    motor, rig : Motor, Rig
        The true motor and the rig.
    settings : CampaignSettings
    configurations : tuple of Configuration
    ops : list of OperatingPoint
        Every speed at every torque, torques innermost (the order of each series).
    meter : Meter
        The campaign's progress in rig runs.
    """

    motor: Motor
    rig: Rig
    settings: CampaignSettings
    configurations: tuple[Configuration, ...]
    ops: list[OperatingPoint]
    meter: Meter

    @property
    def seed(self) -> int:
        """Base seed of the noise sources."""
        return int(self.settings.seed)


def plan(
    motor: Motor | None,
    rig: Rig | None,
    settings: CampaignSettings | None,
    progress: Progress | None,
) -> Plan:
    """The campaign's plan with :func:`run_campaign`'s defaults; a motor whose current
    offsets the PTD cannot see is refused (:func:`sim.rig.limits.ptd_refusals`)."""
    motor = cdu_motor() if motor is None else motor
    rig = rig_for(motor) if rig is None else rig
    s = CampaignSettings() if settings is None else settings
    for r in ptd_refusals(motor.K):  # a common current offset the PTD cannot see
        raise ValueError(r.message())
    cfgs = tuple(Configuration.parse(c) for c in s.configurations)
    ops = [OperatingPoint(tau_ref=t, f_hz=f) for f in s.speeds_hz for t in s.torques]
    total_runs = (
        len(s.speeds_hz)  # the open-circuit test: one run per speed
        + s.injection_tables
        + 2 * len(cfgs) * len(ops)
        + (2 * len(ops) if s.induced else 0)
    )
    return Plan(
        motor=motor,
        rig=rig,
        settings=s,
        configurations=cfgs,
        ops=ops,
        meter=Meter(total_runs, progress),
    )


# ----------------------------------------------------------------------------------------
# The steps


@dataclass(frozen=True, kw_only=True, slots=True)
class OpenCircuit:
    """Step 1: the uncalibrated stage's estimates and the estimate as a Motor (back EMF
    and cogging as measured, §7.4.2, §7.4.3)."""

    estimates: StageEstimates
    estimate: Motor


def open_circuit(p: Plan) -> OpenCircuit:
    """The open-circuit test: back EMF and dynamic cogging (§7.1.1, §7.4.2, §7.4.3)."""
    s, P = p.settings, p.motor.P
    p.meter.say("open-circuit test: back EMF and cogging (§7.4.2, §7.4.3)")
    emf, cog = open_circuit_tests(
        p.motor, p.rig, speeds_hz=s.speeds_hz, revs=s.oc_revs, seed=p.seed
    )
    K_est = emf.k_mean
    est_u0 = Motor(P=P, K=K_est, tau_cog=cog.tau_mean)
    N_u = s.N if s.N is not None else fdm_harmonic_limit(est_u0, L=s.L, tau_max=max(s.torques))
    uncal = StageEstimates(
        stage="uncalibrated",
        K=K_est,
        tau_cog=cog.tau_mean,
        alpha=np.ones(3),
        beta=np.zeros(3),
        epsilon=1.0,
        fdm_N=N_u,
    )
    p.meter.finish(0, len(s.speeds_hz), "open-circuit test done")
    return OpenCircuit(estimates=uncal, estimate=est_u0)


@dataclass(frozen=True, kw_only=True, slots=True)
class Series:
    """Steps 2 and 4: one stage's runs, ``runs[configuration][operating point]``."""

    stage: str
    runs: tuple[list, ...]


def series(p: Plan, est: StageEstimates, base_seed: int) -> Series:
    """Every configuration at every set-point of one stage (§7.4, §7.5, §7.6.1), in one
    run_many call (configuration k's point j has seed base_seed + 1000 k + j): one
    compiled batch here, one task per run on a distributed mapper."""
    s, ops, nc, n_ops = p.settings, p.ops, len(p.configurations), len(p.ops)
    nt = len(s.torques)
    I, seeds = [], []
    for k, cfg in enumerate(p.configurations):
        tabs = recurring_tables(est, cfg, s.torques, P=p.motor.P, L=s.L)
        I += [tabs[j % nt] for j in range(n_ops)]
        seeds += [base_seed + 1000 * k + j for j in range(n_ops)]
    base = p.meter.done
    label = f"{est.stage} series"
    runs = run_many(
        p.motor,
        I,
        ops * nc,
        p.rig,
        revs=s.revs,
        seeds=seeds,
        parallel=s.parallel,
        progress=p.meter.part(len(I), label),
    )
    p.meter.finish(base, len(I), f"{est.stage} series done")
    return Series(stage=est.stage, runs=tuple(runs[k * n_ops : (k + 1) * n_ops] for k in range(nc)))


def injection(p: Plan, estimate: Motor) -> SystemGain:
    """The system gain epsilon by harmonic injection (§5.4, §7.5.1; eqs 5.29-5.30)."""
    s, P = p.settings, p.motor.P
    p.meter.say("system gain by harmonic injection (§7.5.1)")
    inj_args = dict(
        tau_ref=s.injection_tau,
        n_tables=s.injection_tables,
        amplitude=s.injection_amplitude,
        seed=p.seed,
    )
    I_inj, tau_em = _INJECTION.get(  # the same on every rig of a tolerance study
        content_key(estimate.P, estimate.K, estimate.tau_cog, sorted(inj_args.items())),
        lambda: read_only(injection_tables(estimate, **inj_args)),
    )
    op_inj = OperatingPoint(tau_ref=s.injection_tau, f_hz=s.injection_f_hz)
    base = p.meter.done
    r_inj = run_many(
        p.motor,
        list(I_inj),
        [op_inj] * len(I_inj),
        p.rig,
        revs=s.injection_revs,
        seeds=p.seed + 20_000,
        parallel=s.parallel,
        progress=p.meter.part(len(I_inj), "harmonic injection (§7.5.1)"),
    )
    A = np.concatenate([np.repeat(t[None], s.injection_revs, axis=0) for t in tau_em])
    B = np.concatenate([r.tau_meas for r in r_inj])
    g = system_gain(A, B, n_enc=p.motor.n_enc, P=P, min_coherence=s.min_coherence)  # eqs 5.29-5.30
    p.meter.finish(base, len(I_inj), f"epsilon = {g.epsilon:.4f}")
    return g


@dataclass(frozen=True, kw_only=True, slots=True)
class Decoupled:
    """Step 3b: the calibrated stage's estimates, the estimate as a Motor, the
    decoupling and the series it decoupled (tables A, measured torque Nm)."""

    estimates: StageEstimates
    estimate: Motor
    decoupling: Decoupling
    I: np.ndarray
    tau: np.ndarray


def decoupling(p: Plan, uncal: OpenCircuit, runs_u: Series, eps: float) -> Decoupled:
    """The PTD decoupling of the uncalibrated series over the operating range (§5.2–5.3,
    §7.5.2: a dynamic sensor, one cogging for every set-point)."""
    s, P, K_est = p.settings, p.motor.P, uncal.estimates.K
    kd = [c.name for c in p.configurations].index(Configuration.parse(s.decouple_with).name)
    I_dec = np.stack([r.i_ref[0] for r in runs_u.runs[kd]])  # the tables as the DSP holds them
    T_dec = np.stack([r.tau_meas_avg for r in runs_u.runs[kd]])
    d = decouple(I_dec, T_dec, K_est, P=P, sensor="dynamic", epsilon=eps, model="shared")
    est_c0 = Motor(P=P, K=K_est, tau_cog=d.tau_cog)
    N_c = s.N if s.N is not None else fdm_harmonic_limit(est_c0, L=s.L, tau_max=max(s.torques))
    cal = StageEstimates(
        stage="calibrated",
        K=K_est,
        tau_cog=d.tau_cog,
        alpha=d.alpha,
        beta=d.beta,
        epsilon=eps,
        fdm_N=N_c,
    )
    return Decoupled(estimates=cal, estimate=est_c0, decoupling=d, I=I_dec, tau=T_dec)


def induced(p: Plan, dec: Decoupled) -> InducedCheck:
    """Table 7.1's induced errors on the calibrated TDM tables (§7.5.2)."""
    s, cal, eps, n_ops = p.settings, dec.estimates, dec.estimates.epsilon, len(p.ops)
    p.meter.say("induced-error check on the calibrated TDM tables (Table 7.1)")
    tabs = stage_tables(cal, Configuration(method="tdm"), s.torques, P=p.motor.P, L=s.L)
    base = [tabs[j % len(s.torques)] for j in range(n_ops)]
    done = p.meter.done
    check = induced_error_check(
        p.motor,
        p.rig,
        estimate=dec.estimate,
        epsilon=eps,
        ops=p.ops,
        revs=s.revs,
        seed=p.seed + 40_000,
        parallel=s.parallel,
        tables=base,
        intended=[(cal.alpha * I + cal.beta) / eps for I in base],  # eq. 5.15 inverted
        progress=p.meter.part(2 * n_ops, "induced-error check (Table 7.1)"),
    )
    p.meter.finish(done, 2 * n_ops, "induced-error check done")
    return check


# ----------------------------------------------------------------------------------------
# The run


def run_campaign(
    motor: Motor | None = None,
    rig: Rig | None = None,
    settings: CampaignSettings | None = None,
    *,
    progress: Progress | None = None,
) -> CampaignResult:
    """Run the comparison of PRCW methods of chapter 7 on the simulated rig.

    Parameters
    ----------
    motor : Motor, optional
        The true motor (default :func:`sim.motor.cdu_motor`).
    rig : Rig, optional
        The rig (default :func:`sim.rig.cdu_rig` with an encoder of the motor's states,
        :func:`sim.rig.rig_for`).
    settings : CampaignSettings, optional
        Operating range, configurations, revolutions, seeds.
    progress : callable, optional
        ``progress(fraction, message)``, called as the work advances.

    Returns
    -------
    CampaignResult
    """
    t_start = time.perf_counter()
    p = plan(motor, rig, settings, progress)
    timings: dict[str, float] = {}

    def timed(name: str, step, *args):
        t0 = time.perf_counter()
        out = step(p, *args)
        timings[name] = time.perf_counter() - t0
        return out

    oc = timed("open_circuit_s", open_circuit)
    runs_u = timed("uncalibrated_s", series, oc.estimates, p.seed + 10_000)
    gain = timed("injection_s", injection, oc.estimate)
    dec = timed("decoupling_s", decoupling, oc, runs_u, gain.epsilon)
    runs_c = timed("calibrated_s", series, dec.estimates, p.seed + 30_000)
    check = timed("induced_s", induced, dec) if p.settings.induced else None
    measured = measure(
        (runs_u.runs, runs_c.runs),
        K_est=oc.estimates.K,
        K_true=p.motor.K,
        alpha=p.rig.alpha,
        beta=p.rig.beta,
        P=p.motor.P,
        n_f=len(p.settings.speeds_hz),
        n_t=len(p.settings.torques),
    )
    wall = time.perf_counter() - t_start
    timings["total_s"] = wall
    p.meter.say(f"campaign done in {wall:.1f} s")
    replay = replay_logs((runs_u.runs, runs_c.runs), [c.name for c in p.configurations], p.ops)
    return _result(p, oc, gain, dec, check, measured, replay=replay, timings=timings, wall_s=wall)


def _result(
    p: Plan,
    oc: OpenCircuit,
    gain: SystemGain,
    dec: Decoupled,
    check: InducedCheck | None,
    m: Measured,
    *,
    replay: dict,
    timings: dict,
    wall_s: float,
) -> CampaignResult:
    """The campaign's result from its steps' results."""
    s, rig, d = p.settings, p.rig, dec.decoupling
    return CampaignResult(
        settings=s,
        configurations=tuple(c.name for c in p.configurations),
        speeds_hz=np.asarray(s.speeds_hz),
        torques=np.asarray(s.torques),
        ripple_pct=m.ripple_pct,
        ripple_true_pct=m.ripple_true_pct,
        rms_current=m.rms_current,
        f_hz=m.f_hz,
        controller_error_pct=m.controller_error_pct,
        controller_error_true_pct=m.controller_error_true_pct,
        orders=np.arange(N_ORDERS),
        harmonics=m.harmonics,
        harmonics_true=m.harmonics_true,
        uncalibrated=oc.estimates,
        calibrated=dec.estimates,
        epsilon=float(gain.epsilon),
        gain=gain.summary(),
        decoupling=d.summary(),
        cogging_runs=d.tau_cog_runs,
        rig_alpha=np.asarray(rig.alpha),
        rig_beta=np.asarray(rig.beta),
        torque_gain=float(rig.torque_gain),
        induced=check,
        decouple_I=dec.I,
        decouple_tau=dec.tau,
        timings=timings,
        wall_s=wall_s,
        P=int(p.motor.P),
        h1=gain,
        decoupled=d,
        replay=replay,
    )
