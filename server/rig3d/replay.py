"""Playback of a logged rig run: what the 3D rig shows at each instant.

A rig run's logs are position based (§6.5.1): one row per encoder edge, arrays shaped
``(revs, n_enc)`` (``t``, ``omega``, ``tau_meas``, ``tau_true``) or ``(revs, n_enc, 3)``
(``i_ref``, ``i_true``). :class:`Replay` turns them into a function of playback time:
the rotor angle between edges is interpolated from the edge times, so the rotor turns
with the logged position and speed; the torque and currents are those of the encoder
state the rotor is in.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

REQUIRED = ("t", "omega", "tau_meas", "i_ref", "i_true")

RunKey = int | str
"""A rig job's id, or ``"J-K"`` for run K of campaign job J."""
_KEY = re.compile(r"^(\d{1,18})(?:-(\d{1,6}))?$")


def parse_key(key: RunKey | None) -> RunKey | None:
    """A run key from text: ``"12"`` gives 12, ``"7-3"`` stays ``"7-3"``; None if neither."""
    if key is None:
        return None
    if isinstance(key, int):
        return key if key > 0 else None
    m = _KEY.match(str(key).strip())
    if m is None:
        return None
    return int(m.group(1)) if m.group(2) is None else f"{int(m.group(1))}-{int(m.group(2))}"


@dataclass(frozen=True, kw_only=True, slots=True)
class Frame:
    """The rig's state at one playback instant.

    Parameters
    ----------
    t : float
        Time into the run (s).
    theta : float
        Rotor mechanical angle (rad), continuous between encoder edges.
    enc : int
        Encoder state.
    omega : float
        Speed (rad/s).
    tau_meas : float
        Pulsating torque measured by the reaction sensor (Nm; the mean removed, as the
        dynamic sensor gives it, §6.5.2).
    i_ref, i_true : ndarray (3,)
        Reference and true phase currents (A).
    """

    t: float
    theta: float
    enc: int
    omega: float
    tau_meas: float
    i_ref: np.ndarray
    i_true: np.ndarray


class Replay:
    """A run's logs as a function of playback time.

    Parameters
    ----------
    arrays : mapping
        The rig job's arrays (``t``, ``omega``, ``tau_meas``, ``i_ref``, ``i_true``).
    label : str
        What the viewer shows for this run.
    """

    def __init__(self, arrays: Mapping[str, np.ndarray], *, label: str = "") -> None:
        missing = [k for k in REQUIRED if k not in arrays]
        if missing:
            raise ValueError(f"a rig run needs the arrays {missing}; it is not a rig run's log")
        t = np.asarray(arrays["t"], dtype=float)
        if t.ndim != 2 or t.shape[1] < 8:
            raise ValueError(f"t must have shape (revs, n_enc), got {t.shape}")
        self.revs, self.n_enc = t.shape
        self.label = label
        self._t = t.ravel() - t.ravel()[0]
        if np.any(np.diff(self._t) <= 0):
            raise ValueError("the edge times of a rig run must increase")
        # One more edge closes the last state: the mean edge spacing of the last rev.
        dt_last = (t[-1, -1] - t[-1, 0]) / (self.n_enc - 1)
        self._t_ext = np.append(self._t, self._t[-1] + dt_last)
        self.duration = float(self._t_ext[-1])
        self._omega = np.asarray(arrays["omega"], dtype=float).ravel()
        tau = np.asarray(arrays["tau_meas"], dtype=float).ravel()
        self._tau = tau - tau.mean()
        self._i_ref = np.asarray(arrays["i_ref"], dtype=float).reshape(-1, 3)
        self._i_true = np.asarray(arrays["i_true"], dtype=float).reshape(-1, 3)
        self.tau_peak = float(np.max(np.abs(self._tau))) if self._tau.size else 0.0
        self.i_peak = float(max(np.max(np.abs(self._i_ref)), np.max(np.abs(self._i_true))))

    def frame(self, t: float) -> Frame:
        """The state at time ``t`` into the run (s); playback loops over the run."""
        tt = float(t) % self.duration
        k = int(np.searchsorted(self._t_ext, tt, side="right") - 1)
        k = min(max(k, 0), self._t.size - 1)
        t0, t1 = self._t_ext[k], self._t_ext[k + 1]
        frac = (tt - t0) / (t1 - t0)
        enc = k % self.n_enc
        theta = 2 * np.pi * (enc + frac) / self.n_enc
        return Frame(
            t=tt,
            theta=float(theta),
            enc=int(enc),
            omega=float(self._omega[k]),
            tau_meas=float(self._tau[k]),
            i_ref=self._i_ref[k],
            i_true=self._i_true[k],
        )
