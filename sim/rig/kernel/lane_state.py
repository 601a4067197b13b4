"""The lanes' state and the steps each lane takes on it, compiled.

The lane loop (:mod:`.lanes`) keeps each running operating point's state in a column of
three arrays, one per type: ``F`` (float64), ``I`` (int64) and ``U`` (the noise
streams, uint64), a row per quantity. The rows are named here; the helpers below are
the per-lane steps of the loop on those rows (:func:`_read_adc`, :func:`_adc_pi_fixed`,
:func:`_hold_duty`, :func:`_phase_winding`), a lane's entry into an encoder state
(:func:`_enter_state`) and its counters at the end of a run (:func:`_finish`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .noise import _next
from .phase import _adc, _pi_fixed, _winding

# rows of the lane state: one column per lane. Float rows (_XOLD: the position before
# this sample's step):
_X, _W, _Y, _YD, _HP, _PHI, _WD, _TSUM, _XOLD, _TCOG, _TEM, _VS, _DSEEN, _EEMF, _EMECH = range(15)
_CB, _WS, _TAU, _FRIC = 15, 16, 17, 18
_I, _ACC, _D, _KV, _DSUM, _VSUM, _DD = 19, 22, 25, 28, 31, 34, 37  # three rows each
_KS, _DKS = 40, 43  # the back EMF table's row of the lane's state and its step (three each)
_COGS, _DCOGS = 46, 47  # the cogging table's entry of the lane's state and its step
_ACCQ, _C, _R = 48, 51, 54  # fixed-point integral, ADC reading, reference (whole counts)
# the drive's motion controller (drive mode, :mod:`.drive`): position and velocity
# estimates (counts, counts/s), velocity integrator (Nm), q current command and measured
# (A), torque command (Nm), position set-point (rad)
_PEST, _VEST, _VINT, _IQC, _IQM, _TCMD, _PSET = 57, 58, 59, 60, 61, 62, 63
_NF = 64
# integer rows
_OP, _K, _SABS, _S, _NSUM, _NSAT, _NLOG, _NSTEPS, _NLOGR, _SLOG0 = range(10)
_EV = 10  # the lane has per-lane work this sample
_TACC, _DLN = 11, 12  # the drive's tick accumulator, its log rows written
_NI = 13
# noise stream rows: the log's, then one per phase's ADC
_RNG, _RNGS = 0, 1
_NU = 4


@njit(inline="always")
def _enter_state(F, l, s, K, dK, cog, dcog):
    """Lane ``l`` enters encoder state ``s``: its rows of the back EMF and cogging tables
    and their steps to the next state, which the interpolation within the state uses."""
    for p in range(3):
        F[_KS + p, l] = K[s, p]
        F[_DKS + p, l] = dK[s, p]
    F[_COGS, l] = cog[s]
    F[_DCOGS, l] = dcog[s]


@njit(inline="always")
def _read_adc(F, U, p, l, G, o, noise, n_max):
    """Lane ``l``'s phase ``p`` ADC reading (:func:`_adc`) on the next value of its noise
    stream, kept as the controller's feedback; returns it."""
    z = _next(U[_RNGS + p, l])
    U[_RNGS + p, l] = z
    cc = _adc(F[_I + p, l], G, o, noise, n_max, z)
    F[_C + p, l] = cc
    return cc


@njit(inline="always")
def _adc_pi_fixed(F, U, p, l, Gp, Op, noise_adc, n_max, pic, seen):
    """Lane ``l``'s phase ``p`` in the fixed-point closed loop: ADC reading
    (:func:`_read_adc`), PI (:func:`_pi_fixed`, ``pic`` its constants) and duty held;
    returns 1 if the duty was limited (else 0) and the largest duty magnitude of ``seen``
    and this one."""
    Kp_q, Ki_dsp, pwm_k, up_max, bias_inv = pic
    cc = _read_adc(F, U, p, l, Gp, Op, noise_adc, n_max)
    dp, aq, sat = _pi_fixed(
        F[_R + p, l] - cc, F[_ACCQ + p, l], Kp_q, Ki_dsp, pwm_k, up_max, bias_inv
    )
    F[_ACCQ + p, l] = aq
    F[_D + p, l] = dp
    ad = abs(dp)
    return np.int64(sat), ad if ad > seen else seen


@njit(inline="always")
def _phase_winding(F, p, l, wc, eemf, tem):
    """Lane ``l``'s phase ``p`` winding (:func:`_winding`) on its delayed duty, with ``wc``
    the winding's constants; returns the sums over the phases so far of the back EMF's
    energy (J) and of the electromagnetic torque (Nm, eq. 2.2) with this phase's added."""
    d_dead, idz_inv, a_o, bk, vinv, ts, vbus = wc
    d = F[_D + p, l]
    dd = F[_DD + p, l]
    ip = F[_I + p, l]
    kvp = F[_KV + p, l]
    inew, da, emf = _winding(ip, dd, d_dead, idz_inv, kvp, F[_W, l], a_o, bk, vinv)
    imid = 0.5 * (ip + inew)
    eemf += emf * imid * ts
    tem += kvp * imid  # eq. 2.2
    F[_I + p, l] = inew
    F[_DSUM + p, l] += d
    F[_VSUM + p, l] += da * vbus
    return eemf, tem


@njit(inline="always")
def _hold_duty(F, p, l, dp):
    """Lane ``l``'s phase ``p`` duty command for this sample, and the largest seen."""
    F[_D + p, l] = dp
    ad = abs(dp)
    ds = F[_DSEEN, l]
    F[_DSEEN, l] = ad if ad > ds else ds


@njit(inline="always")
def _finish(st, k, nlogged, duty_seen, nsat, e_emf, e_mech, done, n_log):
    """The counters of a finished run (:data:`~sim.rig.records.STATS`)."""
    st["n_samples"] = k
    st["n_logged"] = nlogged
    st["duty_max"] = duty_seen
    st["n_saturated"] = nsat
    st["e_emf"] = e_emf
    st["e_mech"] = e_mech
    st["done"] = done or n_log == 0
