"""The compiled inner loop of the simulated rig: one fixed 100 kHz step at a time.

Per control sample, for each of the three independent phase loops (§6.4.1):

1. :func:`_adc` converts the true current through the phase's true sensor chain, with
   noise and 12-bit quantisation (eqs 7.12–7.16);
2. the PI controller compares it with the reference table entry of the current encoder
   state, both in ADC counts (§6.4.3), in the DSP's fixed-point form
   (:func:`_pi_fixed`, eqs 7.8–7.11) or in floating point (:func:`_pi_float`, eqs
   7.4–7.7), and saturates the duty;
3. the winding (:func:`_winding`) advances by the exact step of its first-order lag
   driven by the duty held by the PWM and delayed by the transport delay
   (:func:`_delayed_duty`: whole samples from a ring buffer, the fraction as the exact
   split of the step between two held duties), less the dead time and the back EMF
   (eqs 7.1–7.3).

Then the shaft (:func:`_shaft`): motor, cogging, brake (eq. B.1) and friction torques
(or the external drive's belt), semi-implicit Euler; the housing on its piezos
(:func:`_housing`): an exactly discretised resonator and high-pass (appendix B.2,
§6.5.2). When the encoder state changes, a Gray-code encoder's state goes to Gray code
and back (§6.5.2; an encoder of another resolution passes its state on,
:func:`_decode`), the controller's reference moves on, and one row of each
position-based log is written (:func:`_close_state`, :func:`_open_row`, §6.5.1). No
Python runs per sample and no memory is allocated in the loop. The kernel releases the
GIL and writes its sample and log counters every
:data:`~sim.rig.records.PROGRESS_STRIDE` samples, so another thread can report a long
run's progress.

Up to :data:`LANES` operating points run side by side on one core (:func:`_run_lanes`):
each stage of the step is a loop over the lanes on one state array per type (a row per
quantity, a column per lane), which the compiler vectorises; a point's numbers are the
same in any lane and beside any other points. The DSP's fixed-point integers are held in
float64, exactly (:func:`_pi_fixed`).

Inputs and outputs are the structured records of :mod:`sim.rig.records`, one per
operating point; :mod:`sim.rig.startup` builds them from the dataclasses.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .gray import from_gray, to_gray
from .records import (
    DELAY_RING,
    LOOP_CLOSED,
    LOOP_OFF,
    MECH_DRIVE,
    MECH_FREE,
    PROGRESS_STRIDE,
)

_RING_MASK = DELAY_RING - 1  # k & _RING_MASK is k modulo DELAY_RING
_PROGRESS_MASK = PROGRESS_STRIDE - 1
_IH_SCALE = 1.0 / 37837.22824601  # 1 / std of the sum of four 16-bit uniforms


# ---- noise ------------------------------------------------------------------------------


@njit(cache=True)
def _seed(seed):
    """splitmix64 of the seed: the start of one xorshift64 stream (never 0)."""
    z = np.uint64(seed) + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    if z == np.uint64(0):
        z = np.uint64(1)
    return z


@njit(inline="always")
def _next(s):
    """One xorshift64 step."""
    s ^= s >> np.uint64(12)
    s ^= s << np.uint64(25)
    s ^= s >> np.uint64(27)
    return s


@njit(inline="always")
def _normal(s):
    """Unit-variance noise from one xorshift64* output: Irwin–Hall sum of four uniforms."""
    r = s * np.uint64(2685821657736338717)
    m = np.uint64(0xFFFF)
    t = (r & m) + ((r >> np.uint64(16)) & m) + ((r >> np.uint64(32)) & m) + (r >> np.uint64(48))
    return (np.float64(t) - 131070.0) * _IH_SCALE


@njit(cache=True)
def _quantise(v, lsb):
    """Round to the resolution ``lsb`` of a converter (none when ``lsb`` is 0)."""
    if lsb > 0.0:
        return np.floor(v / lsb + 0.5) * lsb
    return v


# ---- one equation group each ------------------------------------------------------------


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
    2^53 (:func:`~sim.rig.startup.check_pi_exact`) and the scalings are powers of two,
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
# What makes the loops fast (each checked on a tolerance draw's batches, same sha256):
# - the stage loops run over whole vectors of lanes (``nv``, a multiple of 4): a lane past
#   the running ones holds a finished run's state, which it advances to no effect, so no
#   lane is left to a scalar remainder loop (12 % of the time before);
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

# rows of the lane state: one column per lane. Float rows (_XOLD: the position before
# this sample's step):
_X, _W, _Y, _YD, _HP, _PHI, _WD, _TSUM, _XOLD, _TCOG, _TEM, _VS, _DSEEN, _EEMF, _EMECH = range(15)
_CB, _WS, _TAU, _FRIC = 15, 16, 17, 18
_I, _ACC, _D, _KV, _DSUM, _VSUM, _DD = 19, 22, 25, 28, 31, 34, 37  # three rows each
_KS, _DKS = 40, 43  # the back EMF table's row of the lane's state and its step (three each)
_COGS, _DCOGS = 46, 47  # the cogging table's entry of the lane's state and its step
_ACCQ, _C, _R = 48, 51, 54  # fixed-point integral, ADC reading, reference (whole counts)
_NF = 57
# integer rows
_OP, _K, _SABS, _S, _NSUM, _NSAT, _NLOG, _NSTEPS, _NLOGR, _SLOG0 = range(10)
_EV = 10  # the lane has per-lane work this sample
_NI = 11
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
    energy (J) and of the electromagnetic torque (Nm, eq. 2.3) with this phase's added."""
    d_dead, idz_inv, a_o, bk, vinv, ts, vbus = wc
    d = F[_D + p, l]
    dd = F[_DD + p, l]
    ip = F[_I + p, l]
    kvp = F[_KV + p, l]
    inew, da, emf = _winding(ip, dd, d_dead, idz_inv, kvp, F[_W, l], a_o, bk, vinv)
    imid = 0.5 * (ip + inew)
    eemf += emf * imid * ts
    tem += kvp * imid  # eq. 2.3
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


@njit(cache=True, nogil=True)
def _run_lanes(prm, init, refs, K, dK, cog, dcog, inj, logs, traces, stats, order, n_lanes):
    """Run the operating points ``order`` (row indices of ``prm``, ``init``, ``refs``,
    ``logs``, ``traces``, ``stats``) in up to ``n_lanes`` (at most :data:`LANES`) lanes;
    see the module docstring.

    The points share every :data:`~sim.rig.records.PARAMS` field but the brake's
    ``c_brake`` and the drive's ``omega_set`` (:func:`~sim.rig.startup.simulate` groups
    them so); the other fields are read from the first point.
    """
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
            # the electromagnetic torque (eq. 2.3)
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
def simulate_batch(prm, init, refs, K, dK, cog, dcog, inj, logs, traces, stats, order, n_lanes):
    """Run the operating points ``order`` (rows of ``prm``, ``init``, ``refs``, ``logs``)
    on one core, up to ``n_lanes`` at a time (:func:`_run_lanes`)."""
    _run_lanes(prm, init, refs, K, dK, cog, dcog, inj, logs, traces, stats, order, n_lanes)


@njit(cache=True, parallel=True, nogil=True)
def simulate_batch_parallel(
    prm, init, refs, K, dK, cog, dcog, inj, logs, traces, stats, orders, n_lanes
):
    """As :func:`simulate_batch`, one row of ``orders`` (operating points, padded with -1)
    per core."""
    for q in prange(orders.shape[0]):
        row = orders[q]
        m = 0
        while m < row.shape[0] and row[m] >= 0:
            m += 1
        _run_lanes(prm, init, refs, K, dK, cog, dcog, inj, logs, traces, stats, row[:m], n_lanes)
