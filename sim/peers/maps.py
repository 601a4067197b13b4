"""A learnt compensation map, and the compensation it adds at each encoder state.

Each drive keeps its map in its own form: ODrive v0.5.x 3600 bins of torque (Nm), the
bin of the position estimate added to the torque command, no interpolation
(``controller.cpp`` l.358–371 at fw-v0.5.6); moteus 1024 int8 entries times a scale
(A of q current), interpolated linearly on the position (``bldc_servo_control.h``
l.1270–1298); ODrive's auto-anticog branch 1024 bins of q current (A), interpolated on
the encoder's count (``controller.cpp`` l.147–181 at aec527b5). :meth:`LearntMap.per_state`
gives what each adds at each of the rig's encoder states, in Nm at the motor shaft
(``K_t`` times a current map): the table the comparison's runs apply and ``--tables-out``
writes. The position a state stands for is its middle for the estimators that follow
the shaft between counts (ODrive's and moteus's PLLs), its lower edge for the raw count
(auto-anticog).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, kw_only=True, slots=True)
class Cost:
    """What a calibration took: revolutions turned (every direction counted), simulated
    seconds of the procedure, and wall time here (s)."""

    revolutions: float
    sim_s: float
    wall_s: float

    def to_dict(self) -> dict:
        return {"revolutions": self.revolutions, "sim_s": self.sim_s, "wall_s": self.wall_s}


@dataclass(frozen=True, kw_only=True, slots=True)
class LearntMap:
    """A drive's map as its firmware holds it.

    Parameters
    ----------
    values : ndarray (n_bins,)
        The map over one turn, bin ``i`` at ``i / n_bins`` turn (Nm for ``torque_bins``,
        A for the others).
    apply : str
        ``torque_bins`` (ODrive v0.5.x), ``iq_linear`` (moteus, on the position
        estimate) or ``iq_count`` (auto-anticog, on the raw count).
    kt : float
        The drive's torque constant (Nm/A) a current map goes through.
    cost : Cost
    detail : dict
        What the procedure reports beside its map (JSON-ready).
    """

    values: np.ndarray
    apply: str
    kt: float
    cost: Cost
    detail: dict = field(default_factory=dict)

    def per_state(self, n_enc: int) -> np.ndarray:
        """The compensation at each encoder state (Nm at the motor shaft), as the drive
        adds it there (module notes)."""
        v = np.asarray(self.values, dtype=float)
        nb = v.size
        s = np.arange(n_enc, dtype=float)
        if self.apply == "torque_bins":
            return v[np.floor((s + 0.5) * nb / n_enc).astype(int) % nb]
        at = (s + 0.5) if self.apply == "iq_linear" else s
        x = at * nb / n_enc
        i0 = np.floor(x).astype(int) % nb
        fr = x - np.floor(x)
        return self.kt * ((1.0 - fr) * v[i0] + fr * v[(i0 + 1) % nb])


def against_cogging(comp: np.ndarray, tau_cog: np.ndarray) -> dict:
    """A per-state compensation against the true cogging it should cancel (``-tau_cog``):
    the correlation, the RMS of their difference about its mean (Nm and % of the
    cogging's RMS), and the compensation's mean (Nm)."""
    comp = np.asarray(comp, dtype=float)
    target = -np.asarray(tau_cog, dtype=float)
    diff = comp - target
    rms_cog = float(np.sqrt(np.mean(target**2)))
    rms = float(np.sqrt(np.mean((diff - diff.mean()) ** 2)))
    corr = float(np.corrcoef(comp, target)[0, 1]) if np.std(comp) > 0 else 0.0
    return {
        "correlation": corr,
        "rms_error_nm": rms,
        "rms_error_pct": 100.0 * rms / rms_cog if rms_cog > 0 else float("nan"),
        "mean_nm": float(comp.mean()),
    }
