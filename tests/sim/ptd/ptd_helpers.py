"""Helpers shared by the PTD tests."""

import numpy as np


def weighted_alpha(I, K, alpha):
    """The system gain a dynamic sensor's H measures: torque-share-weighted alpha."""
    s = np.sum(I * K, axis=tuple(range(I.ndim - 1)))
    return float(s @ np.asarray(alpha) / s.sum())


def rel_rms(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b**2)))


def log_rows(I_revs, T_revs, labels):
    """Log rows ``(run, encoder, I, torque)`` from per-run revolutions (k, n, 3), (k, n)."""
    out = []
    for name, I, T in zip(labels, I_revs, T_revs, strict=True):
        k, n = T.shape
        out.append((name, np.tile(np.arange(n), k), I.reshape(k * n, 3), T.reshape(k * n)))
    return out
