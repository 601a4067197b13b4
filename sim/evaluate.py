"""Torque and current metrics of a reference-current table (§2.1.2, §2.8.1, §4.2.1).

Two full scales for the pulsating torque are in use and every study names its own:

- ``"reference"``: the reference torque — chapter 4's "% of full scale" (its figures are
  drawn at 5 Nm and fig. 4.5's 1 Nm of uncancelled cogging reads as about 14 %).
- ``"t_max"``: ``T_max`` of eq. 2.45, the largest torque of the operating range (5 Nm on
  the thesis's rig), used for every experiment of chapter 7.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .harmonic_limits import fdm_limits
from .methods import describe, get_method, label, reference_current
from .motor import Motor
from .torque import electromagnetic_torque, motor_torque

T_MAX_RIG = 5.0
"""T_max of eq. 2.45 for the thesis's rig: the largest brake torque at 0.5 Hz (§7.3), Nm."""


def torque(motor: Motor, I: np.ndarray, *, cogging: bool = True) -> np.ndarray:
    """Motor torque at every encoder state (Nm): ``sum_p i_p k_p + tau_cog`` (eq. 2.3),
    or without cogging the electromagnetic torque ``sum_p i_p k_p`` (eq. 2.2)."""
    I = np.asarray(I, dtype=float)
    if I.shape != motor.K.shape:
        raise ValueError(f"I must have shape {motor.K.shape}, got {I.shape}")
    if cogging:
        return motor_torque(I, motor.K, motor.tau_cog)  # eq. 2.3
    return electromagnetic_torque(I, motor.K)  # eq. 2.2


def pulsating_rms(tau: np.ndarray) -> float:
    """RMS of the torque's variation about its mean (Nm)."""
    tau = np.asarray(tau, dtype=float)
    return float(np.sqrt(np.mean((tau - tau.mean()) ** 2)))


def pulsating_pct(tau: np.ndarray, full_scale: float) -> float:
    """Pulsating torque in % of a full scale: ``100 RMS(tau - mean) / full_scale`` (eq. 2.45)."""
    if not full_scale > 0:
        raise ValueError(f"full_scale must be positive, got {full_scale}")
    return 100.0 * pulsating_rms(tau) / float(full_scale)


def rms_current(I: np.ndarray) -> float:
    """Three-phase RMS current ``sqrt(mean_theta sum_p i_p^2)`` (A).

    Equal to ``sqrt(sum_p RMS(i_p)^2)``, the root of the sum of the phase RMS values
    squared: the copper loss of equal phase resistances goes with its square. For a
    balanced sinusoid of peak ``I`` it is ``sqrt(3/2) I`` (a phase's RMS is ``I/sqrt 2``).
    """
    I = np.asarray(I, dtype=float)
    return float(np.sqrt(np.mean(np.sum(I * I, axis=1))))


def phase_rms_current(I: np.ndarray) -> np.ndarray:
    """RMS current of each phase ``sqrt(mean_theta i_p^2)`` (A), shape (3,)."""
    I = np.asarray(I, dtype=float)
    return np.sqrt(np.mean(I * I, axis=0))


def peak_current(I: np.ndarray) -> float:
    """Peak phase current ``max_{theta, p} |i_p|`` (A)."""
    return float(np.max(np.abs(np.asarray(I, dtype=float))))


CURRENT_UNITS = {
    "rms_current": "A, three-phase RMS sqrt(sum_p RMS(i_p)^2), the copper-loss measure",
    "rms_current_a": "A, RMS of phase a",
    "rms_current_b": "A, RMS of phase b",
    "rms_current_c": "A, RMS of phase c",
    "peak_current": "A, largest |i_p| of any phase",
    "increase_over_mcm_pct": "% of MCM's three-phase RMS current",
    "increase_over_sin_pct": "% of SIN's three-phase RMS current",
}
"""What each current figure of :meth:`Waveform.metrics` is."""


def spectrum(
    x: np.ndarray, P: int = 1, *, orders: str = "electrical"
) -> tuple[np.ndarray, np.ndarray]:
    """Single-sided amplitude spectrum of one mechanical revolution of a table.

    Parameters
    ----------
    x : ndarray, shape (n_enc,) or (n_enc, k)
    P : int
        Pole pairs; with ``orders="electrical"`` only the mechanical orders that are
        multiples of P are returned, numbered in electrical orders.
    orders : {"electrical", "mechanical"}

    Returns
    -------
    order : ndarray of int
    amplitude : ndarray, same trailing shape as x (peak amplitude of each harmonic)
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    X = np.abs(np.fft.rfft(x, axis=0)) / n
    X[1:] *= 2.0
    if n % 2 == 0:
        X[-1] /= 2.0
    if orders == "mechanical":
        return np.arange(X.shape[0]), X
    if orders != "electrical":
        raise ValueError(f"orders must be 'electrical' or 'mechanical', got {orders!r}")
    sel = X[::P]
    return np.arange(sel.shape[0]), sel


def harmonics_above(I: np.ndarray, P: int, limit: int, *, phase: int = 0, up_to: int = 40):
    """Current harmonics above an electrical limit in % of the fundamental (fig. 4.7)."""
    order, amp = spectrum(np.asarray(I)[:, phase], P)
    sel = (order > limit) & (order <= up_to)
    return order[sel], 100.0 * amp[sel] / amp[1]


@dataclass(frozen=True, kw_only=True, slots=True)
class Waveform:
    """A reference-current table and what it does on a motor.

    Parameters
    ----------
    method : str
    star : bool
        Whether the star constraint ``sum_p i_p = 0`` (eq. 2.28) was asked for.
    tau_ref : float
        Reference torque (Nm).
    I_ref : ndarray, shape (n_enc, 3)
        Reference current (A).
    tau : ndarray, shape (n_enc,)
        Torque on the evaluated motor, eq. 2.3 (Nm).
    full_scale : float
        Full scale of ``pulsating_pct`` (Nm).
    full_scale_kind : str
        ``"reference"`` or ``"t_max"`` (see module docstring).
    tau_mean : float
        Average torque (Nm).
    pulsating_pct : float
        RMS pulsating torque in % of ``full_scale``.
    pulsating_rms : float
        RMS pulsating torque (Nm).
    rms_current : float
        Three-phase RMS current ``sqrt(sum_p RMS(i_p)^2)`` (A), the copper-loss measure.
    rms_current_phase : ndarray, shape (3,)
        RMS current of each phase (A).
    peak_current : float
        Peak phase current (A).
    increase_over_mcm_pct, increase_over_sin_pct : float
        Three-phase RMS current increase over MCM and over SIN for the same reference
        torque (%).
    label : str
        ``TDM*`` when the star constraint is imposed; ``SIN``, ``PLM`` (balanced by
        construction) never carry the ``*``.
    balanced : bool
        Whether the phase currents sum to zero: the star constraint imposed, or a method
        balanced by construction.
    options : dict
        The method options used (FDM: ``L``, ``N`` and ``M = N + L``, defaults resolved).
    note : str or None
        Why the motor's average torque misses the reference by more than
        :data:`MEAN_TOLERANCE`, when it does (:func:`mean_torque_note`); else None.
    """

    method: str
    star: bool
    tau_ref: float
    I_ref: np.ndarray
    tau: np.ndarray
    full_scale: float
    full_scale_kind: str
    tau_mean: float
    pulsating_pct: float
    pulsating_rms: float
    rms_current: float
    increase_over_mcm_pct: float
    increase_over_sin_pct: float
    rms_current_phase: np.ndarray
    peak_current: float
    label: str
    balanced: bool
    options: dict
    note: str | None = None

    def metrics(self) -> dict:
        """The scalar metrics as a plain dict (undefined ones, NaN, as None)."""
        d = {
            "method": self.method,
            "label": self.label,
            "description": describe(self.method, self.star),
            "star": self.star,
            "balanced": self.balanced,
            "tau_ref": self.tau_ref,
            "tau_mean": self.tau_mean,
            "pulsating_pct": self.pulsating_pct,
            "pulsating_rms": self.pulsating_rms,
            "full_scale": self.full_scale,
            "full_scale_kind": self.full_scale_kind,
            "rms_current": self.rms_current,
            "rms_current_a": float(self.rms_current_phase[0]),
            "rms_current_b": float(self.rms_current_phase[1]),
            "rms_current_c": float(self.rms_current_phase[2]),
            "peak_current": self.peak_current,
            **{k: int(v) for k, v in self.options.items()},
            "increase_over_mcm_pct": self.increase_over_mcm_pct,
            "increase_over_sin_pct": self.increase_over_sin_pct,
        }
        if self.note:
            d["note"] = self.note
        return {k: (None if isinstance(v, float) and v != v else v) for k, v in d.items()}


MEAN_TOLERANCE = 0.01
"""Relative miss of the average torque beyond which a waveform carries a note."""


def mean_torque_note(
    method: str, tau_ref: float, tau_mean: float, *, estimated: bool, balanced_motor: bool
) -> str | None:
    """A note when the average torque on the motor (eq. 2.3) misses ``tau_ref`` by more
    than :data:`MEAN_TOLERANCE` of it, naming the likely cause: the FDM takes phases b
    and c as phase a shifted by ∓120° (assumption 1 of §2.5.1), so on a motor whose
    phases differ it does not deliver the reference; a current computed on an estimate is
    evaluated on the true motor (§4.1)."""
    if tau_ref == 0 or abs(tau_mean - tau_ref) <= MEAN_TOLERANCE * abs(tau_ref):
        return None
    miss = f"the average torque is {tau_mean:.4g} Nm against the reference {tau_ref:.4g} Nm"
    if method == "fdm" and not balanced_motor:
        return (
            f"{miss}: the FDM takes phases b and c as phase a shifted by ∓120° (assumption 1 "
            "of §2.5.1), and this motor's phases differ; TDM and PLM use each phase's own "
            "back EMF"
        )
    if estimated:
        return f"{miss}: the current was computed on the estimate, not on this motor (§4.1)"
    return miss


def phases_balanced(motor, rtol: float = 1e-3) -> bool:
    """Whether phases b and c of the back EMF are phase a shifted by ∓120° electrical
    (assumption 1 of §2.5.1), to ``rtol`` of its RMS: compared harmonic by harmonic, an
    electrical order n of phase b is phase a's delayed by n·120°."""
    K = np.asarray(motor.K, dtype=float)
    P = int(motor.P)
    F = np.fft.rfft(K, axis=0)
    m = np.arange(F.shape[0])  # mechanical orders; electrical order m / P
    rot = np.exp(-2j * np.pi * (m / P) / 3.0)
    ref = np.sqrt(np.sum(np.abs(F[:, 0]) ** 2)) + 1e-300
    err_b = np.sqrt(np.sum(np.abs(F[:, 1] - F[:, 0] * rot) ** 2))
    err_c = np.sqrt(np.sum(np.abs(F[:, 2] - F[:, 0] * rot**2) ** 2))
    return bool(max(err_b, err_c) <= rtol * ref)


def _increase_pct(i: float, base: float) -> float:
    """RMS current increase over a baseline in %; NaN where the baseline draws no current
    (a zero reference torque)."""
    return 100.0 * (i / base - 1.0) if base > 0 else float("nan")


def full_scale_value(kind: str, tau_ref: float) -> float:
    """The full scale (Nm) named by ``kind`` ("reference" or "t_max")."""
    if kind == "reference":
        if not tau_ref > 0:
            raise ValueError("full scale 'reference' needs a positive reference torque")
        return abs(float(tau_ref))
    if kind == "t_max":
        return T_MAX_RIG
    raise ValueError(f"full_scale must be 'reference' or 't_max', got {kind!r}")


def waveform(
    motor: Motor,
    method: str,
    tau_ref: float,
    *,
    star: bool = False,
    cogging: bool = True,
    estimate: Motor | None = None,
    full_scale: str = "reference",
    mcm_star: bool = False,
    **options,
) -> Waveform:
    """Compute a method's current on the estimate and evaluate it on the motor.

    Parameters
    ----------
    motor : Motor
        The true motor the torque is evaluated on (eq. 2.3).
    method : str
        Registry name; a trailing ``*`` means star.
    tau_ref : float
        Reference torque (Nm).
    star, cogging : bool
        As in :func:`sim.methods.reference_current`.
    estimate : Motor, optional
        The controller's estimate (default: the motor itself, §4.1).
    full_scale : {"reference", "t_max"}
        Full scale of the pulsating torque.
    mcm_star : bool
        Whether the MCM baseline of the current increase is itself star-constrained.
    """
    est = motor if estimate is None else estimate
    if str(method).endswith("*"):
        star = True
    info = get_method(method)
    used = {}
    if info.name == "fdm":  # the limits the FDM uses, defaults resolved (§2.5.3, §7.4.2)
        L, N, M = fdm_limits(options.get("L"), options.get("N"), est)
        used = {"L": L, "N": N, "M": M}
    I = reference_current(est, info.name, tau_ref, star=star, cogging=cogging, **options)
    tau = torque(motor, I)
    fs = full_scale_value(full_scale, tau_ref)
    i_rms = rms_current(I)
    i_mcm = rms_current(reference_current(est, "mcm", tau_ref, star=mcm_star, cogging=False))
    i_sin = rms_current(reference_current(est, "sin", tau_ref, cogging=False))
    tau_mean = float(np.mean(tau))
    note = mean_torque_note(
        info.name,
        float(tau_ref),
        tau_mean,
        estimated=estimate is not None and estimate is not motor,
        balanced_motor=phases_balanced(est) if info.name == "fdm" else True,
    )
    return Waveform(
        note=note,
        method=info.name,
        star=bool(star),
        label=label(info.name, star),
        balanced=bool(star or info.always_star),
        options=used,
        rms_current_phase=phase_rms_current(I),
        peak_current=peak_current(I),
        tau_ref=float(tau_ref),
        I_ref=I,
        tau=tau,
        full_scale=fs,
        full_scale_kind=full_scale,
        tau_mean=tau_mean,
        pulsating_pct=pulsating_pct(tau, fs),
        pulsating_rms=pulsating_rms(tau),
        rms_current=i_rms,
        increase_over_mcm_pct=_increase_pct(i_rms, i_mcm),
        increase_over_sin_pct=_increase_pct(i_rms, i_sin),
    )
