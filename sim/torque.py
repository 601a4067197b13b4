"""The motor's torque from its phase currents (§2.1.2, eqs 2.2–2.3).

Each phase p makes the torque ``i_p k_p``, with ``k_p`` its normalised back EMF
(V·s/rad) at the rotor's position; their sum is the electromagnetic torque (eq. 2.2), and
the motor's torque adds the cogging torque, which needs no current (eq. 2.3). Tables are
indexed ``[..., enc, phase]``: the sums run over the last axis.

The rig's compiled kernel (:mod:`sim.rig.kernel`) writes the same sum inline, phase by
phase in the order a, b, c; ``tests/sim/rig/test_torque_pin.py`` pins it to these
functions.
"""

from __future__ import annotations

import numpy as np


def electromagnetic_torque(I, K) -> np.ndarray:
    """Electromagnetic torque ``sum_p i_p k_p`` (Nm), eq. 2.2.

    Parameters
    ----------
    I : array, shape (..., 3)
        Phase currents (A).
    K : array, shape (..., 3)
        Normalised back EMF of each phase at the same positions (V·s/rad); broadcast
        against ``I``.

    Returns
    -------
    ndarray, shape of ``I`` and ``K`` broadcast, without the phase axis
    """
    return np.sum(I * K, axis=-1)  # eq. 2.2


def motor_torque(I, K, tau_cog) -> np.ndarray:
    """Motor torque ``sum_p i_p k_p + tau_cog`` (Nm), eq. 2.3.

    Parameters
    ----------
    I, K : arrays, shape (..., 3)
        As :func:`electromagnetic_torque`.
    tau_cog : array, shape (...)
        Cogging torque at the same positions (Nm).
    """
    return electromagnetic_torque(I, K) + tau_cog  # eq. 2.3
