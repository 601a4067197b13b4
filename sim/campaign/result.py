"""Everything a campaign measured, and its views against the thesis (§7.4–7.6)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..evaluate import T_MAX_RIG
from ..plain import plain as _plain
from ..ptd import build_calibration
from ..ptd.decouple import Decoupling
from ..ptd.gain import SystemGain
from .induced import InducedCheck
from .settings import CampaignSettings
from .setup import THESIS, Configuration
from .stages import STAGES, StageEstimates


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
        Compact logs of the runs at one speed for the 3D replay
        (:func:`~sim.campaign.replay.replay_logs`).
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
