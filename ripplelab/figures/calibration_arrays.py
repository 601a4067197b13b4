"""The arrays a PTD calibration stores for its figures: the system transfer function H1
and its coherence (figs 7.17, 7.18) and the decoupled torque (figs 7.19, 7.20).

A calibration or campaign job writes them (``server.jobs.kinds``), the CLI's
``calibrate --plot`` builds them in memory, and :mod:`.calibration` draws them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

GAIN_ARRAYS = (
    "gain_order",
    "gain_H_real",
    "gain_H_imag",
    "gain_coherence",
    "gain_kept",
    "gain_powered",
)
"""The names :func:`gain_arrays` gives (figs 7.17, 7.18)."""
DECOUPLED_ARRAYS = ("tau_meas", "z", "rest", "offset")
"""The names :func:`decoupled_arrays` gives (figs 7.19, 7.20)."""
CALIBRATION_ARRAYS = GAIN_ARRAYS + DECOUPLED_ARRAYS
"""Every array of both: drawn on the Calibration page, not among a campaign's figures."""


def gain_arrays(g: Any) -> dict[str, np.ndarray]:
    """The arrays of figs 7.17, 7.18 from a ``sim.ptd.SystemGain``: H1 (eq. 5.29) and
    the coherence (eq. 5.30) at every mechanical order, which orders carried commanded
    torque and which of them gave epsilon (§5.4, §7.5.1)."""
    order = np.asarray(g.order_all, dtype=np.int32)
    H = np.asarray(g.H_all, dtype=complex)
    powered = g.powered if g.powered is not None else np.isfinite(H)
    return {
        "gain_order": order,
        "gain_H_real": np.nan_to_num(H.real).astype(np.float32),
        "gain_H_imag": np.nan_to_num(H.imag).astype(np.float32),
        "gain_coherence": np.nan_to_num(np.asarray(g.coherence_all)).astype(np.float32),
        "gain_kept": np.isin(order, np.asarray(g.order)),
        "gain_powered": np.asarray(powered, dtype=bool),
    }


def decoupled_arrays(tau_meas: np.ndarray, d: Any) -> dict[str, np.ndarray]:
    """The arrays of figs 7.19, 7.20 from a ``sim.ptd.Decoupling``: per set-point the
    measured torque, the residual ``z = tau_meas - X y - offset`` (eq. 5.11), its part
    outside the cogging orders (``rest``) and the removed average (``offset``), Nm."""
    tau = np.atleast_2d(np.asarray(tau_meas, dtype=float))
    if tau.shape != np.shape(d.z):
        raise ValueError(f"tau_meas {tau.shape} and the residual {np.shape(d.z)} differ")
    return {
        "tau_meas": tau.astype(np.float32),
        "z": np.asarray(d.z, dtype=np.float32),
        "rest": np.asarray(d.rest, dtype=np.float32),
        "offset": np.asarray(d.offset, dtype=np.float32),
    }
