"""Compensation with the decoupled parameters and the calibrated tables (§5.2.3, §6.4.3).

The reference current is split into the part that produces the reference torque and the
part that cancels the cogging estimate (eq. 5.12),

    I_ref = I_tau_ref - I_cog,    I_tau_ref • K = tau_ref,    I_cog • K = tau_cog*   (5.12–5.14)

and corrected for the current errors, ``I_ref' = (I_tau_ref - I_cog - 1 beta^T) / (1 alpha^T)``
(eq. 5.15), so that eq. 5.5 gives ``tau_meas = tau_ref`` (eqs 5.16–5.21). The DSP looks the
tables up by encoder state in ADC counts, converted off-line (§6.4.3) with the datasheet
gain and offset: 22.8 counts/A (eq. 7.16) about 2276 counts for 0 A (eq. 7.19).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..methods import park, reference_current
from ..motor import Motor

ADC_COUNTS_PER_A = 22.8
"""Datasheet current-to-ADC gain, eq. 7.16 (counts/A); its inverse is w*_p, eq. 7.18."""
ADC_OFFSET = 2276.0
"""Datasheet ADC reading for 0 A, eq. 7.19 (counts)."""
ADC_RANGE = (0, 4095)
"""The 12-bit ADC of the TMS320F2812 (§6.4.3)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class CompensatedTable:
    """One set-point's compensated reference current (eqs 5.12–5.15).

    Parameters
    ----------
    tau_ref : float
        Reference torque (Nm).
    I_ref : ndarray, shape (n_enc, 3)
        The table to command, eq. 5.15 (A).
    I_torque : ndarray, shape (n_enc, 3)
        Its torque part ``(I_tau_ref - beta) / alpha`` (A).
    I_cog : ndarray, shape (n_enc, 3)
        Its cogging part ``I_cog / alpha``, so that ``I_ref = I_torque - I_cog`` (A).
    """

    tau_ref: float
    I_ref: np.ndarray
    I_torque: np.ndarray
    I_cog: np.ndarray


def compensate(
    estimate: Motor,
    method: str,
    tau_ref: float,
    *,
    alpha=None,
    beta=None,
    star: bool = False,
    **options,
) -> CompensatedTable:
    """The reference current corrected for alpha, beta and the cogging estimate.

    Parameters
    ----------
    estimate : Motor
        The controller's estimate: back EMF ``K`` and the cogging estimate ``tau_cog*``.
    method : str
        A PRCW method that compensates cogging (``tdm``, ``fdm``, ``plm``; star with ``*``).
    tau_ref : float
        Reference torque (Nm).
    alpha, beta : 3 floats, optional
        Current-scaling (dimensionless) and offset (A) errors; 1 and 0 by default.
    """
    a = np.ones(3) if alpha is None else np.asarray(alpha, dtype=float)
    b = np.zeros(3) if beta is None else np.asarray(beta, dtype=float)
    if a.shape != (3,) or b.shape != (3,):
        raise ValueError("alpha and beta must be three values, one per phase")
    if np.any(np.abs(a) < 1e-6) or not np.all(np.isfinite(a)) or not np.all(np.isfinite(b)):
        raise ValueError(f"alpha must be finite and non-zero, got {a}")
    I_tau = reference_current(estimate, method, tau_ref, star=star, cogging=False, **options)
    I_all = reference_current(estimate, method, tau_ref, star=star, cogging=True, **options)
    I_cog = I_tau - I_all  # eq. 5.12: I_cog • K = tau_cog* (eq. 5.14)
    # per phase, the scalars a_p and b_p on whole columns (numpy is slow broadcasting
    # three values along a last axis of three): the same numbers as on (n_enc, 3)
    I_ref, I_torque, I_cog_a = np.empty_like(I_tau), np.empty_like(I_tau), np.empty_like(I_tau)
    for p in range(3):
        I_ref[:, p] = (I_tau[:, p] - I_cog[:, p] - b[p]) / a[p]  # eq. 5.15
        I_torque[:, p] = (I_tau[:, p] - b[p]) / a[p]
        I_cog_a[:, p] = I_cog[:, p] / a[p]
    return CompensatedTable(tau_ref=float(tau_ref), I_ref=I_ref, I_torque=I_torque, I_cog=I_cog_a)


def to_adc(
    I: np.ndarray, *, counts_per_A: float = ADC_COUNTS_PER_A, offset: float = ADC_OFFSET
) -> np.ndarray:
    """Current (A) to the DSP's lookup counts, ``round(o* + i / w*)`` (eqs 7.16–7.19)."""
    c = np.rint(offset + counts_per_A * np.asarray(I, dtype=float))
    lo, hi = ADC_RANGE
    if np.any(c < lo) or np.any(c > hi):
        raise ValueError(
            f"current table reaches {np.min(I):.3g}..{np.max(I):.3g} A, outside the ADC's "
            f"{lo}..{hi} counts at {counts_per_A} counts/A about {offset}"
        )
    return c.astype(np.int32)


def from_adc(
    counts: np.ndarray, *, counts_per_A: float = ADC_COUNTS_PER_A, offset: float = ADC_OFFSET
) -> np.ndarray:
    """ADC counts back to current (A), ``w* (n - o*)`` (eq. 7.17)."""
    return (np.asarray(counts, dtype=float) - offset) / counts_per_A


def torque_constant(K: np.ndarray, P: int) -> float:
    """q-axis torque constant ``3/2 mean(k_q)`` (Nm per A of q current, eq. 2.42)."""
    m = Motor(P=P, K=K)
    return float(1.5 * np.mean(park(m, m.K)[:, 1]))


@dataclass(frozen=True, kw_only=True, slots=True)
class Calibration:
    """The controller's calibrated estimates and tables (what a PTD calibration hands on).

    Parameters
    ----------
    P : int
        Pole pairs.
    K : ndarray, shape (n_enc, 3)
        Back EMF used (V·s/rad).
    alpha : ndarray, shape (3,)
        Current-scaling error per phase (eq. 5.1); for a dynamic sensor divided by
        epsilon (the current chain's own error, see :func:`build_calibration`).
    beta : ndarray, shape (3,)
        Current-offset error per phase (A, eq. 5.2); likewise.
    epsilon : float or None
        System gain used for a dynamic sensor (§5.4), else the measured one.
    tau_cog : ndarray, shape (n_enc,)
        Cogging estimate (Nm): ``tau_cog*`` of eq. 5.3, in true Nm for a dynamic sensor.
    method : str
        PRCW method of the tables (``tdm``, ...; star as ``star``).
    star : bool
    sensor : str
        ``full`` or ``dynamic``.
    tau_ref : tuple of float
        Set-points of the tables (Nm).
    I_ref : ndarray, shape (n_setpoints, n_enc, 3)
        Calibrated reference currents, eq. 5.15 (A).
    residual_rms : float
        RMS of what the cogging estimate leaves of the calibration runs' residuals (Nm,
        in ``units``).
    units : str
        ``"sensor"``: alpha, beta and the cogging referred to the torque sensor's datasheet
        scaling (eqs 5.1–5.3); ``"true"``: divided by epsilon (:func:`build_calibration`).
    counts_per_A, offset_counts : float
        ADC conversion (eqs 7.16, 7.19).
    """

    P: int
    K: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    epsilon: float | None
    tau_cog: np.ndarray
    method: str
    star: bool
    sensor: str
    tau_ref: tuple[float, ...]
    I_ref: np.ndarray
    residual_rms: float = float("nan")
    units: str = "sensor"
    counts_per_A: float = ADC_COUNTS_PER_A
    offset_counts: float = ADC_OFFSET

    @property
    def n_enc(self) -> int:
        """Encoder states per revolution."""
        return int(self.K.shape[0])

    def adc_counts(self) -> np.ndarray:
        """The tables in ADC counts (n_setpoints, n_enc, 3), the DSP's lookup form."""
        return to_adc(self.I_ref, counts_per_A=self.counts_per_A, offset=self.offset_counts)

    def estimate(self) -> Motor:
        """The controller's motor estimate (K and the cogging estimate)."""
        return Motor(P=self.P, K=self.K, tau_cog=self.tau_cog, name="calibrated")

    def torque_constant(self) -> float:
        """q-axis torque constant (Nm/A) from K, eq. 2.42."""
        return torque_constant(self.K, self.P)


def build_calibration(
    *,
    K: np.ndarray,
    P: int,
    alpha,
    beta,
    tau_cog: np.ndarray,
    method: str = "tdm",
    tau_ref: Sequence[float] = (1.0, 2.0, 3.0, 4.0, 5.0),
    star: bool = False,
    sensor: str = "full",
    epsilon: float | None = None,
    residual_rms: float = float("nan"),
    true_units: bool | None = None,
    **options,
) -> Calibration:
    """Compute the calibrated tables (eq. 5.15) for each set-point and bundle them.

    The decoupling finds alpha, beta and the cogging estimate referred to the torque
    sensor's datasheet scaling (eqs 5.1–5.3), and eq. 5.15 then makes the *measured*
    torque equal the set-point (eq. 5.21). For a dynamic sensor the system gain epsilon
    is the torque sensor's own error (§7.5.1: the procedure "calibrates the torque
    sensors"), so those tables would give 1/epsilon times the set-point in true torque.
    With ``true_units`` (default: a dynamic sensor with epsilon) alpha, beta and the
    cogging estimate are divided by epsilon first: the Calibration then holds the
    current chain's own errors (alpha ≈ 1, beta in A) and the cogging in true Nm, and its
    tables deliver the set-point as true torque — what firmware needs.
    """
    if true_units is None:
        true_units = sensor == "dynamic" and epsilon is not None
    if true_units:
        if epsilon is None or not epsilon > 0:
            raise ValueError("true_units needs a positive epsilon (the torque sensor's gain)")
        alpha = np.asarray(alpha, dtype=float) / epsilon
        beta = np.asarray(beta, dtype=float) / epsilon
        tau_cog = np.asarray(tau_cog, dtype=float) / epsilon
        residual_rms = float(residual_rms) / epsilon
    est = Motor(P=P, K=K, tau_cog=tau_cog, name="calibrated")
    tables = [
        compensate(est, method, t, alpha=alpha, beta=beta, star=star, **options).I_ref
        for t in tau_ref
    ]
    return Calibration(
        P=int(P),
        K=np.asarray(K, dtype=float),
        alpha=np.asarray(alpha, dtype=float),
        beta=np.asarray(beta, dtype=float),
        epsilon=None if epsilon is None else float(epsilon),
        tau_cog=np.asarray(tau_cog, dtype=float),
        method=str(method).rstrip("*"),
        star=bool(star or str(method).endswith("*")),
        sensor=sensor,
        tau_ref=tuple(float(t) for t in tau_ref),
        I_ref=np.stack(tables),
        residual_rms=float(residual_rms),
        units="true" if true_units else "sensor",
    )
