"""What the campaign gives on rigs built from parts within their datasheets (§7.4.1, §7.6.1).

The uncalibrated stage uses the datasheet scaling of §7.4.1, so its ripple depends on how
far the rig's own parts are from nominal, which the thesis does not report. This study
draws many current chains within the datasheet limits (:class:`~sim.rig.tolerance.
PartTolerances`), runs the campaign on each (on a reduced grid by default) and reports the
distribution: where the thesis's bands sit in it, and which draw is the median rig.

The default rig's current chain (:class:`~sim.rig.CurrentSensor`) is draw 103 of
``PartTolerances().draw_many(200, seed=12345)``: the draw at the (lower) median of this
study's uncalibrated TDM ripple over 200 draws on its reduced grid. Each rig carries the
winding its chain identifies as 46.3 A, so the study does not depend on the default chain.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np

from ..dispatch import current_mapper
from ..motor import Motor
from ..plain import plain as _plain
from ..rig import CurrentSensor, Rig, cdu_rig
from ..rig.tolerance import PartTolerances, with_chain
from .campaign import run_campaign
from .settings import CampaignSettings
from .setup import THESIS

STUDY_SEED = 12345
"""Seed of the draws the default rig was chosen from."""
STUDY_DRAWS = 200
MEDIAN_DRAW = 103
"""Index of the default rig's current chain among ``draw_many(STUDY_DRAWS, seed=STUDY_SEED)``."""


def study_settings(**changes) -> CampaignSettings:
    """The study's reduced campaign: 2 speeds × 3 torques, SIN, TDM and TDM*, no Table 7.1."""
    base = dict(
        speeds_hz=(0.5, 1.0),
        torques=(1.0, 3.0, 5.0),
        configurations=("SIN", "TDM", "TDM*"),
        induced=False,
    )
    base.update(changes)
    return CampaignSettings(**base)


@dataclass(frozen=True, kw_only=True, slots=True)
class ToleranceStudy:
    """The campaign over rigs drawn within the part tolerances.

    Parameters
    ----------
    seed : int
        Seed of the draws.
    configurations : tuple of str
        Configurations run (SIN first if present).
    sensors : list of CurrentSensor
        The drawn current chains.
    epsilon : ndarray (n,)
        System gain found on each rig (§7.5.1).
    uncalibrated_pct, calibrated_pct : ndarray (n, n_configurations)
        Mean measured ripple over the grid, % of T_max.
    beta_common_A, beta_differential_A : ndarray (n,)
        Each rig's current offset: the mean over the phases and the magnitude of the
        differential part's fundamental phasor ``|sum_p (beta_p - mean) e^{-j 2 pi p/3}|``.
    """

    seed: int
    configurations: tuple[str, ...]
    sensors: list
    epsilon: np.ndarray
    uncalibrated_pct: np.ndarray
    calibrated_pct: np.ndarray
    beta_common_A: np.ndarray
    beta_differential_A: np.ndarray

    @property
    def n(self) -> int:
        return len(self.sensors)

    def _col(self, name: str) -> int:
        return self.configurations.index(name)

    @property
    def _prcw(self) -> list[int]:
        return [k for k, c in enumerate(self.configurations) if c != "SIN"]

    @property
    def uncalibrated_prcw_pct(self) -> np.ndarray:
        """Mean over the PRCW configurations of each rig's uncalibrated ripple."""
        return self.uncalibrated_pct[:, self._prcw].mean(axis=1)

    @property
    def median_draw(self) -> int:
        """The draw at the (lower) median of the uncalibrated TDM (else PRCW mean) ripple:
        the ``(n - 1) // 2``-th smallest."""
        y = (
            self.uncalibrated_pct[:, self._col("TDM")]
            if "TDM" in self.configurations
            else self.uncalibrated_prcw_pct
        )
        return int(np.argsort(y, kind="stable")[(len(y) - 1) // 2])

    def summary(self) -> dict:
        """Percentiles (10, 50, 90) of each result and the share of rigs in each band."""

        def pct(v) -> dict:
            p = np.percentile(v, [10, 50, 90])
            return {"p10": float(p[0]), "p50": float(p[1]), "p90": float(p[2])}

        out = {
            "draws": self.n,
            "seed": self.seed,
            "epsilon": pct(self.epsilon),
            "beta_common_A": pct(np.abs(self.beta_common_A)),
            "beta_differential_A": pct(self.beta_differential_A),
            "uncalibrated_pct": {
                c: pct(self.uncalibrated_pct[:, k]) for k, c in enumerate(self.configurations)
            },
            "calibrated_pct": {
                c: pct(self.calibrated_pct[:, k]) for k, c in enumerate(self.configurations)
            },
            "median_draw": self.median_draw,
        }
        shares = {}
        if "SIN" in self.configurations:
            lo, hi = THESIS["sin_pct"]
            v = self.uncalibrated_pct[:, self._col("SIN")]
            shares["sin_in_band"] = float(np.mean((v >= lo) & (v <= hi)))
        if self._prcw:
            lo, hi = THESIS["uncalibrated_prcw_pct"]
            v = self.uncalibrated_prcw_pct
            shares["uncalibrated_prcw_in_band"] = float(np.mean((v >= lo) & (v <= hi)))
            shares["uncalibrated_prcw_at_least_low_edge"] = float(np.mean(v >= lo))
            lo, hi = THESIS["calibrated_prcw_pct"]
            v = self.calibrated_pct[:, self._prcw].mean(axis=1)
            shares["calibrated_prcw_in_band"] = float(np.mean((v >= lo) & (v <= hi)))
        out["share_in_thesis_band"] = shares
        return out

    def to_dict(self) -> dict:
        out = {f.name: _plain(getattr(self, f.name)) for f in fields(self) if f.name != "sensors"}
        out["sensors"] = [
            {k: _plain(getattr(s, k)) for k in ("e_lem", "e_div", "e_adc", "V_os", "n_os")}
            for s in self.sensors
        ]
        out["summary"] = self.summary()
        return out


def _beta_parts(rig: Rig) -> tuple[float, float]:
    b = np.asarray(rig.beta, dtype=float)
    cm = float(b.mean())
    phasor = np.sum((b - cm) * np.exp(-2j * np.pi * np.arange(3) / 3))
    return cm, float(abs(phasor))


def run_draw(
    cs: CurrentSensor,
    *,
    settings: CampaignSettings | None = None,
    rig: Rig | None = None,
    motor: Motor | None = None,
) -> dict:
    """The study's campaign on one current chain (with the winding it identifies as 46.3 A):
    configurations, mean ripple per configuration uncalibrated and calibrated (%),
    epsilon and the chain's offsets (A)."""
    s = study_settings() if settings is None else settings
    r_i = with_chain(cdu_rig() if rig is None else rig, cs)
    res = run_campaign(motor=motor, rig=r_i, settings=s)
    st = res.stats()
    c, d = _beta_parts(r_i)
    return {
        "configurations": res.configurations,
        "uncalibrated_pct": [st["uncalibrated"][k]["mean"] for k in res.configurations],
        "calibrated_pct": [st["calibrated"][k]["mean"] for k in res.configurations],
        "epsilon": float(res.epsilon),
        "beta_common_A": c,
        "beta_differential_A": d,
    }


def _draw_task(item: tuple) -> dict:
    """One draw of :func:`tolerance_study`: ``(sensor, settings, rig, motor)`` in,
    :func:`run_draw`'s dict out (a task of a distributed mapper)."""
    cs, settings, rig, motor = item
    return run_draw(cs, settings=settings, rig=rig, motor=motor)


def tolerance_study(
    n_draws: int = STUDY_DRAWS,
    *,
    seed: int = STUDY_SEED,
    tolerances: PartTolerances | None = None,
    settings: CampaignSettings | None = None,
    motor: Motor | None = None,
    rig: Rig | None = None,
    progress: Callable[[float, str], None] | None = None,
) -> ToleranceStudy:
    """Run the campaign on ``n_draws`` rigs whose current chains are drawn within
    ``tolerances`` (everything else as ``rig``, default :func:`cdu_rig`), each with the
    winding its chain identifies as eq. 7.1's 46.3 A (:func:`~sim.rig.tolerance.with_chain`).

    The draws are independent pieces (:mod:`sim.dispatch`): under a distributed mapper
    (``ProcessMapper``, Dask) each is one task on one core, with the same result. About
    14 million 100 kHz steps of the rig kernel per draw on the default reduced grid
    (docs/scale.md).
    """
    tol = PartTolerances() if tolerances is None else tolerances
    s = study_settings() if settings is None else settings
    base = cdu_rig() if rig is None else rig
    sensors: list[CurrentSensor] = tol.draw_many(n_draws, seed=seed)
    mapper = current_mapper()
    # one task per draw on a distributed mapper (sim.dispatch), each on one core (the
    # points of a draw in one compiled call, not spread over cores: the same runs);
    # here, one after another
    s_task = dataclasses.replace(s, parallel=False) if mapper.distributed else s
    items = [(cs, s_task, base, motor) for cs in sensors]

    def on_done(finished: int, total: int) -> None:
        if progress is not None:
            progress(finished / total, f"rig {finished}/{total} done")

    if mapper.distributed:
        results = mapper.map(_draw_task, items, on_done=on_done)
    else:
        results = []
        for i, item in enumerate(items):
            results.append(_draw_task(item))
            if progress is not None:
                unc_i = results[-1]["uncalibrated_pct"]
                progress(
                    (i + 1) / len(items),
                    f"rig {i + 1}/{len(items)}: uncalibrated "
                    + ", ".join(
                        f"{c} {v:.2f} %"
                        for c, v in zip(results[-1]["configurations"], unc_i, strict=True)
                    ),
                )
    configs: tuple[str, ...] = results[-1]["configurations"] if results else ()
    eps = [r["epsilon"] for r in results]
    unc = [r["uncalibrated_pct"] for r in results]
    cal = [r["calibrated_pct"] for r in results]
    bc = [r["beta_common_A"] for r in results]
    bd = [r["beta_differential_A"] for r in results]
    return ToleranceStudy(
        seed=int(seed),
        configurations=tuple(configs),
        sensors=sensors,
        epsilon=np.asarray(eps),
        uncalibrated_pct=np.asarray(unc),
        calibrated_pct=np.asarray(cal),
        beta_common_A=np.asarray(bc),
        beta_differential_A=np.asarray(bd),
    )
