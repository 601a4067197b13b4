"""A synthetic PTD plant: the truth that decoupling has to recover (§5.1, fig. 5.2).

The current controller follows ``alpha_p i_ref + beta_p`` instead of ``i_ref`` (eqs
5.1–5.2, referred to the torque sensor's datasheet scaling) and the sensor sees the
motor's cogging as ``tau_cog*`` (eq. 5.3). This is the plant's truth; the controller's
estimates of the same quantities live in :class:`sim.ptd.compensate.Calibration`.
It stands in for a rig in tests and examples: it knows nothing of dynamics (the rig
simulation in ``sim.rig`` does), only of the static torque equation 5.5.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..motor import Motor
from ..torque import motor_torque


@dataclass(frozen=True, kw_only=True, slots=True)
class CurrentScaling:
    """The plant's true current-scaling and offset errors (eqs 5.1–5.2).

    Parameters
    ----------
    alpha : ndarray, shape (3,)
        ``alpha_p = w_p u / (w*_p u*)``: current gain per phase including the torque
        sensor's gain error (dimensionless).
    beta : ndarray, shape (3,)
        ``beta_p = (w_p u / u*) (o*_p - o_p)``: current offset per phase (A).
    """

    alpha: np.ndarray = field(default_factory=lambda: np.ones(3))
    beta: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        for name in ("alpha", "beta"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape == ():
                v = np.full(3, float(v))
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be three finite values, got {v!r}")
            v = v.copy()
            v.flags.writeable = False
            object.__setattr__(self, name, v)


def measured_torque(
    motor: Motor,
    scaling: CurrentScaling,
    I_ref,
    *,
    sensor: str = "full",
    noise_rms: float = 0.0,
    n_rev: int = 1,
    rng: np.random.Generator | None = None,
    revolutions: bool = False,
) -> np.ndarray:
    """Measured torque of reference tables on the plant, eq. 5.5 (or 5.22), Nm.

    Parameters
    ----------
    motor : Motor
        True back EMF and the cogging as the sensor sees it (``tau_cog*``, eq. 5.3).
    scaling : CurrentScaling
        True alpha and beta.
    I_ref : array, shape (n_runs, n_enc, 3) or (n_enc, 3)
        Reference current tables (A).
    sensor : {"full", "dynamic"}
        A dynamic sensor loses the average of each revolution (AC coupling, eq. 5.22).
    noise_rms : float
        White measurement noise per sample (Nm).
    n_rev : int
        Revolutions measured per table.
    revolutions : bool
        Return every revolution, shape (n_runs, n_rev, n_enc), instead of their mean.
    """
    I = np.asarray(I_ref, dtype=float)
    single = I.ndim == 2
    if single:
        I = I[None]
    if sensor not in ("full", "dynamic"):
        raise ValueError(f"sensor must be 'full' or 'dynamic', got {sensor!r}")
    i_actual = I * scaling.alpha + scaling.beta
    tau = motor_torque(i_actual, motor.K, motor.tau_cog)  # eq. 5.5: eq. 2.3 of the actual current
    tau = np.repeat(tau[:, None, :], int(n_rev), axis=1)
    if noise_rms > 0:
        rng = np.random.default_rng() if rng is None else rng
        tau = tau + rng.normal(0.0, float(noise_rms), tau.shape)
    if sensor == "dynamic":
        tau = tau - tau.mean(axis=-1, keepdims=True)  # eq. 5.22: no average
    out = tau if revolutions else tau.mean(axis=1)
    return out[0] if single else out
