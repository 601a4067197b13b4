"""How many electrical harmonics the frequency domain method keeps (§2.5.3, §7.4.2).

A table's exponential Fourier coefficients in electrical orders (eq. 2.6), the RMS error
of cutting its series after order L (fig. 7.11), §7.4.2's rule that cuts the back EMF
where that error falls below the current sensor's accuracy, and the FDM's limits L
(back EMF), N (current) and M = N + L (torque) checked against the encoder (§2.5.3).
:func:`sim.methods.fdm_current` is built on them.
"""

from __future__ import annotations

import numpy as np

from .motor import Motor


def electrical_coefficients(x: np.ndarray, P: int) -> np.ndarray:
    """Exponential Fourier coefficients in electrical orders (eq. 2.6).

    Returns ``c[n]`` for ``n = 0 .. n_enc/(2P)`` such that
    ``x ≈ sum_n c_n exp(j n theta_e)`` over the electrical harmonics (mechanical bins that
    are multiples of P; the rest, once-per-revolution content, is outside the FDM's
    model, §2.5.1).
    """
    n_enc = x.shape[0]
    X = np.fft.rfft(x, axis=0) / n_enc
    return X[::P]


def truncation_error(k: np.ndarray, P: int, L: int) -> float:
    """RMS error of cutting the back EMF's electrical series after order L, relative to
    the RMS of its electrical content (§7.4.2, fig. 7.11).

    Only electrical harmonics (mechanical orders that are multiples of P) count on both
    sides: once-per-revolution content and noise are outside the FDM's model (§2.5.1) and
    no choice of L removes them.
    """
    k = np.asarray(k, dtype=float)
    c = electrical_coefficients(k, P)
    power = np.abs(c) ** 2
    total = float(power[0] + 2.0 * np.sum(power[1:]))
    kept = float(power[0] + 2.0 * np.sum(power[1 : L + 1]))
    return float(np.sqrt(max(total - kept, 0.0) / total)) if total > 0 else 0.0


SENSOR_ACCURACY = 0.007
"""LEM LTS 25-NP accuracy over its range (0.7 %, §6.4.2): §7.4.2 cuts the back EMF where
the truncation error falls below it (0.2 % after the 9th on the test motor)."""


def harmonic_limit(
    k: np.ndarray, P: int, tol: float = SENSOR_ACCURACY, l_max: int | None = None
) -> int:
    """Smallest electrical harmonic limit L whose truncation error is at most ``tol``
    (§7.4.2's rule), capped at ``l_max`` (default: the largest L for which the FDM's
    M = 2L + 1 stays below the encoder's electrical limit)."""
    nyq = np.asarray(k).shape[0] // (2 * P)
    n_top = max(1, (nyq - 2) // 2) if l_max is None else min(int(l_max), nyq - 1)
    for L in range(1, n_top + 1):
        if truncation_error(k, P, L) <= tol:
            return L
    return n_top


def _limit(name: str, v) -> int:
    if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating):
        raise ValueError(f"{name}: FDM harmonic limit must be a positive integer, got {v!r}")
    if not np.isfinite(v) or int(v) != v or v < 1:
        raise ValueError(f"{name}: FDM harmonic limit must be a positive integer, got {v!r}")
    return int(v)


def fdm_limits(L: int | None, N: int | None, motor: Motor) -> tuple[int, int, int]:
    """Check and complete the FDM's harmonic limits (L, N, M = N + L), §2.5.3.

    Defaults: L by :func:`harmonic_limit` (§7.4.2's rule), N = L, or L + 1 when L is a
    multiple of three.
    """
    auto = L is None
    L = harmonic_limit(motor.K[:, 0], motor.P) if auto else _limit("L", L)
    N = (L + 1 if L % 3 == 0 else L) if N is None else _limit("N", N)
    if N < L:
        raise ValueError(
            f"N: the current harmonic limit ({N}) must be at least the back-EMF limit L "
            f"({L}), or eq. 2.16 is under-constrained (§2.5.3)"
        )
    if N == L and L % 3 == 0:
        raise ValueError(
            f"N: N may equal L only when L is not a multiple of three (L = N = {L}); "
            "otherwise eq. 2.16 is under-constrained (§2.5.3)"
        )
    M = N + L
    nyq = motor.n_enc // (2 * motor.P)
    if M >= nyq:
        how = " (L chosen from the back EMF's truncation error)" if auto else ""
        raise ValueError(
            f"L, N: the torque harmonic limit M = N + L = {M}{how} must stay below the "
            f"encoder's electrical limit {nyq} (n_enc / 2P)"
        )
    return L, N, M
