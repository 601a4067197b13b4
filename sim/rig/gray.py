"""Gray code of the absolute encoder and the interface PCB's conversion (§6.4.2, §6.5.2).

The encoder outputs the reflected binary (Gray) code of its state, in which one bit
changes per state; its least significant bit changes only every second state, so the
interface PCB converted the code to binary with a chain of XOR gates before the data
acquisition card logged on every change (§6.5.2). The same functions run inside the
compiled rig kernel.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def to_gray(b):
    """Gray code of a binary state: ``g = b XOR (b >> 1)``."""
    return b ^ (b >> 1)


@njit(cache=True)
def from_gray(g):
    """Binary state of a Gray code by the XOR chain ``b_i = g_i XOR b_{i+1}`` (§6.5.2).

    Written as the prefix XOR of the shifted code, valid for codes up to 32 bits.
    """
    b = g
    b ^= b >> 1
    b ^= b >> 2
    b ^= b >> 4
    b ^= b >> 8
    b ^= b >> 16
    return b


def gray_table(bits: int = 12) -> np.ndarray:
    """Gray code of every state ``0 .. 2**bits - 1`` (int64)."""
    s = np.arange(2**bits, dtype=np.int64)
    return s ^ (s >> 1)


def gray_decode(g: np.ndarray) -> np.ndarray:
    """Vectorised :func:`from_gray` for numpy integer arrays."""
    b = np.asarray(g, dtype=np.int64).copy()
    for sh in (1, 2, 4, 8, 16):
        b ^= b >> sh
    return b
