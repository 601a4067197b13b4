"""The encoder and the position-based logs, compiled: what happens at an encoder edge.

The controller and the logs see the encoder state as the interface PCB delivers it
(:func:`_decode`, §6.5.2). At each change of state one row of the position-based log is
closed with the averages over the state just left (:func:`_close_state`) and the next
opened with the values at the edge (:func:`_open_row`), as the data acquisition card
logged on every change (§6.5.1).
"""

from __future__ import annotations

from numba import njit

from ..gray import from_gray, to_gray
from .noise import _next, _normal, _quantise


@njit(inline="always")
def _decode(s, gray):
    """The state the controller and the logs see: an encoder of 2^n states outputs its
    Gray code and the interface PCB's XOR chain turns it back to binary (§6.5.2); any
    other encoder outputs its state (:class:`~sim.rig.Encoder`)."""
    if gray:
        return from_gray(to_gray(s))
    return s


@njit(inline="always")
def _close_state(log, j, n_log, tsum, nsum, dsum, vsum, l, powered):
    """Averages over the encoder state lane ``l`` just left go to its log row ``j - 1``
    (§6.5.1); the lane's per-phase sums restart."""
    if j >= 1 and j <= n_log:
        row = log[j - 1]
        row["tau_true"] = tsum / nsum
        if powered:
            for p in range(3):
                row["duty"][p] = dsum[p, l] / nsum
                row["v"][p] = vsum[p, l] / nsum
    for p in range(3):
        dsum[p, l] = 0.0
        vsum[p, l] = 0.0


@njit(inline="always")
def _open_row(row, t, omega, vs, rng, prm, r, c, i, K, dK, s, fr, l, powered):
    """Log row of the encoder state lane ``l`` just entered, at its edge (§6.5.1): time, speed, the
    torque the DAQ measures through the datasheet gain (eq. 7.24), the controller's
    reference and feedback (eq. 7.18), the true currents, and in open circuit the
    measured back EMF (§7.1.1). Returns the noise stream's state."""
    row["t"] = t
    row["omega"] = omega
    rng = _next(rng)
    vm = _quantise(vs + prm["noise_V"] * _normal(rng), prm["V_lsb"])
    row["tau_meas"] = prm["u_star"] * vm  # eq. 7.24
    o_star, w_star = prm["o_star"], prm["w_star"]
    for p in range(3):
        row["i_ref"][p] = (r[p, l] - o_star) * w_star
        row["i_fb"][p] = (c[p, l] - o_star) * w_star
        row["i_true"][p] = i[p, l]
        if not powered:
            rng = _next(rng)
            ke = K[s, p] + fr * dK[s, p]
            row["v"][p] = _quantise(ke * omega + prm["v_noise"] * _normal(rng), prm["v_lsb"])
    return rng
