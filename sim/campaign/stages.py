"""The controller's estimates of each stage of a campaign and the tables made from them.

A stage is ``"uncalibrated"`` (§7.4: the current chain at its datasheet scaling, the back
EMF and cogging from the open-circuit test) or ``"calibrated"`` (§7.5: the PTD's alpha,
beta, cogging and epsilon, eqs 5.12–5.15).

Calibrated set-points. Eq. 5.15 makes the *measured* torque equal the reference (eq.
5.21). The alphas of a dynamic sensor carry the sensor's gain (their torque-weighted mean
is epsilon, eq. 5.27), so eq. 5.15 with the set-point as the reference would raise the
true torque by 1/epsilon (25 %, beyond the brake's 5 Nm at 0.5 Hz). The set-point is the
true torque, so the reference of eq. 5.15 is the set-point as the sensor reads it,
``epsilon tau_ref``: the true mean torque stays at the set-point while the imbalance and
cogging compensation is exactly that of eq. 5.15.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..memo import Memo, content_key
from ..methods import reference_current
from ..motor import Motor
from ..ptd import compensate
from .setup import Configuration

STAGES = ("uncalibrated", "calibrated")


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


_TABLES: Memo[tuple[np.ndarray, ...]] = Memo("campaign uncalibrated tables", 12)


def read_only(arrays) -> tuple[np.ndarray, ...]:
    """The arrays as a tuple, each read-only (a cached result is shared)."""
    out = tuple(np.asarray(a) for a in arrays)
    for a in out:
        a.flags.writeable = False
    return out


def recurring_tables(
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
    return list(_TABLES.get(key, lambda: read_only(stage_tables(est, cfg, torques, P=P, L=L))))
