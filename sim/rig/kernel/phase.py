"""One phase loop's equations, compiled: ADC, PI controller, PWM delay and winding.

Each phase has its own H-bridge and its own loop (§6.4.1): the ADC reads the true
current through the phase's true sensor chain (:func:`_adc`, eqs 7.12–7.16), the PI
compares it with the reference in ADC counts (§6.4.3) in the DSP's fixed-point form
(:func:`_pi_fixed`, eqs 7.8–7.11) or in floating point (:func:`_pi_float`, eqs 7.4–7.7),
or an injected duty replaces it (:func:`_injected`, §7.2.1); the winding
(:func:`_winding`, eqs 7.1–7.3) sees the duty behind the PWM hold and the transport
delay (:func:`_delayed_duty`, :func:`_ring_slots`, eq. 7.2).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..records import DELAY_RING
from .noise import _normal

_RING_MASK = DELAY_RING - 1  # k & _RING_MASK is k modulo DELAY_RING


@njit(inline="always")
def _adc(i, G, o, noise, n_max, z):
    """ADC reading of current ``i`` through the true chain ``G i + o`` with noise ``z``,
    rounded and clipped to the converter's range (eqs 7.12–7.16, §6.4.3); a whole number
    of counts held in floating point."""
    cc = np.floor(o + G * i + noise * _normal(z) + 0.5)
    cc = 0.0 if cc < 0.0 else cc
    cc = n_max if cc > n_max else cc
    return cc


@njit(inline="always")
def _pi_fixed(e, acc_q, Kp_q, Ki_dsp, pwm_k, up_max, bias_inv):
    """The DSP's fixed-point PI on the count error ``e`` (fig. 6.5, eqs 7.8–7.11).

    The integral ``sum Ki_dsp e`` is held in Q(i_shift), the proportional path
    ``Kp_dsp e`` in Q(p_shift) is shifted up to it (``Kp_q = Kp_dsp 2^(i_shift -
    p_shift)``); the sum in current-equivalent counts is scaled to PWM compare counts
    (``pwm_k = pwm_m 2^-pwm_s``, the right shift rounding down) and limited, the
    integral held back while limited (anti-windup). Returns ``(duty, integrator,
    saturated)``.

    The DSP's integers are held in floating point: every value is a whole number under
    2^53 (:func:`~sim.rig.checks.check_pi_exact`) and the scalings are powers of two,
    so each product, sum and floor is exact and equals the integer arithmetic."""
    ki_e = Ki_dsp * e
    acc_q += ki_e
    uq = Kp_q * e + acc_q
    up = np.floor(uq * pwm_k)
    hi = up > up_max
    lo = up < -up_max
    sat = hi or lo
    up = up_max if hi else up
    up = -up_max if lo else up
    acc_q = acc_q - ki_e if sat else acc_q
    return up * bias_inv, acc_q, sat


@njit(inline="always")
def _pi_float(e, acc, w_star, Kp, Ki_ts, duty_max):
    """Floating-point PI ``Kp (e + ts/Ti sum e)`` on the error in A (``e w*``), limited
    to the duty range with the integral held back (eqs 7.4–7.7). Returns
    ``(duty, integrator, saturated)``."""
    ea = e * w_star
    acc += Ki_ts * ea
    u = Kp * ea + acc
    sat = False
    if u > duty_max:
        u = duty_max
        acc -= Ki_ts * ea
        sat = True
    elif u < -duty_max:
        u = -duty_max
        acc -= Ki_ts * ea
        sat = True
    return u, acc, sat


@njit(inline="always")
def _injected(inj, k, p, duty_max):
    """Injected duty of sample ``k`` (the last one held), limited (§7.2.1)."""
    ninj = inj.shape[0]
    dp = 0.0
    if ninj > 0:
        dp = inj[k if k < ninj else ninj - 1, p]
    if dp > duty_max:
        dp = duty_max
    elif dp < -duty_max:
        dp = -duty_max
    return dp


@njit(inline="always")
def _delayed_duty(buf, p, l, ia, ib, w1, w2):
    """Duty seen by lane ``l``'s phase ``p`` winding: the transport delay of ``D`` whole
    samples and a fraction behind the PWM hold (eq. 7.2), the step split over the two
    held duties ``D + 1`` and ``D`` samples back with weights ``w1`` and ``w2``, at ring
    slots ``ia`` and ``ib`` (:func:`_ring_slots`). The ring ``buf[p, :, l]`` must hold
    ``D + 2`` duties (:data:`~sim.rig.records.DELAY_MAX`)."""
    return w1 * buf[p, ia, l] + w2 * buf[p, ib, l]


@njit(inline="always")
def _ring_slots(g, D):
    """Slots of the delay ring in sample ``g`` (the ring's clock): this sample's duty, and
    the duties ``D + 1`` and ``D`` samples back (:func:`_delayed_duty`)."""
    return g & _RING_MASK, (g - D - 1) & _RING_MASK, (g - D) & _RING_MASK


@njit(inline="always")
def _winding(i, dd, d_dead, idz_inv, k_e, omega, a_o, bk, vinv):
    """Exact step of one phase's winding, ``nu_o di/dt = Ko (d - e/V_bus) - i``
    (eqs 7.1, 7.3), on the delayed duty ``dd`` less the dead-time error against the
    current (§6.4.2) and the back EMF ``e = k_e omega`` (eq. 2.2). Returns the new
    current, the applied duty and the back EMF."""
    sg = i * idz_inv
    if sg > 1.0:
        sg = 1.0
    elif sg < -1.0:
        sg = -1.0
    da = dd - d_dead * sg
    emf = k_e * omega  # eq. 2.2
    inew = a_o * i + bk * (da - emf * vinv)  # eqs 7.1 and 7.3
    return inew, da, emf
