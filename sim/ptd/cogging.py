"""The cogging orders: cogging torque has harmonics only at multiples of the 2nd
electrical order (fig. 7.16), which separates it from the rest of a residual (§7.5.2).
"""

from __future__ import annotations

import numpy as np

COGGING_STEP = 2
"""Cogging torque has only harmonics at multiples of the 2nd electrical (fig. 7.16)."""


def cogging_orders_mask(n_enc: int, P: int, step: int | None = COGGING_STEP) -> np.ndarray:
    """rfft bins of the cogging orders: mechanical multiples of ``step * P`` except 0."""
    m = np.arange(n_enc // 2 + 1)
    if step is None:
        return m > 0
    return (m > 0) & (m % (int(step) * int(P)) == 0)


def split_cogging(z: np.ndarray, P: int, step: int | None = COGGING_STEP):
    """Split residuals into the cogging orders and the rest (§7.5.2, figs 7.19–7.20).

    Cogging has only harmonics at multiples of the 2nd electrical (fig. 7.16); those are
    taken from the residual as the cogging torque and what is left is the 'rest', whose
    source is unknown. ``step=None`` keeps every order but the average as cogging.

    Returns
    -------
    cog, rest : ndarrays of z's shape (last axis is the encoder state)
    """
    z = np.asarray(z, dtype=float)
    n = z.shape[-1]
    Z = np.fft.rfft(z, axis=-1)
    keep = cogging_orders_mask(n, P, step)
    cog = np.fft.irfft(np.where(keep, Z, 0.0), n=n, axis=-1)
    return cog, z - cog
