"""Sensitivity on the rig (§7.7, figs 7.28–7.31) and the ripple floor (§9.1.1).

:func:`rig_sensitivity` starts from a campaign's PTD calibration and runs the calibrated
tables with one estimate deliberately wrong — alpha_a (phase a's plant gain relative to
the estimate, phases b and c the other way so the product stays one, §5.5), beta_a (the
plant's offset in phase a beyond the estimate, A), the cogging estimate's scale, and the
system gain epsilon (decoupled again with the wrong epsilon, as a wrong §7.5.1 result
would be used) — next to the theoretical curve of :mod:`sim.ptd.sensitivity`.

:func:`ripple_floor` repeats the whole calibration with a better current path: an exact
current sensor (no gain, offset or noise error), dead-time compensation, a floating-point
PI (no duty quantisation). §9.1.1 expects the current controller to be what limits the
calibrated ripple.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..motor import Motor, cdu_motor
from ..ptd import decouple
from ..ptd.sensitivity import RANGES, ripple_with_errors, tolerance_band
from ..rig import OperatingPoint, Rig, rig_for, run_many
from .campaign import run_campaign
from .progress import Progress
from .result import CampaignResult
from .settings import CampaignSettings
from .setup import THESIS, TORQUES_NM, Configuration
from .stages import StageEstimates, stage_tables

PARAMETERS = ("alpha_a", "beta_a", "cog_scale", "epsilon")
DEFAULT_VALUES = {
    "alpha_a": tuple(np.round(np.linspace(*RANGES["alpha_a"], 9), 4)),  # fig. 7.28: 9 runs
    "beta_a": tuple(np.round(np.linspace(*RANGES["beta_a"], 11), 4)),  # fig. 7.29: 11
    "cog_scale": tuple(np.round(np.linspace(*RANGES["cog_scale"], 13), 4)),  # fig. 7.30
    "epsilon": tuple(np.round(np.linspace(*RANGES["epsilon"], 9), 4)),  # fig. 7.31
}
NOMINAL = {"alpha_a": 1.0, "beta_a": 0.0, "cog_scale": 1.0, "epsilon": 1.0}


@dataclass(frozen=True, kw_only=True, slots=True)
class RigCurve:
    """Ripple against one estimate's error on the rig (one of figs 7.28–7.31).

    Parameters
    ----------
    parameter : str
    values : ndarray
    ripple_pct : ndarray
        Measured ripple (% of T_max, datasheet units), mean over the set-points.
    ripple_true_pct : ndarray
        True-torque ripple, mean over the set-points.
    ripple_pct_by_op : ndarray (n_values, n_ops)
    theoretical_pct : ndarray
        :func:`sim.ptd.sensitivity.ripple_with_errors` (true torque, exact current loop).
    band, band_true : tuple or None
        Where the measured (true) ripple stays below the threshold.
    """

    parameter: str
    values: np.ndarray
    ripple_pct: np.ndarray
    ripple_true_pct: np.ndarray
    ripple_pct_by_op: np.ndarray
    theoretical_pct: np.ndarray
    band: tuple[float, float] | None
    band_true: tuple[float, float] | None


@dataclass(frozen=True, kw_only=True, slots=True)
class RigSensitivity:
    """The rig sensitivity study (§7.7).

    Parameters
    ----------
    method : str
        Configuration label.
    threshold_pct : float
    nominal_pct : float
        Measured ripple with the campaign's calibration unchanged.
    curves : dict of str -> RigCurve
    speeds_hz, torques : tuple of float
    """

    method: str
    threshold_pct: float
    nominal_pct: float
    curves: dict
    speeds_hz: tuple[float, ...]
    torques: tuple[float, ...]

    def bands(self) -> dict:
        """Tolerance bands next to the thesis's."""
        out = {}
        for name, c in self.curves.items():
            lo, hi = float(c.values[0]), float(c.values[-1])
            out[name] = {
                "band": None if c.band is None else list(c.band),
                "band_true": None if c.band_true is None else list(c.band_true),
                "open_low": c.band is not None and c.band[0] <= lo,
                "open_high": c.band is not None and c.band[1] >= hi,
                "thesis": THESIS["bands"][name],
            }
        return out

    def to_dict(self) -> dict:
        return {
            "method": self.method,
            "threshold_pct": self.threshold_pct,
            "nominal_pct": self.nominal_pct,
            "speeds_hz": list(self.speeds_hz),
            "torques": list(self.torques),
            "bands": self.bands(),
            "curves": {
                k: {
                    "values": c.values.tolist(),
                    "ripple_pct": c.ripple_pct.tolist(),
                    "ripple_true_pct": c.ripple_true_pct.tolist(),
                    "theoretical_pct": c.theoretical_pct.tolist(),
                }
                for k, c in self.curves.items()
            },
        }

    def arrays(self) -> dict[str, np.ndarray]:
        out = {}
        for k, c in self.curves.items():
            out[f"{k}_values"] = c.values
            out[f"{k}_ripple_pct"] = c.ripple_pct
            out[f"{k}_ripple_true_pct"] = c.ripple_true_pct
            out[f"{k}_ripple_pct_by_op"] = c.ripple_pct_by_op
            out[f"{k}_theoretical_pct"] = c.theoretical_pct
        return out


def rig_sensitivity(
    campaign: CampaignResult,
    motor: Motor | None = None,
    rig: Rig | None = None,
    *,
    method: str = "TDM",
    values: dict | None = None,
    speeds_hz: Sequence[float] = (0.5, 1.0),
    torques: Sequence[float] = TORQUES_NM,
    revs: int = 2,
    seed: int = 50_000,
    threshold_pct: float = 1.0,
    parallel: bool = True,
    progress: Progress | None = None,
) -> RigSensitivity:
    """Ripple on the rig against errors in the calibrated estimates (figs 7.28–7.31).

    Parameters
    ----------
    campaign : CampaignResult
        Its calibration (and its decoupled series, for the epsilon curve) is the nominal.
    motor, rig
        The campaign's motor and rig (defaults: the cdu presets).
    method : str
        Configuration whose calibrated tables are run (TDM, as fig. 7.25's best).
    values : dict, optional
        Parameter -> values (default: the thesis's axes; any subset of the four).
    speeds_hz, torques
        Set-points averaged.
    threshold_pct : float
        Ripple bound of the bands (1 %).
    """
    motor = cdu_motor() if motor is None else motor
    rig = rig_for(motor) if rig is None else rig
    cfg = Configuration.parse(method)
    vals = {k: np.asarray(v, dtype=float) for k, v in (values or DEFAULT_VALUES).items()}
    for k in vals:
        if k not in PARAMETERS:
            raise ValueError(f"values: unknown parameter {k!r}; choose from {PARAMETERS}")
    bench = _Bench(
        motor=motor,
        rig=rig,
        cfg=cfg,
        ops=[OperatingPoint(tau_ref=float(t), f_hz=float(f)) for f in speeds_hz for t in torques],
        torques=torques,
        P=campaign.P,
        L=campaign.settings.L,
        revs=revs,
        parallel=parallel,
    )
    total = sum(v.size for v in vals.values()) + 1
    done = 0

    def tick(message: str) -> None:
        nonlocal done
        done += 1
        if progress:
            progress(done / total, message)

    nominal = float(np.mean(bench.run(campaign.calibrated, seed)[0]))
    tick(f"rig sensitivity: nominal {nominal:.3f} %")
    curves = {
        name: _curve(bench, campaign, name, v, seed=seed, threshold_pct=threshold_pct, tick=tick)
        for name, v in vals.items()
    }
    return RigSensitivity(
        method=cfg.name,
        threshold_pct=float(threshold_pct),
        nominal_pct=nominal,
        curves=curves,
        speeds_hz=tuple(float(f) for f in speeds_hz),
        torques=tuple(float(t) for t in torques),
    )


@dataclass(frozen=True, kw_only=True, slots=True)
class _Bench:
    """The runs of the sensitivity study: one configuration's calibrated tables at every
    operating point (speeds x torques, torques innermost) on the campaign's motor and rig."""

    motor: Motor
    rig: Rig
    cfg: Configuration
    ops: list[OperatingPoint]
    torques: Sequence[float]
    P: int
    L: int
    revs: int
    parallel: bool

    def run(self, est: StageEstimates, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """Measured and true ripple (% of T_max) at each operating point with ``est``."""
        tabs = stage_tables(est, self.cfg, self.torques, P=self.P, L=self.L)
        I = [tabs[j % len(self.torques)] for j in range(len(self.ops))]
        runs = run_many(
            self.motor, I, self.ops, self.rig, revs=self.revs, seeds=seed, parallel=self.parallel
        )
        return (
            np.array([r.pulsating_pct for r in runs]),
            np.array([r.pulsating_pct_true for r in runs]),
        )


def _curve(
    bench: _Bench,
    campaign: CampaignResult,
    name: str,
    v: np.ndarray,
    *,
    seed: int,
    threshold_pct: float,
    tick: Callable[[str], None],
) -> RigCurve:
    """One figure of figs 7.28–7.31: the rig's ripple at each value of parameter
    ``name`` (value j seeded ``seed + 100 (j + 1)``), the theoretical curve beside it."""
    meas, true = [], []
    for j, x in enumerate(v):
        m, t = bench.run(_wrong_estimate(campaign, name, x), seed + 100 * (j + 1))
        meas.append(m)
        true.append(t)
        tick(f"rig sensitivity: {name} = {x:g}")
    meas, true = np.array(meas), np.array(true)
    theo = []
    for x in v:
        kw = dict(NOMINAL)
        kw[name] = float(x)
        theo.append(
            ripple_with_errors(
                bench.motor,
                method=bench.cfg.method,
                star=bench.cfg.star,
                tau_ref=tuple(bench.torques),
                **kw,
            )
        )
    mm, tm = meas.mean(axis=1), true.mean(axis=1)
    return RigCurve(
        parameter=name,
        values=v,
        ripple_pct=mm,
        ripple_true_pct=tm,
        ripple_pct_by_op=meas,
        theoretical_pct=np.array(theo),
        band=tolerance_band(v, mm, NOMINAL[name], threshold_pct),
        band_true=tolerance_band(v, tm, NOMINAL[name], threshold_pct),
    )


def _wrong_estimate(campaign: CampaignResult, name: str, x: float) -> StageEstimates:
    """The campaign's calibrated estimates with parameter ``name`` wrong by ``x``."""
    cal = campaign.calibrated
    if name == "alpha_a":
        ratio = np.array([x, x**-0.5, x**-0.5])  # plant / estimate (§5.5)
        return dataclasses.replace(cal, alpha=cal.alpha / ratio)
    if name == "beta_a":
        return dataclasses.replace(cal, beta=cal.beta - cal.epsilon * np.array([x, 0.0, 0.0]))
    if name == "cog_scale":
        return dataclasses.replace(cal, tau_cog=cal.tau_cog * x)
    # a wrong system gain used for the decoupling and the reference (§5.3)
    eps = campaign.epsilon * x
    d = decouple(
        campaign.decouple_I,
        campaign.decouple_tau,
        cal.K,
        P=campaign.P,
        sensor="dynamic",
        epsilon=eps,
    )
    return dataclasses.replace(cal, alpha=d.alpha, beta=d.beta, tau_cog=d.tau_cog, epsilon=eps)


# ----------------------------------------------------------------------------------------
# Ripple floor (§9.1.1)


def exact_sensor(rig: Rig) -> Rig:
    """The rig with an exact current sensor: no gain, offset or noise error, and the
    controller's conversion equal to the true one."""
    cs = rig.current_sensor.replace(e_lem=0.0, e_div=0.0, e_adc=0.0, V_os=0.0, n_os=0.0, noise=0.0)
    est = rig.estimates.replace(G_star=float(cs.G[0]), o_star=float(cs.o[0]))
    return rig.replace(current_sensor=cs, estimates=est, name=rig.name + "+exact-sensor")


def dead_time_compensated(rig: Rig) -> Rig:
    """The rig with ideal dead-time compensation (the bridge's dead-time error removed)."""
    return rig.replace(plant=rig.plant.replace(t_dead=0.0), name=rig.name + "+dead-time")


def floating_point_pi(rig: Rig) -> Rig:
    """The rig with the PI in floating point (no fixed-point duty quantisation)."""
    return rig.replace(
        controller=rig.controller.replace(fixed_point=False), name=rig.name + "+float-pi"
    )


FLOOR_STEPS = (
    ("default rig", ()),
    ("exact current sensor", (exact_sensor,)),
    ("+ dead-time compensation", (exact_sensor, dead_time_compensated)),
    ("+ floating-point PI", (exact_sensor, dead_time_compensated, floating_point_pi)),
)
"""The current paths of the floor study, each adding to the one before."""


@dataclass(frozen=True, kw_only=True, slots=True)
class FloorResult:
    """Calibrated ripple with successively better current paths (§9.1.1).

    Parameters
    ----------
    steps : tuple of str
    ripple_pct, ripple_true_pct : ndarray (n_steps,)
        Calibrated measured and true ripple (% of T_max), mean over the set-points.
    ripple_max_pct : ndarray (n_steps,)
        Largest calibrated measured ripple of any set-point.
    controller_error_pct : ndarray (n_steps,)
        Fig. 8.1's reconstruction for each.
    uncalibrated_pct : ndarray (n_steps,)
    target_pct : float
        0.3 % (the issue's target), against the thesis's ~1 %.
    method : str
    """

    steps: tuple[str, ...]
    ripple_pct: np.ndarray
    ripple_true_pct: np.ndarray
    ripple_max_pct: np.ndarray
    controller_error_pct: np.ndarray
    uncalibrated_pct: np.ndarray
    target_pct: float
    method: str

    def to_dict(self) -> dict:
        return {
            "method": self.method,
            "target_pct": self.target_pct,
            "thesis_floor_pct": THESIS["floor_pct"],
            "rows": [
                {
                    "step": s,
                    "calibrated_pct": float(self.ripple_pct[k]),
                    "calibrated_true_pct": float(self.ripple_true_pct[k]),
                    "calibrated_max_pct": float(self.ripple_max_pct[k]),
                    "controller_error_pct": float(self.controller_error_pct[k]),
                    "uncalibrated_pct": float(self.uncalibrated_pct[k]),
                    "meets_target": bool(self.ripple_pct[k] <= self.target_pct),
                }
                for k, s in enumerate(self.steps)
            ],
        }

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            k: np.asarray(getattr(self, k))
            for k in ("ripple_pct", "ripple_true_pct", "ripple_max_pct", "controller_error_pct")
        }


def ripple_floor(
    motor: Motor | None = None,
    rig: Rig | None = None,
    settings: CampaignSettings | None = None,
    *,
    method: str = "TDM",
    target_pct: float = 0.3,
    progress: Progress | None = None,
) -> FloorResult:
    """Calibrated ripple as the current path improves (§9.1.1), the full PTD calibration
    (open-circuit test, injection, decoupling) repeated on each rig."""
    motor = cdu_motor() if motor is None else motor
    rig = rig_for(motor) if rig is None else rig
    name = Configuration.parse(method).name
    base = CampaignSettings() if settings is None else settings
    s = dataclasses.replace(base, configurations=(name,), decouple_with=name, induced=False)
    rows = []
    for k, (label, mods) in enumerate(FLOOR_STEPS):
        r = rig
        for f in mods:
            r = f(r)

        def sub(frac: float, msg: str, k=k, label=label) -> None:
            if progress:
                progress((k + frac) / len(FLOOR_STEPS), f"floor [{label}]: {msg}")

        res = run_campaign(motor, r, s, progress=sub)
        rows.append(
            (
                float(np.mean(res.ripple_pct[1, 0])),
                float(np.mean(res.ripple_true_pct[1, 0])),
                float(np.max(res.ripple_pct[1, 0])),
                float(np.mean(res.controller_error_pct[1, 0])),
                float(np.mean(res.ripple_pct[0, 0])),
            )
        )
    a = np.array(rows)
    return FloorResult(
        steps=tuple(s for s, _ in FLOOR_STEPS),
        ripple_pct=a[:, 0],
        ripple_true_pct=a[:, 1],
        ripple_max_pct=a[:, 2],
        controller_error_pct=a[:, 3],
        uncalibrated_pct=a[:, 4],
        target_pct=float(target_pct),
        method=name,
    )


__all__ = [
    "DEFAULT_VALUES",
    "FLOOR_STEPS",
    "PARAMETERS",
    "FloorResult",
    "RigCurve",
    "RigSensitivity",
    "dead_time_compensated",
    "exact_sensor",
    "floating_point_pi",
    "rig_sensitivity",
    "ripple_floor",
]
