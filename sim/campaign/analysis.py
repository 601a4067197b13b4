"""What a campaign's series measured, on the grids of its result (§7.6, figs C.10, C.11, 8.1).

Grids are indexed ``[stage, configuration, speed, torque]``: the pulsating measured and
true torque of each run (eq. 2.45), its RMS current, its mean speed and the controller's
error (fig. 8.1); per stage and configuration, the electrical harmonics of the torque,
the mean over the set-points.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..evaluate import T_MAX_RIG, pulsating_pct, spectrum

N_ORDERS = 21
"""Electrical harmonics 0..20 of the harmonic comparison (figs C.10, C.11)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class Measured:
    """The grids of :class:`~sim.campaign.result.CampaignResult` of the same names.

    Parameters
    ----------
    ripple_pct, ripple_true_pct : ndarray (2, n_cfg, n_f, n_t)
        RMS pulsating measured (datasheet units) and true torque, % of T_max (eq. 2.45).
    rms_current : ndarray (2, n_cfg, n_f, n_t)
        Total RMS of the true phase currents (A).
    f_hz : ndarray (2, n_cfg, n_f, n_t)
        Mean speed reached (Hz).
    controller_error_pct, controller_error_true_pct : ndarray (2, n_cfg, n_f, n_t)
        Pulsating torque of the current error, from the feedback and the estimate (fig.
        8.1) and from the truth, % of T_max.
    harmonics, harmonics_true : ndarray (2, n_cfg, 21)
        Peak amplitude of each electrical harmonic of the measured (true) torque, mean
        over the set-points (Nm).
    """

    ripple_pct: np.ndarray
    ripple_true_pct: np.ndarray
    rms_current: np.ndarray
    f_hz: np.ndarray
    controller_error_pct: np.ndarray
    controller_error_true_pct: np.ndarray
    harmonics: np.ndarray
    harmonics_true: np.ndarray


def measure(
    stage_runs: Sequence[Sequence[Sequence]],
    *,
    K_est: np.ndarray,
    K_true: np.ndarray,
    alpha: np.ndarray,
    beta: np.ndarray,
    P: int,
    n_f: int,
    n_t: int,
) -> Measured:
    """The grids of the runs ``stage_runs[stage][configuration][speed * n_t + torque]``,
    with the back-EMF estimate ``K_est``, the true ``K_true`` and the rig's true current
    chain ``alpha``, ``beta`` for the controller's error."""
    nc, grid = len(stage_runs[0]), (n_f, n_t)
    shape = (len(stage_runs), nc, n_f, n_t)
    grids = {k: np.zeros(shape) for k in ("rip", "true", "irms", "f", "efb", "etr")}
    harm = np.zeros((len(stage_runs), nc, N_ORDERS))
    harm_t = np.zeros((len(stage_runs), nc, N_ORDERS))
    for si, runs_s in enumerate(stage_runs):
        for k, runs in enumerate(runs_s):
            efb, etr = _controller_errors(runs, K_est, K_true, alpha, beta)
            grids["rip"][si, k] = np.reshape([r.pulsating_pct for r in runs], grid)
            grids["true"][si, k] = np.reshape([r.pulsating_pct_true for r in runs], grid)
            grids["irms"][si, k] = np.reshape([r.rms_current for r in runs], grid)
            grids["f"][si, k] = np.reshape([r.f_hz_mean for r in runs], grid)
            grids["efb"][si, k] = efb.reshape(grid)
            grids["etr"][si, k] = etr.reshape(grid)
            harm[si, k] = np.mean([_harm(r.tau_meas_avg, P) for r in runs], axis=0)
            harm_t[si, k] = np.mean([_harm(r.tau_true.mean(axis=0), P) for r in runs], axis=0)
    return Measured(
        ripple_pct=grids["rip"],
        ripple_true_pct=grids["true"],
        rms_current=grids["irms"],
        f_hz=grids["f"],
        controller_error_pct=grids["efb"],
        controller_error_true_pct=grids["etr"],
        harmonics=harm,
        harmonics_true=harm_t,
    )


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
    """Peak amplitudes of electrical orders 0..20 of a revolution of torque, the 0th left
    out."""
    _, a = spectrum(x, P)
    a = a[:N_ORDERS].copy()
    a[0] = 0.0  # a dynamic sensor does not measure the average (§6.5.2)
    return a
