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

Calibrated set-points. Eq. 5.15 makes the *measured* torque equal the reference (eq.
5.21). The alphas of a dynamic sensor carry the sensor's gain (their torque-weighted mean
is epsilon, eq. 5.27), so eq. 5.15 with the set-point as the reference would raise the
true torque by 1/epsilon (25 %, beyond the brake's 5 Nm at 0.5 Hz). The set-point is the
true torque, so the reference of eq. 5.15 is the set-point as the sensor reads it,
``epsilon tau_ref``: the true mean torque stays at the set-point while the imbalance and
cogging compensation is exactly that of eq. 5.15.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields

import numpy as np

from ..evaluate import T_MAX_RIG, pulsating_pct, spectrum
from ..memo import Memo, content_key
from ..methods import reference_current
from ..motor import Motor, cdu_motor
from ..plain import plain as _plain
from ..ptd import compensate, decouple, injection_tables, system_gain
from ..ptd.decouple import Decoupling
from ..ptd.gain import SystemGain
from ..rig import OperatingPoint, Rig, open_circuit_tests, rig_for, run_many
from ..rig.limits import ptd_refusals
from .setup import (
    CONFIGURATIONS,
    FDM_L,
    SPEEDS_HZ,
    THESIS,
    TORQUES_NM,
    Configuration,
    fdm_harmonic_limit,
)

Progress = Callable[[float, str], None]
"""``progress(fraction, message)``: fraction of the work done (0..1) and what runs now."""

STAGES = ("uncalibrated", "calibrated")
N_ORDERS = 21
"""Electrical harmonics 0..20 of the harmonic comparison (figs C.10, C.11)."""


def decoupled_series(configurations: Sequence[str]) -> str:
    """The uncalibrated series a campaign decouples by default (§7.5.2): TDM, as the
    thesis does, when it is among ``configurations``; otherwise the first PRCW
    configuration they list. No other one decouples best on every motor: in campaigns of
    2 speeds x 3 torques, TDM*'s series left the most calibrated ripple of the PRCW ones
    on the cdu motor and about the least on the 10-pole example.

    SIN alone is refused: its tables decouple (the design matrix has full rank), but SIN
    cancels no cogging, so its calibrated series cannot use the cogging estimate the
    calibration hands on; and on the cdu motor a calibration decoupled from SIN left the
    PRCW methods about 1.5 times the calibrated ripple of one decoupled from TDM.
    """
    cfgs = [Configuration.parse(c) for c in configurations]
    names = [c.name for c in cfgs]
    if "TDM" in names:
        return "TDM"
    prcw = [c.name for c in cfgs if c.compensates_cogging]
    if not prcw:
        raise ValueError(
            f"CampaignSettings.configurations {tuple(names)}: the PTD calibration decouples "
            "an uncalibrated PRCW series (TDM in the thesis, §7.5.2) and SIN cancels no "
            "cogging; add one of FDM, TDM, PLM, FDM*, TDM*"
        )
    return prcw[0]


@dataclass(frozen=True, kw_only=True, slots=True)
class CampaignSettings:
    """How the campaign is run.

    Parameters
    ----------
    speeds_hz : tuple of float
        Set speeds (Hz), default 0.5–1.0 in six steps (§7.5.2).
    torques : tuple of float
        Torque set-points (Nm), default 1–5 (§7.5.2).
    configurations : tuple of str
        Labels (``"TDM*"`` ...), default the six of fig. 7.23.
    revs : int
        Logged revolutions per set-point.
    seed : int
        Base seed of the noise sources.
    L : int
        FDM back-EMF harmonic limit (§7.4.2).
    N : int or None
        FDM current harmonic limit; None: :func:`~sim.campaign.setup.fdm_harmonic_limit`
        on each stage's estimate.
    oc_revs : int
        Revolutions per speed of the open-circuit test (§7.4.3).
    injection_tau, injection_f_hz : float
        Set-point of the harmonic injection (Nm, Hz), §7.5.1.
    injection_tables, injection_revs : int
        Tables with independent phases and revolutions logged per table.
    injection_amplitude : float
        Peak of each injected harmonic (Nm).
    min_coherence : float
        Orders kept for epsilon need this coherence (fig. 7.17: "very close to 1").
    decouple_with : str or None
        The uncalibrated series decoupled (§7.5.2). None (the default): TDM, as the thesis
        decouples, when it is among the configurations; otherwise the first PRCW
        configuration listed (:func:`decoupled_series`). Resolved to the label.
    induced : bool
        Also run the induced-error check of Table 7.1.
    parallel : bool
        Spread each batch of runs over the cores.
    """

    speeds_hz: tuple[float, ...] = SPEEDS_HZ
    torques: tuple[float, ...] = TORQUES_NM
    configurations: tuple[str, ...] = tuple(c.name for c in CONFIGURATIONS)
    revs: int = 2
    seed: int = 0
    L: int = FDM_L
    N: int | None = None
    oc_revs: int = 3
    injection_tau: float = 3.0
    injection_f_hz: float = 0.75
    injection_tables: int = 8
    injection_revs: int = 2
    injection_amplitude: float = 0.05
    min_coherence: float = 0.9
    decouple_with: str | None = None
    induced: bool = True
    parallel: bool = True

    def __post_init__(self) -> None:
        for name in ("speeds_hz", "torques", "configurations"):
            v = tuple(getattr(self, name))
            if not v:
                raise ValueError(f"CampaignSettings.{name}: at least one value is needed")
            object.__setattr__(self, name, v)
        object.__setattr__(self, "speeds_hz", tuple(float(f) for f in self.speeds_hz))
        object.__setattr__(self, "torques", tuple(float(t) for t in self.torques))
        if len(self.speeds_hz) < 2:
            raise ValueError("CampaignSettings.speeds_hz: the open-circuit test needs two speeds")
        if len(set(self.torques)) < 2:
            raise ValueError(
                "CampaignSettings.torques: PTD decoupling needs at least two torque set-points"
            )
        cfgs = tuple(Configuration.parse(c).name for c in self.configurations)
        object.__setattr__(self, "configurations", cfgs)
        if self.decouple_with is None:
            object.__setattr__(self, "decouple_with", decoupled_series(cfgs))
        if Configuration.parse(self.decouple_with).name not in cfgs:
            raise ValueError(
                f"CampaignSettings.decouple_with {self.decouple_with!r} is not one of the "
                f"configurations {cfgs}"
            )
        if not Configuration.parse(self.decouple_with).compensates_cogging:
            raise ValueError("CampaignSettings.decouple_with: decouple a PRCW series, not SIN")
        for name in ("revs", "oc_revs", "injection_tables", "injection_revs"):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or v < 1:
                raise ValueError(f"CampaignSettings.{name} must be a positive integer, got {v!r}")
        if self.injection_revs * self.injection_tables < 2:
            raise ValueError("CampaignSettings: the injection needs two revolutions or more")

    def to_dict(self) -> dict:
        """Plain dict."""
        return {f.name: _plain(getattr(self, f.name)) for f in fields(self)}


@dataclass(frozen=True, kw_only=True, slots=True)
class StageEstimates:
    """The controller's estimates of one stage (what its tables were computed from).

    Parameters
    ----------
    stage : str
        ``"uncalibrated"`` or ``"calibrated"``.
    K : ndarray (n_enc, 3)
        Back EMF (V·s/rad), from the open-circuit test (§7.4.2).
    tau_cog : ndarray (n_enc,)
        Cogging estimate (Nm, measured units): the open-circuit measurement (§7.4.3) or
        the PTD's (§7.5.2).
    alpha, beta : ndarray (3,)
        Current scaling (1) and offset (A) compensated (eq. 5.15); 1 and 0 uncalibrated.
    epsilon : float
        System gain the reference was scaled with (1 uncalibrated, §7.5.1).
    fdm_N : int
        FDM current harmonic limit used.
    """

    stage: str
    K: np.ndarray
    tau_cog: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    epsilon: float
    fdm_N: int

    def motor(self, P: int) -> Motor:
        """The estimate as a Motor (the controller's K and cogging)."""
        return Motor(P=P, K=self.K, tau_cog=self.tau_cog, name=f"{self.stage} estimate")

    def summary(self) -> dict:
        return {
            "alpha": self.alpha.tolist(),
            "beta": self.beta.tolist(),
            "epsilon": float(self.epsilon),
            "fdm_N": int(self.fdm_N),
            "cogging_rms": float(np.sqrt(np.mean(self.tau_cog**2))),
        }


def stage_tables(
    est: StageEstimates, cfg: Configuration, torques: Sequence[float], *, P: int, L: int
) -> list[np.ndarray]:
    """Reference tables of one configuration at each torque from a stage's estimates.

    Uncalibrated: the method on the estimate with its cogging (SIN cannot cancel it).
    Calibrated: eqs 5.12–5.15 at the set-point as the sensor reads it (module docstring).
    """
    m = est.motor(P)
    opts = {"L": L, "N": est.fdm_N} if cfg.method == "fdm" else {}
    if est.stage == "uncalibrated":
        return [
            reference_current(
                m, cfg.method, t, star=cfg.star, cogging=cfg.compensates_cogging, **opts
            )
            for t in torques
        ]
    out = []
    for t in torques:
        mm = m if cfg.compensates_cogging else m.with_cogging(None)
        out.append(
            compensate(
                mm,
                cfg.method,
                est.epsilon * t,  # eq. 5.15 with the set-point in measured units
                alpha=est.alpha,
                beta=est.beta,
                star=cfg.star,
                **opts,
            ).I_ref
        )
    return out


@dataclass(frozen=True, kw_only=True, slots=True)
class InducedCheck:
    """The induced-error check of Table 7.1 (§7.5.2).

    Parameters
    ----------
    induced_alpha, induced_beta : ndarray (3,)
        Errors induced in the commanded current (beta in A).
    calculated_alpha, calculated_beta : ndarray (3,)
        What the PTD decoupling found, referred to the current (alpha / epsilon,
        beta / epsilon in A), as the thesis's column 2.
    expected_alpha, expected_beta : ndarray (3,)
        What the rig really delivered against the current the tables were meant to give
        (the induced errors and whatever of the rig's own errors the tables left), alpha
        about its torque-weighted mean (whose level a dynamic sensor leaves to epsilon,
        eq. 5.27) and beta referred to epsilon as the calculated one is.
    alpha_error_pct : ndarray (3,)
        ``calculated / induced - 1`` in % (the thesis's column 3 for alpha).
    beta_error_pct : ndarray (3,)
        ``|calculated - induced| / |induced|`` in % (the thesis's column 3 for beta, which
        it prints unsigned); NaN for a phase with no induced offset.
    beta_error_A : ndarray (3,)
        ``calculated - induced`` (A), defined for every phase.
    alpha_error_true_pct, beta_error_true_A : ndarray (3,)
        The decoupling's own error, against the expected values.
    alpha_ripple_pct, beta_ripple_pct : ndarray (3,)
        RMS pulsating torque (% of T_max, mean over the check's operating points) that
        each phase's estimate error would leave if used (eq. 5.5 with eq. 5.15; column 4).
    """

    induced_alpha: np.ndarray
    induced_beta: np.ndarray
    calculated_alpha: np.ndarray
    calculated_beta: np.ndarray
    expected_alpha: np.ndarray
    expected_beta: np.ndarray
    alpha_error_pct: np.ndarray
    beta_error_pct: np.ndarray
    beta_error_A: np.ndarray
    alpha_error_true_pct: np.ndarray
    beta_error_true_A: np.ndarray
    alpha_ripple_pct: np.ndarray
    beta_ripple_pct: np.ndarray

    def to_dict(self) -> dict:
        out = {f.name: _plain(getattr(self, f.name)) for f in fields(self)}
        out["thesis"] = THESIS["table_7_1"]
        return out


@dataclass(frozen=True, kw_only=True, slots=True)
class CampaignResult:
    """Everything the campaign measured (figs 7.23–7.27, C.2–C.11, 8.1; Tables 7.1, 7.2).

    Grids are indexed ``[stage, configuration, speed, torque]`` with ``stage`` 0
    uncalibrated and 1 calibrated.

    Parameters
    ----------
    settings : CampaignSettings
    configurations : tuple of str
    speeds_hz, torques : ndarray
    ripple_pct : ndarray (2, n_cfg, n_f, n_t)
        RMS pulsating measured torque, % of T_max (eq. 2.45), datasheet units.
    ripple_true_pct : ndarray
        The same of the true motor torque.
    rms_current : ndarray
        Total RMS of the true phase currents (A).
    f_hz : ndarray
        Mean speed reached (Hz).
    controller_error_pct : ndarray
        Pulsating torque of (feedback - reference current) x back-EMF estimate, % of
        T_max: the thesis's reconstruction of fig. 8.1.
    controller_error_true_pct : ndarray
        The same from the true current and the true back EMF: what the current path
        really adds, ``(i_true - alpha i_ref - beta) • K``.
    orders : ndarray
        Electrical harmonic orders 0..20.
    harmonics, harmonics_true : ndarray (2, n_cfg, 21)
        Peak amplitude of each electrical harmonic of the measured (true) torque, mean
        over the set-points (Nm), figs C.10, C.11.
    uncalibrated, calibrated : StageEstimates
    epsilon : float
        System gain from the injection (§7.5.1).
    gain : dict
        Summary of the system-gain estimate.
    decoupling : dict
        Summary of the PTD decoupling (§7.5.2).
    cogging_runs : ndarray (n_ops, n_enc)
        Cogging estimate of each decoupled set-point (fig. 7.21), Nm.
    rig_alpha, rig_beta : ndarray (3,)
        The rig's true current-chain errors (eqs 5.1–5.2 without the torque sensor).
    torque_gain : float
        The torque sensor's true overall gain.
    induced : InducedCheck or None
    decouple_I, decouple_tau : ndarray
        The decoupled series: reference tables (n_ops, n_enc, 3) A and measured torque
        (n_ops, n_enc) Nm (kept for re-decoupling in the sensitivity study).
    timings : dict
        Wall time of each step (s).
    wall_s : float
        Wall time of the whole campaign (s).
    h1 : SystemGain or None
        The H1 estimate behind epsilon: magnitude, phase and coherence at every
        mechanical order (eqs 5.29, 5.30, figs 7.17, 7.18).
    decoupled : Decoupling or None
        The decoupling of the uncalibrated series: residual ``z``, ``rest`` and offset
        per set-point (eq. 5.11, figs 7.19, 7.20).
    replay : dict of str to ndarray
        Compact logs of the runs at one speed for the 3D replay (:func:`replay_logs`).
    """

    settings: CampaignSettings
    configurations: tuple[str, ...]
    speeds_hz: np.ndarray
    torques: np.ndarray
    ripple_pct: np.ndarray
    ripple_true_pct: np.ndarray
    rms_current: np.ndarray
    f_hz: np.ndarray
    controller_error_pct: np.ndarray
    controller_error_true_pct: np.ndarray
    orders: np.ndarray
    harmonics: np.ndarray
    harmonics_true: np.ndarray
    uncalibrated: StageEstimates
    calibrated: StageEstimates
    epsilon: float
    gain: dict
    decoupling: dict
    cogging_runs: np.ndarray
    rig_alpha: np.ndarray
    rig_beta: np.ndarray
    torque_gain: float
    induced: InducedCheck | None
    decouple_I: np.ndarray = field(repr=False)
    decouple_tau: np.ndarray = field(repr=False)
    timings: dict
    wall_s: float
    P: int = 8
    h1: SystemGain | None = field(default=None, repr=False)
    decoupled: Decoupling | None = field(default=None, repr=False)
    replay: dict = field(default_factory=dict, repr=False)

    # -- views --------------------------------------------------------------------------

    def index(self, configuration: str) -> int:
        """Position of a configuration label in the grids."""
        name = Configuration.parse(configuration).name
        if name not in self.configurations:
            raise ValueError(f"configuration {configuration!r} was not run")
        return self.configurations.index(name)

    def stats(self, grid: np.ndarray | None = None) -> dict:
        """Mean, standard deviation, min and max over the set-points per stage and
        configuration (fig. 7.23's points and their spread)."""
        g = self.ripple_pct if grid is None else grid
        out = {}
        for s, stage in enumerate(STAGES):
            out[stage] = {
                c: {
                    "mean": float(np.mean(g[s, k])),
                    "std": float(np.std(g[s, k])),
                    "min": float(np.min(g[s, k])),
                    "max": float(np.max(g[s, k])),
                }
                for k, c in enumerate(self.configurations)
            }
        return out

    def current_increase_pct(self) -> dict:
        """RMS current increase over SIN per stage and configuration (Table 7.2), the mean
        over the operating range of the per-set-point increase, and per torque (fig. 7.27).
        """
        if "SIN" not in self.configurations:
            return {}
        ks = self.index("SIN")
        out = {}
        for s, stage in enumerate(STAGES):
            inc = 100.0 * (self.rms_current[s] / self.rms_current[s, ks][None] - 1.0)
            out[stage] = {
                c: {
                    "mean": float(np.mean(inc[k])),
                    "by_torque": np.mean(inc[k], axis=0).tolist(),
                }
                for k, c in enumerate(self.configurations)
            }
        return out

    def bands(self) -> dict:
        """The campaign against the thesis's bands (fig. 7.23, §7.6.1, fig. 8.1)."""
        st = self.stats()

        def band(value: float, lo_hi) -> dict:
            lo, hi = lo_hi
            return {
                "value": value,
                "thesis": [lo, hi],
                "inside": bool(lo <= value <= hi),
                "side": "inside" if lo <= value <= hi else ("below" if value < lo else "above"),
            }

        prcw = [c for c in self.configurations if c != "SIN"]
        out = {}
        if "SIN" in self.configurations:
            out["sin_pct"] = band(st["uncalibrated"]["SIN"]["mean"], THESIS["sin_pct"])
        if prcw:
            u = [st["uncalibrated"][c]["mean"] for c in prcw]
            k = [st["calibrated"][c]["mean"] for c in prcw]
            out["uncalibrated_prcw_pct"] = band(float(np.mean(u)), THESIS["uncalibrated_prcw_pct"])
            out["uncalibrated_prcw_pct"]["range"] = [float(min(u)), float(max(u))]
            out["calibrated_prcw_pct"] = band(float(np.mean(k)), THESIS["calibrated_prcw_pct"])
            out["calibrated_prcw_pct"]["range"] = [float(min(k)), float(max(k))]
            best = min(prcw, key=lambda c: st["calibrated"][c]["mean"])
            tdm = [c for c in prcw if c.startswith("TDM")]
            out["tdm_lowest_or_tied"] = {
                "lowest": best,
                "value": bool(
                    tdm
                    and min(st["calibrated"][c]["mean"] for c in tdm)
                    <= st["calibrated"][best]["mean"] + 0.02
                ),
            }
        if "TDM" in self.configurations:
            v = float(np.mean(self.controller_error_pct[1, self.index("TDM")]))
            out["controller_error_pct"] = {"value": v, "thesis": THESIS["controller_error_pct"]}
        out["epsilon"] = {"value": self.epsilon, "thesis": THESIS["epsilon"]}
        return out

    def calibration(self):
        """The campaign's PTD calibration as a file hands it on (:class:`sim.ptd.Calibration`):
        TDM tables at the set-points from the calibrated stage's alpha, beta and cogging
        (referred to the torque sensor, eqs 5.1-5.3), divided by epsilon into true units
        (dynamic sensor, eq. 5.24)."""
        from ..ptd import build_calibration

        stage = self.calibrated
        return build_calibration(
            K=stage.K,
            P=self.P,
            alpha=stage.alpha,
            beta=stage.beta,
            tau_cog=stage.tau_cog,
            method="tdm",
            tau_ref=self.settings.torques,
            sensor="dynamic",
            epsilon=self.epsilon,
        )

    def table(self) -> list[dict]:
        """One row per configuration: mean and spread, uncalibrated and calibrated,
        measured and true (the fig. 7.23 summary)."""
        sm, stt = self.stats(), self.stats(self.ripple_true_pct)
        inc = self.current_increase_pct()
        rows = []
        for c in self.configurations:
            row = {"configuration": c}
            for stage in STAGES:
                row[f"{stage}_mean_pct"] = sm[stage][c]["mean"]
                row[f"{stage}_std_pct"] = sm[stage][c]["std"]
                row[f"{stage}_min_pct"] = sm[stage][c]["min"]
                row[f"{stage}_max_pct"] = sm[stage][c]["max"]
                row[f"{stage}_true_mean_pct"] = stt[stage][c]["mean"]
                if inc:
                    row[f"{stage}_current_increase_pct"] = inc[stage][c]["mean"]
            rows.append(row)
        return rows

    def to_dict(self) -> dict:
        """JSON-ready summary: scalars, short vectors and the per-set-point grids."""
        return {
            "settings": self.settings.to_dict(),
            "configurations": list(self.configurations),
            "speeds_hz": self.speeds_hz.tolist(),
            "torques": self.torques.tolist(),
            "full_scale": T_MAX_RIG,
            "headline": "measured torque (datasheet scaling, eq. 7.23), % RMS of T_max",
            "table": self.table(),
            "stats": self.stats(),
            "stats_true": self.stats(self.ripple_true_pct),
            "bands": self.bands(),
            "current_increase_pct": self.current_increase_pct(),
            "controller_error_pct": self.stats(self.controller_error_pct),
            "controller_error_true_pct": self.stats(self.controller_error_true_pct),
            "uncalibrated": self.uncalibrated.summary(),
            "calibrated": self.calibrated.summary(),
            "epsilon": self.epsilon,
            "gain": _plain(self.gain),
            "decoupling": _plain(self.decoupling),
            "rig_truth": {
                "alpha": self.rig_alpha.tolist(),
                "beta": self.rig_beta.tolist(),
                "torque_gain": self.torque_gain,
            },
            "induced": None if self.induced is None else self.induced.to_dict(),
            "timings": dict(self.timings),
            "wall_s": self.wall_s,
            "thesis": _plain(THESIS),
        }

    def arrays(self) -> dict[str, np.ndarray]:
        """The figures' arrays by name (for an .npz artifact)."""
        return {
            "speeds_hz": self.speeds_hz,
            "torques": self.torques,
            "ripple_pct": self.ripple_pct,
            "ripple_true_pct": self.ripple_true_pct,
            "rms_current": self.rms_current,
            "f_hz": self.f_hz,
            "controller_error_pct": self.controller_error_pct,
            "controller_error_true_pct": self.controller_error_true_pct,
            "orders": self.orders,
            "harmonics": self.harmonics,
            "harmonics_true": self.harmonics_true,
            "K_estimate": self.uncalibrated.K,
            "cogging_uncalibrated": self.uncalibrated.tau_cog,
            "cogging_calibrated": self.calibrated.tau_cog,
            "cogging_runs": self.cogging_runs,
        }


# ----------------------------------------------------------------------------------------
# Running


class _Meter:
    """Progress in finished rig runs over the whole campaign (``"rig run 123/374"``).

    The fraction is the runs finished over all the campaign's runs, never going back.
    Inside one compiled batch (the local path) the kernel's counters give the share of
    the batch simulated, counted in runs; on a distributed mapper every finished task is
    one run.
    """

    def __init__(self, total_runs: int, progress: Progress | None):
        self.total = max(int(total_runs), 1)
        self.done = 0.0
        self.cb = progress

    def _report(self, label: str) -> None:
        if self.cb is not None:
            n = min(int(self.done + 1e-9), self.total)
            self.cb(min(self.done / self.total, 1.0), f"{label}: rig run {n}/{self.total}")

    def part(self, n_runs: int, label: str) -> Progress | None:
        """A ``progress(fraction, message)`` for a step of ``n_runs`` runs (a
        :func:`~sim.rig.run_many` call): its fraction moves the campaign's count.
        None when nobody follows the campaign."""
        if self.cb is None:
            return None
        base = self.done

        def report(fraction: float, _message: str = "") -> None:
            done = base + min(max(float(fraction), 0.0), 1.0) * n_runs
            if done > self.done:
                self.done = done
                self._report(label)

        return report

    def finish(self, base: float, n_runs: int, label: str) -> None:
        """A step of ``n_runs`` runs started at count ``base`` is done."""
        self.done = max(self.done, base + n_runs)
        self._report(label)

    def say(self, message: str) -> None:
        if self.cb is not None:
            self.cb(min(self.done / self.total, 1.0), message)


REPLAY_F_HZ = 1.0
"""Speed whose runs the campaign keeps for the 3D replay: the top of the thesis's
operating range (0.5–1 Hz, §7.4); the campaign's speed nearest it."""
REPLAY_LOGS = ("t", "omega", "tau_meas", "i_ref", "i_true")


def replay_logs(
    stage_runs: Sequence[Sequence[Sequence]],
    configurations: Sequence[str],
    ops: Sequence[OperatingPoint],
    *,
    f_hz: float = REPLAY_F_HZ,
) -> dict[str, np.ndarray]:
    """The last logged revolution of every run at one speed, as float32 (§6.5.1 logs).

    Parameters
    ----------
    stage_runs : sequence
        ``[stage][configuration][operating point]`` of ``RigRun``.
    configurations : sequence of str
    ops : sequence of OperatingPoint
        The operating points of each series, in run order.
    f_hz : float
        The speed kept: the operating points at the campaign's speed nearest it.

    Returns
    -------
    dict
        ``t`` (edge times from the revolution's first edge, s), ``omega`` (rad/s),
        ``tau_meas`` (Nm), each ``(n_runs, 1, n_enc)``; ``i_ref``, ``i_true`` (A)
        ``(n_runs, 1, n_enc, 3)``; and the run index: ``stage`` (0 uncalibrated, 1
        calibrated), ``configuration`` (index into ``configurations``), ``tau_ref``
        (Nm) and ``f_hz`` (Hz), each ``(n_runs,)``.
    """
    if not ops or not configurations:
        return {}
    speeds = np.array(sorted({float(op.f_hz) for op in ops}))
    keep_f = float(speeds[np.argmin(np.abs(speeds - f_hz))])
    keep = [j for j, op in enumerate(ops) if float(op.f_hz) == keep_f]
    logs: dict[str, list] = {k: [] for k in REPLAY_LOGS}
    index: dict[str, list] = {"stage": [], "configuration": [], "tau_ref": [], "f_hz": []}
    for si, runs_s in enumerate(stage_runs):
        for k, runs in enumerate(runs_s):
            for j in keep:
                r = runs[j]
                for name in REPLAY_LOGS:
                    x = np.asarray(getattr(r, name), dtype=float)[-1:]
                    if name == "t":
                        x = x - x[0, 0]
                    logs[name].append(x.astype(np.float32))
                index["stage"].append(si)
                index["configuration"].append(k)
                index["tau_ref"].append(float(ops[j].tau_ref))
                index["f_hz"].append(keep_f)
    out = {name: np.stack(v) for name, v in logs.items()}
    out["stage"] = np.asarray(index["stage"], dtype=np.int32)
    out["configuration"] = np.asarray(index["configuration"], dtype=np.int32)
    out["tau_ref"] = np.asarray(index["tau_ref"])
    out["f_hz"] = np.asarray(index["f_hz"])
    return out


def _ops(settings: CampaignSettings) -> list[OperatingPoint]:
    return [OperatingPoint(tau_ref=t, f_hz=f) for f in settings.speeds_hz for t in settings.torques]


_TABLES: Memo[tuple[np.ndarray, ...]] = Memo("campaign uncalibrated tables", 12)
_INJECTION: Memo[tuple[np.ndarray, np.ndarray]] = Memo("campaign injection tables", 4)


def _read_only(arrays):
    """The arrays as a tuple, each read-only (a cached result is shared)."""
    out = tuple(np.asarray(a) for a in arrays)
    for a in out:
        a.flags.writeable = False
    return out


def _recurring_tables(
    est: StageEstimates, cfg: Configuration, torques: Sequence[float], *, P: int, L: int
) -> list[np.ndarray]:
    """:func:`stage_tables`, kept per process for the uncalibrated stage: its estimates
    come from the open-circuit test alone, so every rig of a tolerance study has the same
    ones (:func:`sim.rig.open_circuit_tests`) and the same tables. The calibrated
    stage's differ from rig to rig and are computed each time."""
    if est.stage != "uncalibrated":
        return stage_tables(est, cfg, torques, P=P, L=L)
    key = content_key(
        est.K, est.tau_cog, est.alpha, est.beta, est.epsilon, est.fdm_N, cfg, tuple(torques), P, L
    )
    return list(_TABLES.get(key, lambda: _read_only(stage_tables(est, cfg, torques, P=P, L=L))))


def _controller_errors(runs, K_est, K_true, alpha, beta) -> tuple[np.ndarray, np.ndarray]:
    """Pulsating torque of ``sum_p mean_rev(i_fb - i_ref)_p k*_p`` (fig. 8.1) and of
    ``sum_p mean_rev(i_true - (alpha i_ref + beta))_p k_p`` for each run, % of T_max.

    Phase by phase on the logs' columns (``(revs, n_enc)`` each; numpy is slow on a last
    axis of three), summed over the phases in ``np.sum(axis=-1)``'s order ``(a + b) + c``:
    the same numbers as the formula on ``(revs, n_enc, 3)`` arrays."""
    fb, tr = [], []
    for r in runs:
        e_fb = [(r.i_fb[..., p] - r.i_ref[..., p]).mean(axis=0) * K_est[:, p] for p in range(3)]
        e_tr = [
            (r.i_true[..., p] - (alpha[p] * r.i_ref[..., p] + beta[p])).mean(axis=0) * K_true[:, p]
            for p in range(3)
        ]
        fb.append(pulsating_pct((e_fb[0] + e_fb[1]) + e_fb[2], T_MAX_RIG))
        tr.append(pulsating_pct((e_tr[0] + e_tr[1]) + e_tr[2], T_MAX_RIG))
    return np.array(fb), np.array(tr)


def _harm(x: np.ndarray, P: int) -> np.ndarray:
    _, a = spectrum(x, P)
    a = a[:N_ORDERS].copy()
    a[0] = 0.0  # a dynamic sensor does not measure the average (§6.5.2)
    return a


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
    motor = cdu_motor() if motor is None else motor
    rig = rig_for(motor) if rig is None else rig
    s = CampaignSettings() if settings is None else settings
    P, n = motor.P, motor.n_enc
    for r in ptd_refusals(motor.K):  # a common current offset the PTD cannot see
        raise ValueError(r.message())
    cfgs = [Configuration.parse(c) for c in s.configurations]
    ops = _ops(s)
    nf, nt, nc = len(s.speeds_hz), len(s.torques), len(cfgs)
    n_ops = len(ops)
    total_runs = (
        len(s.speeds_hz)  # the open-circuit test: one run per speed
        + s.injection_tables
        + 2 * nc * n_ops
        + (2 * n_ops if s.induced else 0)
    )
    meter = _Meter(total_runs, progress)
    timings = {}
    seed = int(s.seed)

    # 1. open-circuit test: back EMF and dynamic cogging (§7.1.1, §7.4.2, §7.4.3)
    meter.say("open-circuit test: back EMF and cogging (§7.4.2, §7.4.3)")
    t0 = time.perf_counter()
    emf, cog = open_circuit_tests(motor, rig, speeds_hz=s.speeds_hz, revs=s.oc_revs, seed=seed)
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
    timings["open_circuit_s"] = time.perf_counter() - t0
    meter.finish(0, len(s.speeds_hz), "open-circuit test done")

    def series(est: StageEstimates, base_seed: int):
        """Every configuration at every set-point of one stage, in one run_many call
        (configuration k's point j has seed base_seed + 1000 k + j): one compiled batch
        here, one task per run on a distributed mapper."""
        I, seeds = [], []
        for k, cfg in enumerate(cfgs):
            tabs = _recurring_tables(est, cfg, s.torques, P=P, L=s.L)
            I += [tabs[j % nt] for j in range(n_ops)]
            seeds += [base_seed + 1000 * k + j for j in range(n_ops)]
        base = meter.done
        label = f"{est.stage} series"
        runs = run_many(
            motor,
            I,
            ops * nc,
            rig,
            revs=s.revs,
            seeds=seeds,
            parallel=s.parallel,
            progress=meter.part(len(I), label),
        )
        meter.finish(base, len(I), f"{est.stage} series done")
        return [runs[k * n_ops : (k + 1) * n_ops] for k in range(nc)]

    # 2. uncalibrated series (§7.4, §7.6.1)
    t0 = time.perf_counter()
    runs_u = series(uncal, seed + 10_000)
    timings["uncalibrated_s"] = time.perf_counter() - t0

    # 3a. system gain by harmonic injection (§5.4, §7.5.1)
    meter.say("system gain by harmonic injection (§7.5.1)")
    t0 = time.perf_counter()
    inj_args = dict(
        tau_ref=s.injection_tau,
        n_tables=s.injection_tables,
        amplitude=s.injection_amplitude,
        seed=seed,
    )
    I_inj, tau_em = _INJECTION.get(  # the same on every rig of a tolerance study
        content_key(est_u0.P, est_u0.K, est_u0.tau_cog, sorted(inj_args.items())),
        lambda: _read_only(injection_tables(est_u0, **inj_args)),
    )
    op_inj = OperatingPoint(tau_ref=s.injection_tau, f_hz=s.injection_f_hz)
    base = meter.done
    r_inj = run_many(
        motor,
        list(I_inj),
        [op_inj] * len(I_inj),
        rig,
        revs=s.injection_revs,
        seeds=seed + 20_000,
        parallel=s.parallel,
        progress=meter.part(len(I_inj), "harmonic injection (§7.5.1)"),
    )
    A = np.concatenate([np.repeat(t[None], s.injection_revs, axis=0) for t in tau_em])
    B = np.concatenate([r.tau_meas for r in r_inj])
    g = system_gain(A, B, n_enc=n, P=P, min_coherence=s.min_coherence)  # eqs 5.29-5.30
    eps = g.epsilon
    timings["injection_s"] = time.perf_counter() - t0
    meter.finish(base, len(I_inj), f"epsilon = {eps:.4f}")

    # 3b. decoupling of the uncalibrated series over the operating range (§7.5.2)
    t0 = time.perf_counter()
    kd = [c.name for c in cfgs].index(Configuration.parse(s.decouple_with).name)
    I_dec = np.stack([r.i_ref[0] for r in runs_u[kd]])  # the tables as the DSP holds them
    T_dec = np.stack([r.tau_meas_avg for r in runs_u[kd]])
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
    timings["decoupling_s"] = time.perf_counter() - t0

    # 4. calibrated series (§7.5, §7.6.1)
    t0 = time.perf_counter()
    runs_c = series(cal, seed + 30_000)
    timings["calibrated_s"] = time.perf_counter() - t0

    # Table 7.1
    induced = None
    if s.induced:
        from .induced import induced_error_check

        meter.say("induced-error check on the calibrated TDM tables (Table 7.1)")
        t0 = time.perf_counter()
        tabs = stage_tables(cal, Configuration(method="tdm"), s.torques, P=P, L=s.L)
        base = [tabs[j % nt] for j in range(len(ops))]
        done = meter.done
        induced = induced_error_check(
            motor,
            rig,
            estimate=est_c0,
            epsilon=eps,
            ops=ops,
            revs=s.revs,
            seed=seed + 40_000,
            parallel=s.parallel,
            tables=base,
            intended=[(cal.alpha * I + cal.beta) / eps for I in base],  # eq. 5.15 inverted
            progress=meter.part(2 * n_ops, "induced-error check (Table 7.1)"),
        )
        timings["induced_s"] = time.perf_counter() - t0
        meter.finish(done, 2 * n_ops, "induced-error check done")

    # analysis
    shape = (2, nc, nf, nt)
    grids = {k: np.zeros(shape) for k in ("rip", "true", "irms", "f", "efb", "etr")}
    harm = np.zeros((2, nc, N_ORDERS))
    harm_t = np.zeros((2, nc, N_ORDERS))
    for si, stage_runs in enumerate((runs_u, runs_c)):
        for k, runs in enumerate(stage_runs):
            efb, etr = _controller_errors(runs, K_est, motor.K, rig.alpha, rig.beta)
            grids["rip"][si, k] = np.reshape([r.pulsating_pct for r in runs], (nf, nt))
            grids["true"][si, k] = np.reshape([r.pulsating_pct_true for r in runs], (nf, nt))
            grids["irms"][si, k] = np.reshape([r.rms_current for r in runs], (nf, nt))
            grids["f"][si, k] = np.reshape([r.f_hz_mean for r in runs], (nf, nt))
            grids["efb"][si, k] = efb.reshape(nf, nt)
            grids["etr"][si, k] = etr.reshape(nf, nt)
            harm[si, k] = np.mean([_harm(r.tau_meas_avg, P) for r in runs], axis=0)
            harm_t[si, k] = np.mean([_harm(r.tau_true.mean(axis=0), P) for r in runs], axis=0)
    wall = time.perf_counter() - t_start
    timings["total_s"] = wall
    meter.say(f"campaign done in {wall:.1f} s")
    return CampaignResult(
        settings=s,
        configurations=tuple(c.name for c in cfgs),
        speeds_hz=np.asarray(s.speeds_hz),
        torques=np.asarray(s.torques),
        ripple_pct=grids["rip"],
        ripple_true_pct=grids["true"],
        rms_current=grids["irms"],
        f_hz=grids["f"],
        controller_error_pct=grids["efb"],
        controller_error_true_pct=grids["etr"],
        orders=np.arange(N_ORDERS),
        harmonics=harm,
        harmonics_true=harm_t,
        uncalibrated=uncal,
        calibrated=cal,
        epsilon=float(eps),
        gain=g.summary(),
        decoupling=d.summary(),
        cogging_runs=d.tau_cog_runs,
        rig_alpha=np.asarray(rig.alpha),
        rig_beta=np.asarray(rig.beta),
        torque_gain=float(rig.torque_gain),
        induced=induced,
        decouple_I=I_dec,
        decouple_tau=T_dec,
        timings=timings,
        wall_s=wall,
        P=int(P),
        h1=g,
        decoupled=d,
        replay=replay_logs((runs_u, runs_c), [c.name for c in cfgs], ops),
    )
