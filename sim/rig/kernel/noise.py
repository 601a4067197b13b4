"""The rig's noise sources and converter rounding, compiled: seeded xorshift64 streams.

Every noise source of a run (each phase's ADC, the logged torque and phase voltages) is
its own xorshift64 stream started from the run's seed by splitmix64 (:func:`_seed`), so
a run's numbers depend on its seed alone, not on its lane or its neighbours.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_IH_SCALE = 1.0 / 37837.22824601  # 1 / std of the sum of four 16-bit uniforms


@njit(cache=True)
def _seed(seed):
    """splitmix64 of the seed: the start of one xorshift64 stream (never 0)."""
    z = np.uint64(seed) + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    if z == np.uint64(0):
        z = np.uint64(1)
    return z


@njit(inline="always")
def _next(s):
    """One xorshift64 step."""
    s ^= s >> np.uint64(12)
    s ^= s << np.uint64(25)
    s ^= s >> np.uint64(27)
    return s


@njit(inline="always")
def _normal(s):
    """Unit-variance noise from one xorshift64* output: Irwin–Hall sum of four uniforms."""
    r = s * np.uint64(2685821657736338717)
    m = np.uint64(0xFFFF)
    t = (r & m) + ((r >> np.uint64(16)) & m) + ((r >> np.uint64(32)) & m) + (r >> np.uint64(48))
    return (np.float64(t) - 131070.0) * _IH_SCALE


@njit(cache=True)
def _quantise(v, lsb):
    """Round to the resolution ``lsb`` of a converter (none when ``lsb`` is 0)."""
    if lsb > 0.0:
        return np.floor(v / lsb + 0.5) * lsb
    return v
