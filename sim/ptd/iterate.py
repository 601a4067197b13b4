"""Iterated PTD calibration: calibrate, run, calibrate again (the adaptive idea of §9.1.3).

Each round commands the tables compensated with the current estimates (eq. 5.15),
measures them, decouples the measured torque (§5.2–5.3) and takes the new alpha, beta and
cogging as the next estimates; it stops when the pulsating torque stops falling.

From the second round on the tables compensate cogging, so the commanded torque is not
constant and eq. 5.24 does not hold (see :mod:`sim.ptd.decouple`): with the
default shared-cogging model the compensation drops out, with the residual model the
cogging part of each table is passed as ``I_cog`` so the residual is the cogging left
after compensation and the estimate is updated incrementally. Each round estimates the
plant's alpha and beta afresh (eq. 5.5 refers to the table as commanded); ``pool=True``
decouples all rounds' runs together, which averages the noise down.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..evaluate import T_MAX_RIG
from ..motor import Motor
from .cogging import COGGING_STEP
from .compensate import Calibration, build_calibration, compensate
from .decouple import Decoupling, decouple


@dataclass(frozen=True, kw_only=True, slots=True)
class Round:
    """One round: the estimates commanded, the pulsating torque measured with them and
    the decoupling of that measurement.

    Parameters
    ----------
    index : int
        0 for the uncalibrated round.
    alpha, beta : ndarray, shape (3,)
        Estimates the round's tables were compensated with (beta in A).
    tau_cog : ndarray, shape (n_enc,)
        Cogging estimate compensated (Nm).
    pulsating_pct : ndarray, shape (n_setpoints,)
        RMS pulsating measured torque in % of ``full_scale`` (eq. 2.45).
    mean_pulsating_pct : float
        Its mean over the set-points.
    decoupling : Decoupling
        What the round's measurement decoupled into (the next round's estimates).
    """

    index: int
    alpha: np.ndarray
    beta: np.ndarray
    tau_cog: np.ndarray
    pulsating_pct: np.ndarray
    mean_pulsating_pct: float
    decoupling: Decoupling


@dataclass(frozen=True, kw_only=True, slots=True)
class Iteration:
    """The rounds of an iterated calibration and the calibration to keep.

    Parameters
    ----------
    rounds : tuple of Round
    best : int
        Index of the round with the least pulsating torque.
    calibration : Calibration
        The estimates of the best round with their tables.
    converged : bool
        Whether it stopped because the pulsating torque stopped falling.
    """

    rounds: tuple[Round, ...]
    best: int
    calibration: Calibration
    converged: bool

    def table(self) -> list[dict]:
        """One plain row per round (for reports)."""
        return [
            {
                "round": r.index,
                "mean_pulsating_pct": r.mean_pulsating_pct,
                "alpha": r.alpha.tolist(),
                "beta": r.beta.tolist(),
                "cogging_rms": float(np.sqrt(np.mean(r.tau_cog**2))),
            }
            for r in self.rounds
        ]


def iterate_calibration(
    measure: Callable[[np.ndarray], np.ndarray],
    *,
    K: np.ndarray,
    P: int,
    method: str = "tdm",
    tau_ref: Sequence[float] = (1.0, 2.0, 3.0, 4.0, 5.0),
    tau_cog0: np.ndarray | None = None,
    alpha0=None,
    beta0=None,
    sensor: str = "full",
    epsilon: float | None = None,
    model: str = "shared",
    star: bool = False,
    max_rounds: int = 6,
    min_improvement: float = 0.02,
    floor_pct: float = 1e-9,
    pool: bool = False,
    full_scale: float = T_MAX_RIG,
    cogging_step: int | None = COGGING_STEP,
) -> Iteration:
    """Calibrate, run and calibrate again until the pulsating torque stops falling.

    The rounds command each set-point in the torque sensor's units (eq. 5.21), as the
    thesis does; the calibration handed on is in true units for a dynamic sensor (see
    :func:`sim.ptd.compensate.build_calibration`).

    Parameters
    ----------
    measure : callable
        ``measure(I_ref) -> tau_meas``: runs tables (n_setpoints, n_enc, 3) in A on the
        rig (or a plant) and returns the measured torque per encoder state
        (n_setpoints, n_enc) in Nm, revolutions averaged.
    K : ndarray, shape (n_enc, 3)
        Back EMF (V·s/rad).
    P : int
        Pole pairs.
    tau_cog0, alpha0, beta0 : optional
        Initial estimates (datasheet: alpha 1, beta 0; cogging from a separate
        measurement, or none).
    sensor, epsilon, model : as :func:`sim.ptd.decouple.decouple`.
    max_rounds : int
        Calibrations at most (rounds measured: ``max_rounds + 1``).
    min_improvement : float
        Stop when a round lowers the mean pulsating torque by less than this fraction.
    floor_pct : float
        Stop as soon as the mean pulsating torque is below this (% of full scale): there
        is nothing left to calibrate, and relative changes of round-off are meaningless.
    pool : bool
        Decouple the runs of all rounds so far together (shared model).
    full_scale : float
        Full scale of the pulsating torque (Nm; T_max of eq. 2.45).
    """
    K = np.asarray(K, dtype=float)
    n = K.shape[0]
    start = (
        np.ones(3) if alpha0 is None else np.asarray(alpha0, dtype=float),
        np.zeros(3) if beta0 is None else np.asarray(beta0, dtype=float),
        np.zeros(n) if tau_cog0 is None else np.asarray(tau_cog0, dtype=float),
    )
    plan = _Plan(
        measure=measure,
        K=K,
        P=P,
        method=method,
        tau_ref=tau_ref,
        star=star,
        decoupling=dict(
            P=P, sensor=sensor, epsilon=epsilon, model=model, cogging_step=cogging_step
        ),
        pool=pool and model == "shared",
        full_scale=full_scale,
    )
    rounds, converged = _rounds(plan, start, max_rounds, min_improvement, floor_pct)
    best = int(np.argmin([r.mean_pulsating_pct for r in rounds]))
    cal = _calibration(rounds, best, plan, sensor=sensor, epsilon=epsilon)
    return Iteration(rounds=tuple(rounds), best=best, calibration=cal, converged=converged)


@dataclass(frozen=True, kw_only=True, slots=True)
class _Plan:
    """What every round of :func:`iterate_calibration` does alike.

    Parameters
    ----------
    measure : callable
        Runs tables and returns their measured torque.
    K : ndarray, shape (n_enc, 3)
    P : int
    method : str
    tau_ref : sequence of float
        Set-points (Nm).
    star : bool
    decoupling : dict
        The keywords of :func:`sim.ptd.decouple.decouple`.
    pool : bool
        Decouple the runs of all rounds so far together.
    full_scale : float
        Full scale of the pulsating torque (Nm).
    """

    measure: Callable[[np.ndarray], np.ndarray]
    K: np.ndarray
    P: int
    method: str
    tau_ref: Sequence[float]
    star: bool
    decoupling: dict
    pool: bool
    full_scale: float


def _rounds(
    plan: _Plan, start: tuple, max_rounds: int, min_improvement: float, floor_pct: float
) -> tuple[list[Round], bool]:
    """Measure, decouple and take the new estimates until the pulsating torque stops
    falling (or ``max_rounds`` calibrations); returns the rounds and whether it stopped."""
    alpha, beta, cog = start
    rounds: list[Round] = []
    seen_I, seen_T = [], []
    for k in range(int(max_rounds) + 1):
        I, Ic, T = _measure_round(plan, alpha, beta, cog)
        ripple = 100.0 * np.sqrt(np.mean((T - T.mean(axis=1, keepdims=True)) ** 2, axis=1))
        ripple = ripple / plan.full_scale  # eq. 2.45
        if plan.pool:
            seen_I.append(I)
            seen_T.append(T)
            d = decouple(np.concatenate(seen_I), np.concatenate(seen_T), plan.K, **plan.decoupling)
        else:
            d = decouple(I, T, plan.K, I_cog=Ic, **plan.decoupling)
        rounds.append(
            Round(
                index=k,
                alpha=alpha,
                beta=beta,
                tau_cog=cog,
                pulsating_pct=ripple,
                mean_pulsating_pct=float(np.mean(ripple)),
                decoupling=d,
            )
        )
        if k >= 1:
            prev = rounds[-2].mean_pulsating_pct
            now = rounds[-1].mean_pulsating_pct
            if now >= prev * (1.0 - min_improvement) or now < floor_pct:
                return rounds, True
        alpha, beta, cog = d.alpha, d.beta, d.tau_cog
    return rounds, False


def _measure_round(
    plan: _Plan, alpha: np.ndarray, beta: np.ndarray, cog: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A round's tables compensated with the estimates (eq. 5.15), their cogging parts
    (eq. 5.12), both (n_setpoints, n_enc, 3) A, and the torque measured with them."""
    est = Motor(P=plan.P, K=plan.K, tau_cog=cog)
    tabs = [
        compensate(est, plan.method, t, alpha=alpha, beta=beta, star=plan.star)
        for t in plan.tau_ref
    ]
    I = np.stack([t.I_ref for t in tabs])
    Ic = np.stack([t.I_cog for t in tabs])
    T = np.asarray(plan.measure(I), dtype=float)
    if T.shape != I.shape[:2]:
        raise ValueError(f"measure() must return shape {I.shape[:2]}, got {T.shape}")
    return I, Ic, T


def _calibration(
    rounds: list[Round], best: int, plan: _Plan, *, sensor: str, epsilon: float | None
) -> Calibration:
    """The calibration of the estimates the best round commanded."""
    b = rounds[best]
    return build_calibration(
        K=plan.K,
        P=plan.P,
        alpha=b.alpha,
        beta=b.beta,
        tau_cog=b.tau_cog,
        sensor=sensor,
        epsilon=epsilon,
        residual_rms=rounds[best - 1].decoupling.residual_rms if best else float("nan"),
        # decoupled estimates are referred to the sensor (eqs 5.1-5.3) and go to true units;
        # round 0's are the caller's own starting values and are handed on as given
        true_units=bool(best > 0 and sensor == "dynamic" and epsilon is not None),
        method=plan.method,
        tau_ref=plan.tau_ref,
        star=plan.star,
    )
