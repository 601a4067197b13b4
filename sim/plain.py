"""Plain Python data (lists, floats, ints, dicts) from numpy-laden results, for JSON."""

from __future__ import annotations

import math

import numpy as np


def plain(v, *, finite: bool = False):
    """Arrays to lists, numpy scalars to Python numbers, recursively through dicts, lists
    and tuples; with ``finite`` NaN and infinities become None (strict JSON)."""
    if isinstance(v, np.ndarray):
        return plain(v.tolist(), finite=finite)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        v = float(v)
    if isinstance(v, float):
        return None if finite and not math.isfinite(v) else v
    if isinstance(v, dict):
        return {str(k) if finite else k: plain(x, finite=finite) for k, x in v.items()}
    if isinstance(v, tuple | list):
        return [plain(x, finite=finite) for x in v]
    return v
