"""One revolution as a Fourier series: evaluation, resampling and its largest terms.

Tables of one mechanical revolution hold their samples at ``k/n`` of a turn; the exports
evaluate them at the device's positions (:func:`sample_periodic`) and write cogging as
sine terms (:func:`fourier_terms`).
"""

from __future__ import annotations

import numpy as np


def sample_periodic(x: np.ndarray, t_turns) -> np.ndarray:
    """One revolution ``x`` (samples at ``k/n``) evaluated at ``t_turns`` by its Fourier series.

    Trigonometric interpolation: exact for a table whose harmonics lie below n/2, which
    the calibrated cogging is (its orders are multiples of the 2nd electrical, §7.5.2).
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    X = np.fft.rfft(x) / n
    k = np.arange(X.size)
    w = np.full(X.size, 2.0)
    w[0] = 1.0
    if n % 2 == 0:
        w[-1] = 1.0
    keep = np.abs(X) > 0
    c, k = (w * X)[keep], k[keep]
    t = np.atleast_1d(np.asarray(t_turns, dtype=float))
    out = np.empty(t.shape)
    flat_t, flat_o = t.ravel(), out.reshape(-1)
    for a in range(0, flat_t.size, 512):
        ph = np.exp(2j * np.pi * np.outer(np.mod(flat_t[a : a + 512], 1.0), k))
        flat_o[a : a + 512] = (ph @ c).real
    return out.reshape(np.shape(t_turns)) if np.ndim(t_turns) else out[0]


def resample_map(x: np.ndarray, n_out: int) -> np.ndarray:
    """Band-limited resampling of one revolution to ``n_out`` positions (entry i at i/n)."""
    from ...motor import resample_periodic

    return resample_periodic(np.asarray(x, dtype=float), int(n_out))


def fourier_terms(x: np.ndarray, *, n_terms: int | None = 32, rel_tol: float = 1e-4):
    """Fourier terms ``(order, amplitude, phase_deg)`` of one revolution, largest first.

    ``x(θ) = sum amplitude sin(order θ + phase)`` (mechanical orders; the mean is dropped);
    terms below ``rel_tol`` of the largest are left out, at most ``n_terms``; the phase
    lies in [0, 360).
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    X = np.fft.rfft(x) / n
    order = np.arange(X.size)
    amp = 2.0 * np.abs(X)
    if n % 2 == 0:
        amp[-1] /= 2.0
    # A sin(mθ + φ) has X_m = A exp(jφ) / 2j, so φ = angle(j X_m)
    phase = np.mod(np.rad2deg(np.angle(1j * X)), 360.0)
    keep = (order > 0) & (amp > rel_tol * max(float(amp[1:].max(initial=0.0)), 1e-300))
    idx = order[keep][np.argsort(-amp[keep], kind="stable")]
    if n_terms is not None:
        idx = idx[: int(n_terms)]
    return [(int(m), float(amp[m]), float(phase[m])) for m in idx]


def from_fourier_terms(terms, n_enc: int) -> np.ndarray:
    """Rebuild one revolution from ``(order, amplitude, phase_deg)`` terms (sine form)."""
    theta = 2.0 * np.pi * np.arange(n_enc) / n_enc
    x = np.zeros(n_enc)
    for m, a, ph in terms:
        x += a * np.sin(m * theta + np.deg2rad(ph))
    return x
