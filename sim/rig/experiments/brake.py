"""The eddy-current brake's capability over the speed range (§7.3, appendix B.1)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...methods import reference_current
from ...motor import Motor
from ...thesis import SPEEDS_HZ
from ..params import Rig
from ..results import OperatingPoint
from ..run import run_many
from ._result import _defaults, _Result


@dataclass(frozen=True, kw_only=True, slots=True)
class BrakeResult(_Result):
    """Brake capability over the speed range (§7.3, appendix B.1).

    Parameters
    ----------
    speeds_hz : ndarray
    max_torque : ndarray
        Largest torque set-point the brake (full strength) and the friction hold (Nm).
    max_torque_05hz : float
        At 0.5 Hz (thesis: 5 Nm).
    c : float
        Schieber constant of the brake at full strength (Nm·s/rad), eq. B.1.
    sigma, B_z : float
        The conductivity (S/m) and flux density (T) chosen within appendix B.1's ranges.
    sim_f_hz : float
        Mean speed of a simulated run at the full-strength torque and 0.5 Hz.
    sim_strength : float
        Brake strength of that run.
    over_limit_error : str
        The error raised for a set-point 2 % above the capability at 0.5 Hz.
    """

    speeds_hz: np.ndarray
    max_torque: np.ndarray
    max_torque_05hz: float
    c: float
    sigma: float
    B_z: float
    sim_f_hz: float
    sim_strength: float
    over_limit_error: str

    _scalars = (
        "max_torque_05hz",
        "c",
        "sigma",
        "B_z",
        "sim_f_hz",
        "sim_strength",
        "over_limit_error",
    )
    _prefix = ("brake",)


def brake_capability(
    motor: Motor | None = None,
    rig: Rig | None = None,
    *,
    speeds_hz: Sequence[float] = SPEEDS_HZ,
    revs: int = 1,
    seed: int = 0,
) -> BrakeResult:
    """The largest torque the brake can hold at each speed, and a run at the limit."""
    motor, rig = _defaults(motor, rig)
    speeds = np.asarray(speeds_hz, dtype=float)
    tmax = np.array([rig.max_torque(f) for f in speeds])
    t05 = rig.max_torque(0.5)
    op = OperatingPoint(tau_ref=0.999 * t05, f_hz=0.5)
    r = run_many(
        motor, [reference_current(motor, "tdm", op.tau_ref)], [op], rig, revs=revs, seeds=seed
    )[0]
    over = OperatingPoint(tau_ref=1.02 * t05, f_hz=0.5)
    try:
        run_many(motor, [reference_current(motor, "tdm", over.tau_ref)], [over], rig, revs=1)
        msg = ""
    except ValueError as e:
        msg = str(e)
    return BrakeResult(
        speeds_hz=speeds,
        max_torque=tmax,
        max_torque_05hz=float(t05),
        c=rig.brake.c,
        sigma=rig.brake.sigma,
        B_z=rig.brake.B_z,
        sim_f_hz=r.f_hz_mean,
        sim_strength=r.strength,
        over_limit_error=msg,
    )
