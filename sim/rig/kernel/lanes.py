"""The lane loop, compiled: up to :data:`LANES` operating points side by side on one core.

:func:`simulate_batch` runs a batch's points on one core, :func:`simulate_batch_parallel`
one list of points per core; both go through :func:`_run_lanes`, which steps every
running point (a lane) through the stages of one control sample (the phase loops of
:mod:`.phase`, the mechanics of :mod:`.shaft`) and writes its logs at its encoder edges
(:mod:`.logs`). The overview is in :mod:`sim.rig.kernel`.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..records import DELAY_RING, LOOP_CLOSED, LOOP_OFF, PROGRESS_STRIDE, SERVO_OFF
from .lane_state import (
    _ACC,
    _ACCQ,
    _C,
    _CB,
    _COGS,
    _D,
    _DCOGS,
    _DD,
    _DKS,
    _DSEEN,
    _DSUM,
    _EEMF,
    _EMECH,
    _EV,
    _FRIC,
    _HP,
    _I,
    _K,
    _KS,
    _KV,
    _NF,
    _NI,
    _NLOG,
    _NLOGR,
    _NSAT,
    _NSTEPS,
    _NSUM,
    _NU,
    _OP,
    _PEST,
    _PHI,
    _PSET,
    _R,
    _RNG,
    _RNGS,
    _S,
    _SABS,
    _SLOG0,
    _TACC,
    _TAU,
    _TCOG,
    _TEM,
    _TSUM,
    _VS,
    _VSUM,
    _W,
    _WD,
    _WS,
    _X,
    _XOLD,
    _Y,
    _YD,
    _adc_pi_fixed,
    _enter_state,
    _finish,
    _hold_duty,
    _phase_winding,
    _read_adc,
)
from .logs import _close_state, _decode, _open_row
from .noise import _seed
from .phase import _delayed_duty, _injected, _pi_float, _ring_slots
from .servo import _drive_refs, _drive_sample
from .shaft import _housing, _shaft

_PROGRESS_MASK = PROGRESS_STRIDE - 1


# ---- operating points in lanes ----------------------------------------------------------
#
# One operating point's sample is a chain of dependent steps (winding -> torque -> shaft
# -> position -> back EMF). The kernel runs up to ``n_lanes`` operating points side by
# side, each stage of the step as a loop over the lanes: the lanes are independent, so the
# compiler turns the stage loops into vector instructions (4 lanes at a time) and the
# core overlaps the lanes' chains. Each lane computes exactly what a run alone computes
# (the same operations in the same order), so a point's results do not depend on its lane
# or its neighbours. A lane whose run ends takes the next operating point; when none is
# left, the last lane moves into its place.
#
# What makes the loops fast:
# - the stage loops run over whole vectors of lanes (``nv``, a multiple of 4): a lane past
#   the running ones holds a finished run's state, which it advances to no effect, so no
#   lane is left to a scalar remainder loop;
# - the three phases' ADC and PI share one loop, and so do the three windings: three
#   independent chains in each vector iteration;
# - the fixed-point PI's integers are held in float64 (exact, see _pi_fixed): float
#   multiplies instead of 64-bit integer ones (vpmullq, 15 cycles' latency on Skylake,
#   absent from AVX2);
# - the per-lane scalar work (trace, encoder edge, logs, end of run) runs only in the
#   samples where some lane has any: a vector loop advances the positions and counts them.
# A loop that holds the whole step for the three phases is not vectorised by LLVM (too
# many runtime alias checks), nor one with the phases as an inner loop.

LANES = 16
"""Lanes of one compiled call: operating points one core runs side by side."""
_VEC = 4
"""Lanes per vector instruction (256-bit vectors of float64): the stage loops run over
whole vectors."""


@njit(cache=True, nogil=True)
def _run_lanes(prm, init, refs, K, dK, cog, dcog, inj, logs, traces, stats, dv, order, n_lanes):
    """Run the operating points ``order`` (row indices of ``prm``, ``init``, ``refs``,
    ``logs``, ``traces``, ``stats``) in up to ``n_lanes`` (at most :data:`LANES`) lanes;
    see the notes above.

    The points share every :data:`~sim.rig.records.PARAMS` field but the brake's
    ``c_brake`` and the drive's ``omega_set`` (:func:`~sim.rig.startup.simulate` groups
    them so); the other fields are read from the first point. ``dv`` is the drive's
    ``(drv, maps, dlog, dstat, uq, tab)``: its :data:`~sim.rig.records.SERVO` record,
    map, log and counters per point, the unit q-axis currents and the commutation
    tables; in drive mode (the first point's ``drv["mode"]`` is not ``SERVO_OFF``,
    :mod:`.servo`) the references come from the drive's motion controller instead of
    ``refs``.
    """
    drv = dv[0]
    n_ops = order.shape[0]
    L = min(n_lanes, n_ops, LANES)
    if L <= 0:
        return
    prm0 = prm[order[0]]
    n = K.shape[0]
    ts = prm0["ts"]
    a_o = prm0["a_o"]
    bk = (1.0 - a_o) * prm0["Ko"]
    D = prm0["D"]
    w1 = prm0["w1"]
    w2 = 1.0 - w1
    kcog = prm0["kappa_cog"]
    vbus = prm0["V_bus"]
    vinv = 1.0 / vbus
    d_dead = prm0["d_dead"]
    idz_inv = 1.0 / prm0["i_dz"]
    dmax = prm0["duty_max"]
    fixed = prm0["fixed_point"]
    Kp, Ki_ts = prm0["Kp"], prm0["Ki_ts"]
    # the fixed-point PI's constants (its integers held exactly in floating point)
    Kp_q = np.float64(prm0["Kp_dsp"]) * 2.0 ** np.float64(prm0["q_shift"])
    Ki_dsp = np.float64(prm0["Ki_dsp"])
    pwm_k = np.float64(prm0["pwm_m"]) * 2.0 ** -np.float64(prm0["pwm_s"])
    bias_inv = 1.0 / prm0["pwm_bias"]
    up_max = np.floor(dmax * prm0["pwm_bias"])
    w_star, o_star = prm0["w_star"], prm0["o_star"]
    n_max = np.float64(prm0["n_max"])
    noise_adc = prm0["noise_adc"]
    G = prm0["G"].copy()
    O = prm0["o"].copy()
    Phi, Gamma = prm0["Phi"], prm0["Gamma"]
    res = (Phi[0, 0], Phi[0, 1], Phi[1, 0], Phi[1, 1], Gamma[0], Gamma[1])
    J_inv, T_c, b = prm0["J_inv"], prm0["T_c"], prm0["b"]
    J_d_inv, B_d, K_belt, C_belt = prm0["J_d_inv"], prm0["B_d"], prm0["K_belt"], prm0["C_belt"]
    a_hp, gain_V, u_star = prm0["a_hp"], prm0["gain_V"], prm0["u_star"]
    n_per_rad = prm0["n_per_rad"]
    gray = prm0["gray"]
    loop = prm0["loop"]
    mech = prm0["mech"]
    powered = loop != LOOP_OFF
    servo = drv[order[0]]["mode"] != SERVO_OFF  # drive mode
    g_star = 1.0 / w_star
    ntr = traces.shape[1]
    G0, G1, G2 = G[0], G[1], G[2]
    O0, O1, O2 = O[0], O[1], O[2]
    wc = (d_dead, idz_inv, a_o, bk, vinv, ts, vbus)

    F = np.zeros((_NF, LANES))
    I = np.zeros((_NI, LANES), np.int64)
    U = np.ones((_NU, LANES), np.uint64)
    buf = np.zeros((3, DELAY_RING, LANES))
    # views of the three-phase rows for the per-edge helpers
    i_v = F[_I : _I + 3]
    dsum_v = F[_DSUM : _DSUM + 3]
    vsum_v = F[_VSUM : _VSUM + 3]
    c_v = F[_C : _C + 3]
    r_v = F[_R : _R + 3]

    nxt = 0  # next point of ``order`` to start
    active = 0  # lanes 0 .. active - 1 are running
    g = np.int64(0)  # the delay ring's clock: samples since the call began
    while True:
        # start points in the free lanes (a point with no samples finishes at once)
        while active < L and nxt < n_ops:
            o = order[nxt]
            nxt += 1
            ini = init[o]
            if ini["n_steps"] <= 0:
                _finish(stats[o], 0, 0, 0.0, 0, 0.0, 0.0, False, ini["n_log"])
                continue
            l = active
            active += 1
            for q in range(_NF):
                F[q, l] = 0.0
            for q in range(_NI):
                I[q, l] = 0
            I[_OP, l] = o
            F[_CB, l] = prm[o]["c_brake"]
            F[_WS, l] = prm[o]["omega_set"]
            I[_NSTEPS, l] = ini["n_steps"]
            I[_NLOGR, l] = ini["n_log"]
            I[_SLOG0, l] = ini["s_log0"]
            for p in range(3):
                F[_I + p, l] = ini["i"][p]
                F[_ACC + p, l] = ini["acc"][p]
                F[_ACCQ + p, l] = np.float64(ini["acc_q"][p])
                F[_D + p, l] = ini["d"][p]
                for q in range(DELAY_RING):
                    buf[p, q, l] = ini["d"][p]
                F[_C + p, l] = np.floor(O[p] + G[p] * F[_I + p, l] + 0.5)
            F[_X, l] = ini["x"]
            F[_W, l] = ini["omega"]
            F[_Y, l] = ini["y"]
            F[_YD, l] = ini["y_dot"]
            F[_HP, l] = ini["hp"]
            F[_PHI, l] = ini["phi"]
            F[_WD, l] = ini["omega_d"]
            sa = np.int64(np.floor(F[_X, l]))
            I[_SABS, l] = sa
            sl = sa % n  # floor(theta N / 2 pi) mod N
            I[_S, l] = sl
            _enter_state(F, l, sl, K, dK, cog, dcog)
            enc = _decode(sl, gray)
            if servo:  # the drive's estimator starts at the count, its tick at once
                F[_PEST, l] = np.float64(sa)
                F[_PSET, l] = drv[o]["pos_set"]
                I[_TACC, l] = drv[o]["tick_den"] - drv[o]["tick_num"]
                _drive_refs(F, l, dv, o, enc, g_star, o_star, n_max)
            else:
                for p in range(3):
                    F[_R + p, l] = np.float64(refs[o, enc, p])
            seed = ini["seed"]
            U[_RNG, l] = _seed(seed)
            for p in range(3):
                U[_RNGS + p, l] = _seed(seed * 4 + 1 + p)  # one ADC noise stream per phase
        if active == 0:
            break
        # the stage loops run over whole vectors of lanes: the lanes past ``active`` hold
        # a finished run's state (or none), which they advance to no effect
        nv = active if active == 1 else min((active + _VEC - 1) // _VEC * _VEC, LANES)

        # back EMF and cogging within the state (linear interpolation)
        for l in range(nv):
            fl = F[_X, l] - np.floor(F[_X, l])
            F[_TCOG, l] = F[_COGS, l] + fl * F[_DCOGS, l]
            F[_TEM, l] = 0.0
            for p in range(3):
                F[_KV + p, l] = F[_KS + p, l] + fl * F[_DKS + p, l]
        if servo:  # the drive's motion controller at its own rate (.servo)
            _drive_sample(F, I, active, dv, gray, ts, n_per_rad, (w_star, g_star, o_star, n_max))
        if powered:
            # the three phase loops: ADC (eqs 7.12-7.16) and controller (§6.4.3)
            if loop == LOOP_CLOSED and fixed:
                pic = (Kp_q, Ki_dsp, pwm_k, up_max, bias_inv)
                for l in range(nv):  # the largest duty kept in a register over the phases
                    n0, s0 = _adc_pi_fixed(F, U, 0, l, G0, O0, noise_adc, n_max, pic, F[_DSEEN, l])
                    n1, s1 = _adc_pi_fixed(F, U, 1, l, G1, O1, noise_adc, n_max, pic, s0)
                    n2, s2 = _adc_pi_fixed(F, U, 2, l, G2, O2, noise_adc, n_max, pic, s1)
                    F[_DSEEN, l] = s2
                    I[_NSAT, l] += n0 + n1 + n2
            elif loop == LOOP_CLOSED:
                for p in range(3):
                    Gp, Op = G[p], O[p]
                    for l in range(nv):
                        cc = _read_adc(F, U, p, l, Gp, Op, noise_adc, n_max)
                        dp, a, sat = _pi_float(
                            F[_R + p, l] - cc, F[_ACC + p, l], w_star, Kp, Ki_ts, dmax
                        )
                        F[_ACC + p, l] = a
                        I[_NSAT, l] += np.int64(sat)
                        _hold_duty(F, p, l, dp)
            else:
                for p in range(3):
                    Gp, Op = G[p], O[p]
                    for l in range(nv):
                        cc = _read_adc(F, U, p, l, Gp, Op, noise_adc, n_max)
                        dp = _injected(inj, I[_K, l], p, dmax)
                        _hold_duty(F, p, l, dp)
            # the PWM hold and transport delay (eq. 7.2), the windings (eqs 7.1, 7.3) and
            # the electromagnetic torque (eq. 2.2)
            slot, ia, ib = _ring_slots(g, D)
            for p in range(3):
                for l in range(nv):
                    buf[p, slot, l] = F[_D + p, l]
                    F[_DD + p, l] = _delayed_duty(buf, p, l, ia, ib, w1, w2)
            for l in range(nv):
                e1, t1 = _phase_winding(F, 0, l, wc, F[_EEMF, l], F[_TEM, l])
                e2, t2 = _phase_winding(F, 1, l, wc, e1, t1)
                e3, t3 = _phase_winding(F, 2, l, wc, e2, t2)
                F[_EEMF, l] = e3
                F[_TEM, l] = t3
                F[_TCOG, l] *= 1.0 + kcog * t3  # saturation under load (§3.2.5)
        # shaft, position and housing
        for l in range(nv):
            tau = F[_TEM, l] + F[_TCOG, l]
            F[_TAU, l] = tau
            F[_TSUM, l] += tau
            drive = (J_d_inv, B_d, K_belt, C_belt, F[_WS, l])
            wl, F[_WD, l], F[_PHI, l], fric = _shaft(
                mech, tau, F[_W, l], F[_WD, l], F[_PHI, l], ts, J_inv, T_c, b, F[_CB, l], drive
            )
            F[_FRIC, l] = fric
            F[_W, l] = wl
            F[_EMECH, l] += F[_TEM, l] * wl * ts
            th = tau - fric  # reaction torque on the housing, eq. 3.3
            F[_Y, l], F[_YD, l], F[_HP, l], F[_VS, l] = _housing(
                th, F[_Y, l], F[_YD, l], F[_HP, l], res, a_hp, gain_V
            )
        # counters and position (§6.4.2); ``ev`` counts the lanes with anything more to
        # do this sample: a trace row, a progress report, an encoder edge or the end
        ev = 0
        for l in range(nv):
            kl = I[_K, l]
            x_old = F[_X, l]
            xl = x_old + F[_W, l] * ts * n_per_rad
            F[_XOLD, l] = x_old
            F[_X, l] = xl
            I[_NSUM, l] += 1
            I[_K, l] = kl + 1
            s_new = np.int64(np.floor(xl))
            flag = np.int64(
                (s_new != I[_SABS, l])
                | ((kl & _PROGRESS_MASK) == 0)
                | (kl < ntr)
                | (kl + 1 >= I[_NSTEPS, l])
            ) * np.int64(l < active)
            I[_EV, l] = flag
            ev += flag
        g += 1
        if ev == 0:
            continue
        # trace, encoder (§6.4.2) and position-based logs (§6.5.1)
        for l in range(active):
            if I[_EV, l] == 0:
                continue
            o = I[_OP, l]
            kl = I[_K, l] - 1
            wl = F[_W, l]
            if kl < ntr:
                row = traces[o, kl]
                for p in range(3):
                    row["i_true"][p] = F[_I + p, l]
                    row["i_fb"][p] = (F[_C + p, l] - o_star) * w_star
                    row["duty"][p] = F[_D + p, l]
                row["omega"] = wl
                row["tau_sens"] = u_star * F[_VS, l]
                row["tau_h"] = F[_TAU, l] - F[_FRIC, l]
            if (kl & _PROGRESS_MASK) == 0:  # for a thread that follows the run
                stats[o]["n_samples"] = kl
                stats[o]["n_logged"] = I[_NLOG, l]
            kl += 1
            x_old = F[_XOLD, l]
            xl = F[_X, l]
            s_new = np.int64(np.floor(xl))
            if s_new != I[_SABS, l]:
                edge = s_new if xl > x_old else s_new + 1
                frac = (edge - x_old) / (xl - x_old)
                I[_SABS, l] = s_new
                sl = s_new % n
                I[_S, l] = sl
                _enter_state(F, l, sl, K, dK, cog, dcog)
                enc = _decode(sl, gray)
                if servo:
                    _drive_refs(F, l, dv, o, enc, g_star, o_star, n_max)
                else:
                    for p in range(3):
                        F[_R + p, l] = np.float64(refs[o, enc, p])
                j = s_new - I[_SLOG0, l]
                nl = I[_NLOGR, l]
                _close_state(logs[o], j, nl, F[_TSUM, l], I[_NSUM, l], dsum_v, vsum_v, l, powered)
                F[_TSUM, l] = 0.0
                I[_NSUM, l] = 0
                if j == nl:
                    I[_NSTEPS, l] = -1  # every row written: done
                elif j >= 0 and j < nl:
                    fr2 = xl - np.floor(xl)
                    U[_RNG, l] = _open_row(
                        logs[o, j],
                        (kl - 1 + frac) * ts,
                        wl,
                        F[_VS, l],
                        U[_RNG, l],
                        prm0,
                        r_v,
                        c_v,
                        i_v,
                        K,
                        dK,
                        sl,
                        fr2,
                        l,
                        powered,
                    )
                    I[_NLOG, l] += 1
        # finished runs leave their lanes; the last running lane moves into the gap
        l = 0
        while l < active:
            if I[_K, l] >= I[_NSTEPS, l]:
                _finish(
                    stats[I[_OP, l]],
                    I[_K, l],
                    I[_NLOG, l],
                    F[_DSEEN, l],
                    I[_NSAT, l],
                    F[_EEMF, l],
                    F[_EMECH, l],
                    I[_NSTEPS, l] == -1,
                    I[_NLOGR, l],
                )
                active -= 1
                if l != active:
                    for q in range(_NF):
                        F[q, l] = F[q, active]
                    for q in range(_NI):
                        I[q, l] = I[q, active]
                    for q in range(_NU):
                        U[q, l] = U[q, active]
                    for p in range(3):
                        for q in range(DELAY_RING):
                            buf[p, q, l] = buf[p, q, active]
                continue  # lane l holds another run now
            l += 1


@njit(cache=True, nogil=True)
def simulate_batch(prm, init, refs, K, dK, cog, dcog, inj, logs, traces, stats, dv, order, n_lanes):
    """Run the operating points ``order`` (rows of ``prm``, ``init``, ``refs``, ``logs``)
    on one core, up to ``n_lanes`` at a time (:func:`_run_lanes`)."""
    _run_lanes(prm, init, refs, K, dK, cog, dcog, inj, logs, traces, stats, dv, order, n_lanes)


@njit(cache=True, parallel=True, nogil=True)
def simulate_batch_parallel(
    prm, init, refs, K, dK, cog, dcog, inj, logs, traces, stats, dv, orders, n_lanes
):
    """As :func:`simulate_batch`, one row of ``orders`` (operating points, padded with -1)
    per core."""
    for q in prange(orders.shape[0]):
        row = orders[q]
        m = 0
        while m < row.shape[0] and row[m] >= 0:
            m += 1
        _run_lanes(
            prm, init, refs, K, dK, cog, dcog, inj, logs, traces, stats, dv, row[:m], n_lanes
        )
