"""The checks the rig's parameter dataclasses run on their fields, and their ``replace``.

Every part of :mod:`sim.rig.params` validates its fields when it is built (positive,
non-negative, one value or one per phase) and offers :meth:`_Replace.replace`, a copy with
some fields changed and validated again.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np


def _positive(obj, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        if not (
            isinstance(v, int | float | np.floating | np.integer) and math.isfinite(v) and v > 0
        ):
            raise ValueError(f"{type(obj).__name__}.{name} must be a positive number, got {v!r}")


def _non_negative(obj, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        if not (
            isinstance(v, int | float | np.floating | np.integer) and math.isfinite(v) and v >= 0
        ):
            raise ValueError(
                f"{type(obj).__name__}.{name} must be a non-negative number, got {v!r}"
            )


def _triple(obj, name: str) -> None:
    v = getattr(obj, name)
    try:
        t = tuple(float(x) for x in np.broadcast_to(np.asarray(v, dtype=float), (3,)))
    except (ValueError, TypeError):
        raise ValueError(
            f"{type(obj).__name__}.{name} must be one value or one per phase (3), got {v!r}"
        ) from None
    if not all(math.isfinite(x) for x in t):
        raise ValueError(f"{type(obj).__name__}.{name} must be finite, got {v!r}")
    object.__setattr__(obj, name, t)


class _Replace:
    __slots__ = ()

    def replace(self, **changes):
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)
