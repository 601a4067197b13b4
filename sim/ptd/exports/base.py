"""What every export format is made of: its name, its renderer, and what it renders.

A format module declares one :class:`ExportFormat` as ``EXPORT``; :mod:`sim.ptd.exports`
registers them and looks a format up by name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..compensate import Calibration
from .alignment import Alignment


@dataclass(frozen=True, kw_only=True, slots=True)
class ExportFile:
    """One rendered export: its text and what the user needs to know of it."""

    text: str
    notes: tuple[str, ...] = ()


@dataclass(frozen=True, kw_only=True, slots=True)
class ExportOptions:
    """What an export is asked for beyond the calibration.

    Parameters
    ----------
    alignment : Alignment
        The device's position zero and direction against the calibration's.
    n_terms : int
        AX8000 coefficient sets, 1–10 (the largest harmonics).
    convention : str
        AX8000 form of a set: ``sin``, ``cos``, ``neg-sin`` or ``neg-cos``.
    channel : str
        AX8000 drive channel, ``A`` (0x32CB) or ``B`` (0x36CB).
    """

    alignment: Alignment
    n_terms: int
    convention: str
    channel: str


Renderer = Callable[[Calibration, ExportOptions], ExportFile]
"""``render(cal, options) -> ExportFile``; a ValueError says what the device cannot take."""


@dataclass(frozen=True, kw_only=True, slots=True)
class ExportFormat:
    """One export format.

    Parameters
    ----------
    name : str
        The format's name (``--format`` on the command line, ``format`` in the API).
    render : Renderer
        Renders a calibration in this format.
    """

    name: str
    render: Renderer


def cogging_compensation(cal: Calibration) -> np.ndarray:
    """``-tau_cog*`` (Nm) over the calibration's encoder states."""
    return -np.asarray(cal.tau_cog, dtype=float)  # eq. 5.12: the torque that cancels tau_cog*
