"""A Fourier series as a list of terms: the term, reading a list of them, and its sum.

Back EMF and cogging tables (:mod:`sim.motor`) are synthesised from such lists, given as
:class:`Harmonic` objects, ``(order, amplitude[, phase_deg])`` tuples or dicts (a motor
description's JSON, :mod:`sim.spec`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, kw_only=True, slots=True)
class Harmonic:
    """One term ``amplitude * sin(order * angle + phase)`` of a Fourier series.

    Parameters
    ----------
    order : int
        Harmonic number (electrical or mechanical, as the caller states).
    amplitude : float
        Peak amplitude (V·s/rad for back EMF, Nm for cogging).
    phase_deg : float
        Phase of the term (degrees of the harmonic's own period).
    """

    order: int
    amplitude: float
    phase_deg: float = 0.0


def check_number(v, what: str) -> float:
    """``v`` as a float, refused unless a finite real number (``what`` names it)."""
    if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating):
        raise ValueError(f"{what} must be a number, got {v!r}")
    if not np.isfinite(v):
        raise ValueError(f"{what} must be finite, got {v!r}")
    return float(v)


def check_order(v, what: str) -> int:
    """``v`` as an int, refused unless a whole number >= 0 (``what`` names it)."""
    x = check_number(v, what)
    if x != int(x) or x < 0:
        raise ValueError(f"{what} must be a non-negative integer, got {v!r}")
    return int(x)


HARMONIC_KEYS = {"order", "amplitude", "phase_deg"}


def harmonic_terms(terms: Iterable[Harmonic | Sequence[float] | dict], name: str) -> list[Harmonic]:
    """A list of harmonics read and checked: each a :class:`Harmonic`, an ``(order,
    amplitude[, phase_deg])`` sequence or a dict of :data:`HARMONIC_KEYS`; ``name`` names
    the list in messages."""
    if isinstance(terms, str | bytes | dict) or not isinstance(terms, Iterable):
        raise ValueError(f"{name}: expected a list of harmonics, got {terms!r}")
    out = []
    for i, t in enumerate(terms):
        if isinstance(t, Harmonic):
            raw = (t.order, t.amplitude, t.phase_deg)
        elif isinstance(t, dict):
            unknown = set(t) - HARMONIC_KEYS
            if unknown:
                raise ValueError(
                    f"{name}[{i}]: unknown key(s) {sorted(unknown)}; use {sorted(HARMONIC_KEYS)}"
                )
            try:
                raw = (t["order"], t["amplitude"], t.get("phase_deg", 0.0))
            except KeyError as e:
                raise ValueError(f"{name}[{i}]: missing key {e.args[0]!r}") from None
        elif isinstance(t, Sequence) and not isinstance(t, str) and len(t) in (2, 3):
            raw = (t[0], t[1], t[2] if len(t) == 3 else 0.0)
        else:
            raise ValueError(f"{name}[{i}]: expected (order, amplitude[, phase_deg]), got {t!r}")
        out.append(
            Harmonic(
                order=check_order(raw[0], f"{name}[{i}].order"),
                amplitude=check_number(raw[1], f"{name}[{i}].amplitude"),
                phase_deg=check_number(raw[2], f"{name}[{i}].phase_deg"),
            )
        )
    if not out:
        raise ValueError(f"{name}: at least one harmonic is needed")
    return out


def fourier_series(angle: np.ndarray, terms: list[Harmonic]) -> np.ndarray:
    """``sum_n amplitude_n sin(order_n angle + phase_n)`` at each angle."""
    x = np.zeros_like(angle)
    for h in terms:
        x += h.amplitude * np.sin(h.order * angle + np.deg2rad(h.phase_deg))
    return x
