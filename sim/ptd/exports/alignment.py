"""Alignment of an export to the device (docs/exports.md).

``offset_deg`` is the device's position (degrees, mechanical) with the rotor at the
calibration's encoder state 0, ``reverse`` says the device's position runs against the
calibration's. A device's positive torque acts along its positive position, so a reversed
device gets the torque (and q-current) tables mirrored *and* negated; per-phase current
tables are mirrored, and their set-points become ``-tau_ref`` (the torque they make along
the device's direction).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..compensate import Calibration
from .fourier import sample_periodic

MAX_OFFSET_DEG = 1e6
"""Largest ``|--encoder-offset|`` taken (degrees); the API's query bound is the same."""


@dataclass(frozen=True, kw_only=True, slots=True)
class Alignment:
    """Where the device's position zero is and which way it runs.

    Parameters
    ----------
    offset_deg : float
        The device's position (degrees, mechanical, in its own direction) with the rotor
        at the calibration's encoder state 0.
    reverse : bool
        The device's position increases where the calibration's decreases.
    """

    offset_deg: float = 0.0
    reverse: bool = False

    def __post_init__(self) -> None:
        if not math.isfinite(self.offset_deg):
            raise ValueError(f"encoder offset must be a finite angle, got {self.offset_deg!r}")
        if abs(self.offset_deg) > MAX_OFFSET_DEG:
            raise ValueError(
                f"encoder offset must lie within ±{MAX_OFFSET_DEG:g}° (the device's position "
                f"mod 360° is what counts), got {self.offset_deg:g}°"
            )

    @property
    def offset_turns(self) -> float:
        """The offset in turns, reduced to [0, 1) (``math.fmod`` is exact)."""
        return math.fmod(math.fmod(self.offset_deg, 360.0) + 360.0, 360.0) / 360.0

    @property
    def sign(self) -> float:
        """-1 for a reversed device: its positive torque acts along the calibration's -θ."""
        return -1.0 if self.reverse else 1.0

    def to_calibration(self, phi_turns) -> np.ndarray:
        """Calibration angle θ (turns) at device position φ (turns)."""
        phi = np.asarray(phi_turns, dtype=float)
        off = self.offset_turns
        return off - phi if self.reverse else phi - off

    def to_device(self, theta_turns) -> np.ndarray:
        """Device position φ (turns) at calibration angle θ (turns)."""
        theta = np.asarray(theta_turns, dtype=float)
        off = self.offset_turns
        return off - theta if self.reverse else off + theta


NO_ALIGNMENT = Alignment()


def device_table(x: np.ndarray, phi_turns, alignment: Alignment = NO_ALIGNMENT) -> np.ndarray:
    """A torque-like table (signed along θ) as the device must apply it at its positions."""
    return alignment.sign * sample_periodic(x, alignment.to_calibration(phi_turns))


def aligned_currents(
    cal: Calibration, alignment: Alignment = NO_ALIGNMENT
) -> tuple[tuple[float, ...], np.ndarray]:
    """The eq. 5.15 tables re-indexed by the device's encoder state, and their set-points.

    The device's state s is at ``s/n_enc`` of its turn; the offset must be a whole number
    of states (the DSP indexes the table, §6.4.3). Currents are positional, so a reversed
    device gets the rows mirrored, not negated; but the torque they make acts along the
    calibration's θ, which is the reversed device's -φ: a table calibrated for ``tau_ref``
    gives ``-tau_ref`` along the device's own direction. The set-points are returned in
    the device's sense, ascending (a reversed export lists ``-tau_ref`` from the largest
    calibrated set-point down).

    Returns
    -------
    tau_ref : tuple of float
        Set-points (Nm, along the device's positive direction), shape (n_sp,).
    I : ndarray, shape (n_sp, n_enc, 3)
        Reference currents (A) by set-point and device encoder state.
    """
    n = cal.n_enc
    states = alignment.offset_turns * n
    k = int(round(states))
    if abs(states - k) > 1e-6:
        step = 360.0 / n
        raise ValueError(
            f"encoder offset {alignment.offset_deg:g}° is not a whole number of the table's "
            f"{n} encoder states ({step:.6g}° each); nearest: "
            f"{alignment.offset_deg + (k - states) * step:.9g}°"
        )
    s = np.arange(n)
    e = np.mod(k - s, n) if alignment.reverse else np.mod(s - k, n)
    I = cal.I_ref[:, e, :]
    tau = [float(t) for t in cal.tau_ref]
    if alignment.reverse:
        order = np.argsort([-t for t in tau], kind="stable")
        return tuple(-tau[i] + 0.0 for i in order), I[order]
    return tuple(tau), I


def alignment_note(alignment: Alignment) -> str:
    """The alignment as an export's note says it: offset and direction."""
    return f"encoder offset {alignment.offset_deg:g}° mech" + (
        ", reversed" if alignment.reverse else ""
    )


def reversed_currents_note(cal: Calibration, alignment: Alignment) -> tuple[str, ...]:
    """The note of current tables exported to a reversed device (none otherwise)."""
    if not alignment.reverse:
        return ()
    return (
        f"reversed device: the tables calibrated for {_nm_list(cal.tau_ref)} Nm along "
        f"θ give {_nm_list(-t for t in cal.tau_ref)} Nm along the device's direction "
        "and are labelled so, in ascending order",
    )


def _nm_list(taus) -> str:
    return ", ".join(f"{t:g}" for t in taus)
