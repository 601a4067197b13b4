"""The drive's motion controller, compiled: a servo drive's cascade on the rig's encoder.

In drive mode (:data:`~sim.rig.records.SERVO`) the phase loops' references come from a
drive's field-oriented control instead of a reference table: at the drive's own control
rate (every ``tick_den / tick_num`` control samples) :func:`_drive_tick`

1. runs the drive's encoder estimator, a phase-locked loop on the encoder's count
   (position and velocity estimates, as ODrive's ``Encoder::update`` does);
2. closes its position loop (P, ``SERVO_POSITION``) and velocity loop (PI, with the
   integrator leaking while the torque command is limited), adds the torque
   feed-forward and any compensation map, and limits the torque command;
3. turns the torque command into a q current (``/ kt``, the fundamental's torque
   constant) and, between ticks, :func:`_drive_refs` turns that into the three phases'
   references by sinusoidal commutation at the encoder's state (the unit q-axis currents
   of :func:`sim.methods.q_axis`, in ADC counts through the controller's estimates
   ``G*``, ``o*`` as the reference tables are, §6.4.3);
4. runs a calibration procedure (:data:`~sim.rig.records.PROC_ODRIVE`,
   :data:`~sim.rig.records.PROC_LEARN`) on its map.

The rig's own 100 kHz current loops then follow those references with their sensor
errors (§6.4.3, eqs 7.12–7.19): the drive's q current is what its sensors make of it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..records import (
    COMMUTE_TABLES,
    COMP_IQ_LINEAR,
    COMP_TORQUE_BINS,
    PROC_LEARN,
    PROC_ODRIVE,
    SERVO_POSITION,
    SERVO_VELOCITY,
)
from .lane_state import (
    _C,
    _DLN,
    _IQC,
    _IQM,
    _K,
    _NSTEPS,
    _OP,
    _PEST,
    _PSET,
    _R,
    _S,
    _SABS,
    _TACC,
    _TAU,
    _TCMD,
    _VEST,
    _VINT,
    _W,
    _X,
)
from .logs import _decode

_TWO_PI = 2.0 * math.pi


@njit(inline="always")
def _bin_of(turns, nb):
    """The map's bin at ``turns`` (a share of a turn, 0..1) and the fraction of the way
    to the next bin."""
    x = turns * nb
    i0 = np.int64(math.floor(x))
    if i0 >= nb:  # rounding at the end of a turn
        i0 = nb - 1
    return i0, x - i0


@njit(inline="always")
def _q_measured(F, l, uq, enc, w_star, o_star):
    """The q current the drive measures (A): its phase readings (ADC counts, through the
    controller's estimates ``w*``, ``o*``) projected on the unit q-axis currents of the
    encoder state (the Park transform of eq. 2.41, amplitude invariant)."""
    s = 0.0
    for p in range(3):
        s += uq[enc, p] * (F[_C + p, l] - o_star) * w_star
    return (2.0 / 3.0) * s


@njit(inline="always")
def _drive_refs(F, l, dv, o, enc, g_star, o_star, n_max):
    """The phases' references (whole ADC counts) at encoder state ``enc``, rounded and held
    inside the ADC's range: ``i_p G* + o*`` with ``i_p = iq u_p`` (sinusoidal
    commutation of the lane's q current command), or with the point's tables
    ``i_p = A_p + B_p tau + (iq - tau / kt) u_p`` (``COMMUTE_TABLES``: tables affine in
    the torque command ``tau``, a q-current compensation on top)."""
    drv, uq, tab = dv[0], dv[4], dv[5]
    d = drv[o]
    iq = F[_IQC, l]
    tables = d["commutation"] == COMMUTE_TABLES
    tau = F[_TCMD, l]
    iq_extra = iq - tau / d["kt"]
    for p in range(3):
        if tables:
            i = tab[o, enc, p] + tab[o, enc, 3 + p] * tau + iq_extra * uq[enc, p]
        else:
            i = iq * uq[enc, p]
        r = math.floor(i * g_star + o_star + 0.5)
        F[_R + p, l] = 0.0 if r < 0.0 else (n_max if r > n_max else r)


@njit
def _odrive_calibration(F, l, d, mp, st, pos, vel, t):
    """One tick of ODrive's anticogging calibration (v0.5.x ``anticogging_calibration``):
    when the position is within ``cal_pos_thr`` of the target and the speed below
    ``cal_vel_thr``, the velocity integrator's torque is the value of the bin being
    visited, and the next bin's position (``pos_set`` plus its share of a turn) becomes
    the target; the bins are visited once, forwards. Returns True once the last bin is
    sampled."""
    nb = d["n_bins"]
    k = st["bins_done"]
    if k >= nb:
        return True
    if abs(F[_PSET, l] - pos) <= d["cal_pos_thr"] and abs(vel) < d["cal_vel_thr"]:
        mp[k] = F[_VINT, l]
        k += 1
        st["bins_done"] = k
        if k >= nb:
            st["t_done"] = t
            return True
    F[_PSET, l] = d["pos_set"] + _TWO_PI * k / nb
    return False


@njit
def _drive_tick(F, l, d, mp, st, count, t, n_per_rad, iq_meas):
    """One control tick of the drive on lane ``l`` (see the module's notes): estimator,
    position and velocity loops, compensation, procedure; sets the lane's torque and q
    current commands. Returns True when the procedure has finished."""
    n_rev = np.int64(round(n_per_rad * _TWO_PI))  # encoder states per turn
    dt = d["dt"]
    # encoder estimator: a PLL on the count (ODrive's Encoder::update)
    pe = F[_PEST, l] + dt * F[_VEST, l]
    delta = np.float64(count) - math.floor(pe)
    pe += dt * d["pll_kp"] * delta
    ve = F[_VEST, l] + dt * d["pll_ki"] * delta
    if d["pll_snap"] and abs(ve) < 0.5 * dt * d["pll_ki"]:
        ve = 0.0  # the estimator's snap to zero at standstill
    F[_PEST, l] = pe
    F[_VEST, l] = ve
    pos = pe / n_per_rad
    vel = ve / n_per_rad
    F[_IQM, l] = iq_meas
    done = False
    proc = d["proc"]
    if proc == PROC_ODRIVE:
        done = _odrive_calibration(F, l, d, mp, st, pos, vel, t)
    mode = d["mode"]
    vel_des = d["vel_set"]
    if mode == SERVO_POSITION:
        if proc != PROC_ODRIVE:
            F[_PSET, l] += dt * d["vel_set"]
        vel_des += d["pos_gain"] * (F[_PSET, l] - pos)
    vlim = d["vel_limit"]
    if vel_des > vlim:
        vel_des = vlim
    elif vel_des < -vlim:
        vel_des = -vlim
    torque = d["torque_ff"]
    if d["torque_ff1"] != torque:  # a step or a ramp of the feed-forward
        ramp = d["t_ramp"]
        x = (t - d["t_step"]) / ramp if ramp > 0.0 else (1.0 if t >= d["t_step"] else 0.0)
        x = 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)
        torque += x * (d["torque_ff1"] - torque)
    comp = d["comp"]
    nb = d["n_bins"]
    if comp == COMP_TORQUE_BINS:  # the bin of the position estimate, as ODrive v0.5.x
        tp = pos / _TWO_PI
        i0, _ = _bin_of(tp - math.floor(tp), nb)
        torque += mp[i0]
    v_err = 0.0
    if mode >= SERVO_VELOCITY:
        v_err = vel_des - vel
        torque += d["vel_gain"] * v_err + F[_VINT, l]
    tlim = d["torque_limit"]
    limited = False
    if torque > tlim:
        torque, limited = tlim, True
    elif torque < -tlim:
        torque, limited = -tlim, True
    if mode < SERVO_VELOCITY:
        F[_VINT, l] = 0.0
    elif limited:
        F[_VINT, l] *= 0.99  # the firmware's leak while limited
    else:
        F[_VINT, l] += d["vel_int_gain"] * dt * v_err
    iq = torque / d["kt"]
    if comp == COMP_IQ_LINEAR or proc == PROC_LEARN:
        i0, fr = _bin_of(np.float64(count % n_rev) / n_rev, nb)  # the count in a turn
        i1 = (i0 + 1) % nb
        if proc == PROC_LEARN:  # the map follows the velocity error (auto-anticog)
            g = d["learn_gain"] * v_err * dt
            cap = d["learn_max"]
            mp[i0] = min(max(mp[i0] + g * (1.0 - fr), -cap), cap)
            mp[i1] = min(max(mp[i1] + g * fr, -cap), cap)
        iq += mp[i0] * (1.0 - fr) + mp[i1] * fr
    F[_TCMD, l] = torque
    F[_IQC, l] = iq
    st["n_ticks"] += 1
    st["n_limited"] += np.int64(limited)
    return done


@njit(inline="always")
def _drive_log(row, F, l, t, n_per_rad, x, w, tau):
    """One row of the drive's log (:data:`~sim.rig.records.DLOG`)."""
    row["t"] = t
    row["pos"] = F[_PEST, l] / n_per_rad
    row["vel"] = F[_VEST, l] / n_per_rad
    row["theta"] = x / n_per_rad
    row["omega"] = w
    row["torque_cmd"] = F[_TCMD, l]
    row["vel_int"] = F[_VINT, l]
    row["iq_cmd"] = F[_IQC, l]
    row["iq_meas"] = F[_IQM, l]
    row["tau_true"] = tau


@njit(inline="always")
def _drive_sample(F, I, active, dv, gray, ts, n_per_rad, adc):
    """The drive's part of a control sample on each running lane: a tick
    (:func:`_drive_tick`, then the references, :func:`_drive_refs`) when the lane's tick
    accumulator comes round, a log row every ``log_stride`` samples; a finished
    procedure ends its run. ``dv`` is the kernel's drive arrays, ``adc`` the controller's
    ``(w*, G*, o*, n_max)``."""
    drv, maps, dlog, dstat, uq = dv[0], dv[1], dv[2], dv[3], dv[4]
    w_star, g_star, o_star, n_max = adc
    n_dlog = dlog.shape[1]
    for l in range(active):
        o = I[_OP, l]
        d = drv[o]
        I[_TACC, l] += d["tick_num"]
        kl = I[_K, l]
        if I[_TACC, l] >= d["tick_den"]:
            I[_TACC, l] -= d["tick_den"]
            enc = _decode(I[_S, l], gray)
            iqm = _q_measured(F, l, uq, enc, w_star, o_star)
            if _drive_tick(F, l, d, maps[o], dstat[o], I[_SABS, l], kl * ts, n_per_rad, iqm):
                if I[_NSTEPS, l] > kl + 1:
                    I[_NSTEPS, l] = kl + 1  # the procedure is done: so is the run
            _drive_refs(F, l, dv, o, enc, g_star, o_star, n_max)
        if kl % d["log_stride"] == 0 and I[_DLN, l] < n_dlog:
            row = dlog[o, I[_DLN, l]]
            _drive_log(row, F, l, kl * ts, n_per_rad, F[_X, l], F[_W, l], F[_TAU, l])
            I[_DLN, l] += 1
