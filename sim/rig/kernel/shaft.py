"""The shaft and the housing, compiled: one step of the rig's mechanics per control sample.

The shaft turns under the motor's torque on its bearings and the eddy-current brake
(§6.3.1, eq. B.1), or behind the external drive's belt (§7.1.1), or stays locked
(§7.2): :func:`_shaft`. The housing rests on its piezos and feels the reaction torque
(eq. 3.3): :func:`_housing`, the exactly discretised first mode of appendix B.2 and the
piezos' DC loss (§6.5.2).
"""

from __future__ import annotations

from numba import njit

from ..records import MECH_DRIVE, MECH_FREE


@njit(inline="always")
def _friction(omega, T_c, b):
    """Bearing friction (Nm): Coulomb plus viscous, opposing the motion (§6.3.1)."""
    return (T_c if omega > 0.0 else -T_c if omega < 0.0 else 0.0) + b * omega


@njit(inline="always")
def _shaft(mech, tau, omega, omega_d, phi, ts, J_inv, T_c, b, c_brake, drive):
    """One semi-implicit Euler step of the shaft under the motor's torque ``tau``
    (electromagnetic plus cogging, eq. 2.3): on the bearings and the eddy-current brake
    (§6.3.1, eq. B.1), or turned by the external drive through its belt (§7.1.1), or
    locked. ``drive`` is ``(J_d_inv, B_d, K_belt, C_belt, omega_set)``. Returns speed,
    drive speed, belt stretch and the friction torque."""
    if mech == MECH_FREE:
        fric = _friction(omega, T_c, b)
        omega += ts * J_inv * (tau - fric - c_brake * omega)  # eq. B.1 brake
    elif mech == MECH_DRIVE:
        J_d_inv, B_d, K_belt, C_belt, omega_set = drive
        fric = _friction(omega, T_c, b)
        tb = K_belt * phi + C_belt * (omega_d - omega)
        omega += ts * J_inv * (tau + tb - fric)
        omega_d += ts * J_d_inv * (B_d * (omega_set - omega_d) - tb)
        phi += ts * (omega_d - omega)
    else:
        fric = 0.0
    return omega, omega_d, phi, fric


@njit(inline="always")
def _housing(th, y, y_dot, hp, res, a_hp, gain_V):
    """The housing on its piezos under the reaction torque ``th`` (eq. 3.3): the exactly
    discretised first mode (appendix B.2), the piezos' DC loss (first-order high-pass)
    and the sensors' gain (§6.5.2). ``res`` is the mode's transition matrix and input
    column, ``(Phi00, Phi01, Phi10, Phi11, Gamma0, Gamma1)``. Returns the new state and
    the sensor voltage."""
    r00, r01, r10, r11, g0, g1 = res
    y_new = r00 * y + r01 * y_dot + g0 * th
    y_dot = r10 * y + r11 * y_dot + g1 * th
    y = y_new
    hp += a_hp * (y - hp)
    return y, y_dot, hp, (y - hp) * gain_V
