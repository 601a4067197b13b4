"""Current controller verification and the duty check (§7.1.3, §7.2.3; figs 7.8, 7.9)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...methods import reference_current
from ...motor import Motor
from ..params import Rig
from ..results import OperatingPoint
from ..run import run_many
from ._result import _defaults, _Result


@dataclass(frozen=True, kw_only=True, slots=True)
class TrackingResult(_Result):
    """Current controller verification (figs 7.8, 7.9) and the duty check (§7.1.3).

    Parameters
    ----------
    i_ref, i_fb : ndarray (n_e, 3)
        Reference and feedback current over one electrical revolution (A), fig. 7.8.
    error_pct : ndarray (n_e, 3)
        ``100 (i_fb - i_ref) / max|i_ref|`` (fig. 7.9).
    max_error_pct : float
        Largest error (thesis: up to about 4 %).
    true_error_rms_pct : float
        RMS of the true current's error over the run, % of the reference's peak.
    grid_tau_ref, grid_f_hz : ndarray
        Operating points of the duty check.
    grid_duty_state : ndarray
        Largest duty averaged over an encoder state (the pulse width) at each point.
    grid_duty_sample : ndarray
        Largest duty of any single PWM period at each point.
    duty_max : float
        Largest state-averaged duty over the range (thesis: not above 50 %).
    n_saturated : int
        PWM periods at the duty limit over all points (the infinite-bus assumption
        holds while this is 0).
    """

    i_ref: np.ndarray
    i_fb: np.ndarray
    error_pct: np.ndarray
    max_error_pct: float
    true_error_rms_pct: float
    grid_tau_ref: np.ndarray
    grid_f_hz: np.ndarray
    grid_duty_state: np.ndarray
    grid_duty_sample: np.ndarray
    duty_max: float
    n_saturated: int

    _scalars = (
        "max_error_pct",
        "true_error_rms_pct",
        "duty_max",
        "n_saturated",
        "grid_tau_ref",
        "grid_f_hz",
        "grid_duty_state",
        "grid_duty_sample",
    )
    _prefix = ("tracking", "duty")


def current_tracking(
    motor: Motor | None = None,
    rig: Rig | None = None,
    *,
    method: str = "tdm",
    tau_ref: float = 3.0,
    f_hz: float = 0.75,
    torques: Sequence[float] = (1.0, 3.0, 5.0),
    speeds_hz: Sequence[float] = (0.5, 1.0),
    revs: int = 1,
    seed: int = 0,
) -> TrackingResult:
    """Reference vs feedback current at one operating point, and the duty over a grid.

    Fig. 7.8 shows about ±15 A, the current of about 3 Nm; the duty check runs the
    corners and middle of the thesis's operating range (1–5 Nm, 0.5–1 Hz).
    """
    motor, rig = _defaults(motor, rig)
    ops = [OperatingPoint(tau_ref=tau_ref, f_hz=f_hz)]
    ops += [OperatingPoint(tau_ref=t, f_hz=f) for t in torques for f in speeds_hz]
    I_refs = [reference_current(motor, method, o.tau_ref) for o in ops]
    runs = run_many(motor, I_refs, ops, rig, revs=revs, seeds=seed)
    r0 = runs[0]
    n_e = motor.n_enc // motor.P
    i_ref, i_fb = r0.i_ref[0, :n_e], r0.i_fb[0, :n_e]
    peak = float(np.max(np.abs(r0.i_ref)))
    err = 100.0 * (i_fb - i_ref) / peak
    true_rms = 100.0 * float(np.sqrt(np.mean((r0.i_true - r0.i_ref) ** 2))) / peak
    grid = runs[1:]
    return TrackingResult(
        i_ref=i_ref,
        i_fb=i_fb,
        error_pct=err,
        max_error_pct=float(np.max(np.abs(100.0 * (r0.i_fb - r0.i_ref) / peak))),
        true_error_rms_pct=true_rms,
        grid_tau_ref=np.array([o.tau_ref for o in ops[1:]]),
        grid_f_hz=np.array([o.f_hz for o in ops[1:]]),
        grid_duty_state=np.array([float(np.max(np.abs(r.duty))) for r in grid]),
        grid_duty_sample=np.array([r.duty_max for r in grid]),
        duty_max=float(max(np.max(np.abs(r.duty)) for r in grid)),
        n_saturated=int(sum(r.n_saturated for r in runs)),
    )
