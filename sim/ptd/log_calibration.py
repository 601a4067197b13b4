"""PTD calibration of an imported real-rig log (§5.2–5.4).

The log and back EMF come from :mod:`sim.ptd.logs`; what is not given is chosen from the
log itself: the pole pairs from the back EMF, the sensor from whether the measured torque
carries the average, the cogging model from the number of set-points, and a dynamic
sensor's system gain from the log's injected harmonics (§5.4).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..motor import resample_periodic
from ..torque import electromagnetic_torque
from .cogging import COGGING_STEP
from .compensate import Calibration, build_calibration
from .decouple import Decoupling, decouple
from .gain import SystemGain, system_gain
from .logs import RigLog, detect_pole_pairs


@dataclass(frozen=True, kw_only=True, slots=True)
class LogCalibration:
    """PTD calibration of an imported log.

    Parameters
    ----------
    calibration : Calibration
    decoupling : Decoupling
    gain : SystemGain or None
        The epsilon estimate when it came from the log's injected harmonics.
    epsilon_source : str
        ``given``, ``estimated`` or ``not needed`` (full sensor).
    notes : tuple of str
        The automatic choices made (sensor, model, resampling, pole pairs).
    """

    calibration: Calibration
    decoupling: Decoupling
    gain: SystemGain | None
    epsilon_source: str
    notes: tuple[str, ...]

    def summary(self) -> dict:
        """Plain-dict summary (JSON-ready)."""
        d = self.decoupling.summary()
        d.update(
            epsilon_source=self.epsilon_source,
            P=self.calibration.P,
            n_enc=self.calibration.n_enc,
            method=self.calibration.method,
            tau_ref=list(self.calibration.tau_ref),
            notes=list(self.notes),
            tau_cog=self.decoupling.tau_cog.tolist(),
            # alpha, beta, the cogging and the residuals above: as the decoupling finds them
            reference=SENSOR_REFERENCE,
            # what the calibration file hands on: true units for a dynamic sensor
            calibration={
                "alpha": self.calibration.alpha.tolist(),
                "beta": self.calibration.beta.tolist(),
                "cogging_rms": float(np.sqrt(np.mean(self.calibration.tau_cog**2))),
                "units": self.calibration.units,
                "reference": TRUE_REFERENCE
                if self.calibration.units == "true"
                else SENSOR_REFERENCE,
            },
        )
        return d


SENSOR_REFERENCE = "referred to the torque sensor's datasheet scaling (eqs 5.1-5.2)"
"""What the decoupling's alpha, beta (A) and cogging (Nm) are referred to."""
TRUE_REFERENCE = "true units: divided by the system gain epsilon (eq. 5.24)"
"""What a dynamic sensor's calibration file hands on (the current chain's own errors)."""


def calibrate_log(
    log: RigLog,
    K: np.ndarray,
    *,
    P: int | None = None,
    sensor: str = "auto",
    epsilon: float | None = None,
    model: str = "auto",
    method: str = "tdm",
    tau_ref: Sequence[float] | None = None,
    star: bool = False,
    cogging_step: int | None = COGGING_STEP,
) -> LogCalibration:
    """PTD calibration of an imported log (§5.2–5.4).

    ``sensor="auto"``: dynamic when every run's measured torque averages to less than 5 %
    of its commanded electromagnetic torque (or when epsilon is given), else full.
    ``model="auto"``: shared cogging with two or more distinct set-points, else the
    thesis's residual per set-point. A dynamic sensor without epsilon has it estimated
    from the log's revolutions (§5.4): the runs must inject torque harmonics.
    ``tau_ref`` (Nm) are the set-points of the calibrated tables (default: the runs'
    mean commanded torques).
    """
    notes: list[str] = []
    K, P = _log_motor(log, K, P, notes)
    em_mean = electromagnetic_torque(log.I_ref, K).mean(axis=1)  # eq. 2.2
    sensor, model = _choose_models(log, em_mean, sensor, model, epsilon, notes)
    gain = None
    source = "not needed" if sensor == "full" else "given"
    if sensor == "dynamic" and epsilon is None:
        gain = _log_gain(log, K, P)
        epsilon = gain.epsilon
        source = "estimated"
    d = decouple(
        log.I_ref,
        log.tau_meas,
        K,
        P=P,
        sensor=sensor,
        epsilon=epsilon,
        model=model,
        cogging_step=cogging_step,
    )
    if tau_ref is None:
        tau_ref = sorted({round(float(t), 2) for t in em_mean})
    cal = build_calibration(
        K=K,
        P=P,
        alpha=d.alpha,
        beta=d.beta,
        tau_cog=d.tau_cog,
        method=method,
        tau_ref=tau_ref,
        star=star,
        sensor=sensor,
        epsilon=d.epsilon,
        residual_rms=d.residual_rms,
    )
    return LogCalibration(
        calibration=cal, decoupling=d, gain=gain, epsilon_source=source, notes=tuple(notes)
    )


def _log_motor(log: RigLog, K, P: int | None, notes: list[str]) -> tuple[np.ndarray, int]:
    """The back EMF on the log's encoder states and the pole pairs, noting what was
    resampled or detected."""
    K = np.asarray(K, dtype=float)
    if K.shape[0] != log.n_enc:
        notes.append(f"back EMF resampled from {K.shape[0]} to {log.n_enc} encoder states")
        K = resample_periodic(K, log.n_enc)
    if P is None:
        P = detect_pole_pairs(K)
        notes.append(f"pole pairs {P} from the back EMF's fundamental")
    if log.n_enc % P:
        raise ValueError(f"{log.n_enc} encoder states are not divisible by {P} pole pairs")
    return K, P


def _choose_models(
    log: RigLog, em_mean: np.ndarray, sensor: str, model: str, epsilon, notes: list[str]
) -> tuple[str, str]:
    """The sensor and the cogging model, ``auto`` resolved from the log (noted)."""
    if sensor == "auto":
        if epsilon is not None:
            sensor = "dynamic"
        else:
            dyn = np.all(np.abs(log.tau_meas.mean(axis=1)) <= 0.05 * np.abs(em_mean))
            sensor = "dynamic" if dyn else "full"
        notes.append(f"sensor {sensor}")
    distinct = np.ptp(em_mean) > 0.05 * max(float(np.max(np.abs(em_mean))), 1e-12)
    if model == "auto":
        model = "shared" if distinct else "residual"
        notes.append(f"model {model}" + ("" if distinct else " (one set-point)"))
    return sensor, model


def _log_gain(log: RigLog, K: np.ndarray, P: int) -> SystemGain:
    """The system gain from the log's complete revolutions (§5.4): commanded
    electromagnetic torque (eq. 2.2) in, measured torque out."""
    A = [electromagnetic_torque(Ir, K) for Ir, _ in log.revolutions if len(Ir)]  # eq. 2.2
    B = [t for Ir, t in log.revolutions if len(Ir)]
    if sum(len(a) for a in A) < 2:
        raise ValueError(
            "dynamic sensor: epsilon is needed (§5.3) and the log has fewer than two "
            "complete revolutions to estimate it from; give epsilon"
        )
    return system_gain(np.concatenate(A), np.concatenate(B), n_enc=log.n_enc, P=P)
