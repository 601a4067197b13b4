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


@njit(cache=True)
def _next(s):
    """One xorshift64 step."""
    s ^= s >> np.uint64(12)
    s ^= s << np.uint64(25)
    s ^= s >> np.uint64(27)
    return s


@njit(cache=True)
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
    rounded and clipped to the converter's range (eqs 7.12–7.16, §6.4.3)."""
    cc = np.floor(o + G * i + noise * _normal(z) + 0.5)
    if cc < 0.0:
        cc = 0.0
    elif cc > n_max:
        cc = n_max
    return np.int64(cc)


@njit(inline="always")
def _pi_fixed(e, acc_q, Kp_dsp, Ki_dsp, q_shift, pwm_m, pwm_s, up_max, bias_inv):
    """The DSP's fixed-point PI on the count error ``e`` (fig. 6.5, eqs 7.8–7.11).

    The integral ``sum Ki_dsp e`` is held in Q(i_shift), the proportional path
    ``Kp_dsp e`` in Q(p_shift) is shifted up to it; the sum in current-equivalent counts
    is scaled to PWM compare counts and limited, the integral held back while limited
    (anti-windup). Returns ``(duty, integrator, saturated)``."""
    acc_q += Ki_dsp * e
    uq = ((Kp_dsp * e) << q_shift) + acc_q
    up = (uq * pwm_m) >> pwm_s
    sat = False
    if up > up_max:
        up = up_max
        acc_q -= Ki_dsp * e
        sat = True
    elif up < -up_max:
        up = -up_max
        acc_q -= Ki_dsp * e
        sat = True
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
def _delayed_duty(buf, p, k, D, w1, w2):
    """Duty seen by the winding in sample ``k``: the transport delay of ``D`` whole
    samples and a fraction behind the PWM hold (eq. 7.2), the step split over the two
    held duties ``D + 1`` and ``D`` samples back with weights ``w1`` and ``w2``. The ring
    ``buf`` must hold ``D + 2`` duties (:data:`~sim.rig.records.DELAY_MAX`)."""
    return w1 * buf[p, (k - D - 1) & _RING_MASK] + w2 * buf[p, (k - D) & _RING_MASK]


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
def _close_state(log, j, n_log, tsum, nsum, dsum, vsum, powered):
    """Averages over the encoder state just left go to its log row ``j - 1`` (§6.5.1);
    the per-phase sums restart."""
    if j >= 1 and j <= n_log:
        row = log[j - 1]
        row["tau_true"] = tsum / nsum
        if powered:
            for p in range(3):
                row["duty"][p] = dsum[p] / nsum
                row["v"][p] = vsum[p] / nsum
    for p in range(3):
        dsum[p] = 0.0
        vsum[p] = 0.0


@njit(inline="always")
def _open_row(row, t, omega, vs, rng, prm, r, c, i, K, dK, s, fr, powered):
    """Log row of the encoder state just entered, at its edge (§6.5.1): time, speed, the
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
        row["i_ref"][p] = (r[p] - o_star) * w_star
        row["i_fb"][p] = (c[p] - o_star) * w_star
        row["i_true"][p] = i[p]
        if not powered:
            rng = _next(rng)
            ke = K[s, p] + fr * dK[s, p]
            row["v"][p] = _quantise(ke * omega + prm["v_noise"] * _normal(rng), prm["v_lsb"])
    return rng


# ---- one operating point ----------------------------------------------------------------


@njit(cache=True, nogil=True)
def simulate_one(prm, init, ref_c, K, dK, cog, dcog, inj, log, trace, stats):
    """Run one operating point; see the module docstring. Writes log, trace and stats.

    Parameters
    ----------
    prm : PARAMS record
    init : INIT record
    ref_c : ndarray (n_enc, 3) of int64
        Reference table in ADC counts (§6.4.3).
    K, dK : ndarray (n_enc, 3)
        Back EMF table and its step to the next state (linear interpolation in a state).
    cog, dcog : ndarray (n_enc,)
        Cogging table and its step.
    inj : ndarray (n_inj, 3)
        Injected duty (open loop), may be empty.
    log : LOG array (n_log,)
    trace : TRACE array (n_trace,), may be empty
    stats : STATS array (1,)
    """
    n = K.shape[0]
    ts = prm["ts"]
    a_o = prm["a_o"]
    bk = (1.0 - a_o) * prm["Ko"]
    D = prm["D"]
    w1 = prm["w1"]
    w2 = 1.0 - w1
    kcog = prm["kappa_cog"]
    vbus = prm["V_bus"]
    vinv = 1.0 / vbus
    d_dead = prm["d_dead"]
    idz_inv = 1.0 / prm["i_dz"]
    dmax = prm["duty_max"]
    fixed = prm["fixed_point"]
    Kp, Ki_ts = prm["Kp"], prm["Ki_ts"]
    Kp_dsp, Ki_dsp, q_shift = prm["Kp_dsp"], prm["Ki_dsp"], prm["q_shift"]
    pwm_m, pwm_s = prm["pwm_m"], prm["pwm_s"]
    bias_inv = 1.0 / prm["pwm_bias"]
    up_max = np.int64(np.floor(dmax * prm["pwm_bias"]))
    w_star, o_star = prm["w_star"], prm["o_star"]
    n_max = np.float64(prm["n_max"])
    noise_adc = prm["noise_adc"]
    G, O = prm["G"], prm["o"]
    Phi, Gamma = prm["Phi"], prm["Gamma"]
    res = (Phi[0, 0], Phi[0, 1], Phi[1, 0], Phi[1, 1], Gamma[0], Gamma[1])
    J_inv, T_c, b, c_brake = prm["J_inv"], prm["T_c"], prm["b"], prm["c_brake"]
    drive = (prm["J_d_inv"], prm["B_d"], prm["K_belt"], prm["C_belt"], prm["omega_set"])
    a_hp, gain_V, u_star = prm["a_hp"], prm["gain_V"], prm["u_star"]
    n_per_rad = prm["n_per_rad"]
    gray = prm["gray"]
    loop = prm["loop"]
    mech = prm["mech"]
    powered = loop != LOOP_OFF
    s_log0 = init["s_log0"]
    n_log = init["n_log"]
    n_steps = init["n_steps"]
    ntr = trace.shape[0]

    i = np.empty(3)
    acc = np.empty(3)
    acc_q = np.empty(3, np.int64)
    buf = np.empty((3, DELAY_RING))
    c = np.empty(3, np.int64)
    r = np.empty(3, np.int64)
    d = np.empty(3)
    kv = np.empty(3)
    dsum = np.zeros(3)
    vsum = np.zeros(3)
    tsum = 0.0
    nsum = 0
    for p in range(3):
        i[p] = init["i"][p]
        acc[p] = init["acc"][p]
        acc_q[p] = init["acc_q"][p]
        d[p] = init["d"][p]
        for q in range(DELAY_RING):
            buf[p, q] = init["d"][p]
        c[p] = np.int64(np.floor(O[p] + G[p] * i[p] + 0.5))
    x = init["x"]
    w = init["omega"]
    y = init["y"]
    yd = init["y_dot"]
    hp = init["hp"]
    phi = init["phi"]
    wd = init["omega_d"]
    s_abs = np.int64(np.floor(x))
    s = s_abs % n  # floor(theta N / 2 pi) mod N
    enc = _decode(s, gray)
    for p in range(3):
        r[p] = ref_c[enc, p]
    seed = init["seed"]
    rng = _seed(seed)
    rngs = np.empty(3, np.uint64)
    for p in range(3):
        rngs[p] = _seed(seed * 4 + 1 + p)  # one ADC noise stream per phase

    duty_seen = 0.0
    nsat = 0
    e_emf = 0.0
    e_mech = 0.0
    nlogged = 0
    done = False
    st = stats[0]
    k = np.int64(0)
    while k < n_steps:
        if (k & _PROGRESS_MASK) == 0:  # for a thread that follows the run
            st["n_samples"] = k
            st["n_logged"] = nlogged
        fr = x - np.floor(x)
        for p in range(3):
            kv[p] = K[s, p] + fr * dK[s, p]
        tcog = cog[s] + fr * dcog[s]
        tau_em = 0.0
        if powered:
            for p in range(3):
                rngs[p] = _next(rngs[p])
                c[p] = _adc(i[p], G[p], O[p], noise_adc, n_max, rngs[p])
                if loop == LOOP_CLOSED:
                    e = r[p] - c[p]  # counts, §6.4.3
                    if fixed:
                        dp, acc_q[p], sat = _pi_fixed(
                            e, acc_q[p], Kp_dsp, Ki_dsp, q_shift, pwm_m, pwm_s, up_max, bias_inv
                        )
                    else:
                        dp, acc[p], sat = _pi_float(e, acc[p], w_star, Kp, Ki_ts, dmax)
                    if sat:
                        nsat += 1
                else:
                    dp = _injected(inj, k, p, dmax)
                d[p] = dp
                if abs(dp) > duty_seen:
                    duty_seen = abs(dp)
                buf[p, k & _RING_MASK] = dp
                dd = _delayed_duty(buf, p, k, D, w1, w2)
                inew, da, emf = _winding(i[p], dd, d_dead, idz_inv, kv[p], w, a_o, bk, vinv)
                imid = 0.5 * (i[p] + inew)
                e_emf += emf * imid * ts
                tau_em += kv[p] * imid  # eq. 2.3
                i[p] = inew
                dsum[p] += dp
                vsum[p] += da * vbus
            tcog *= 1.0 + kcog * tau_em  # saturation under load (§3.2.5)
        tau = tau_em + tcog
        tsum += tau
        nsum += 1
        w, wd, phi, fric = _shaft(mech, tau, w, wd, phi, ts, J_inv, T_c, b, c_brake, drive)
        e_mech += tau_em * w * ts
        x_old = x
        x += w * ts * n_per_rad
        th = tau - fric  # reaction torque on the housing, eq. 3.3
        y, yd, hp, vs = _housing(th, y, yd, hp, res, a_hp, gain_V)
        if k < ntr:
            row = trace[k]
            for p in range(3):
                row["i_true"][p] = i[p]
                row["i_fb"][p] = (c[p] - o_star) * w_star
                row["duty"][p] = d[p]
            row["omega"] = w
            row["tau_sens"] = u_star * vs
            row["tau_h"] = th
        k += 1
        # encoder (§6.4.2) and position-based logging (§6.5.1)
        s_new = np.int64(np.floor(x))
        if s_new != s_abs:
            edge = s_new if x > x_old else s_new + 1
            frac = (edge - x_old) / (x - x_old)
            s_abs = s_new
            s = s_abs % n
            enc = _decode(s, gray)
            for p in range(3):
                r[p] = ref_c[enc, p]
            j = s_abs - s_log0
            _close_state(log, j, n_log, tsum, nsum, dsum, vsum, powered)
            tsum = 0.0
            nsum = 0
            if j == n_log:
                done = True
                break
            if j >= 0 and j < n_log:
                fr2 = x - np.floor(x)
                rng = _open_row(
                    log[j],
                    (k - 1 + frac) * ts,
                    w,
                    vs,
                    rng,
                    prm,
                    r,
                    c,
                    i,
                    K,
                    dK,
                    s,
                    fr2,
                    powered,
                )
                nlogged += 1
    st["n_samples"] = k
    st["n_logged"] = nlogged
    st["duty_max"] = duty_seen
    st["n_saturated"] = nsat
    st["e_emf"] = e_emf
    st["e_mech"] = e_mech
    st["done"] = done or n_log == 0


@njit(cache=True, nogil=True)
def simulate_batch(prm, init, refs, K, dK, cog, dcog, inj, logs, traces, stats):
    """Run every operating point (rows of ``prm``, ``init``, ``refs``, ``logs``) on one
    core."""
    for o in range(prm.shape[0]):
        simulate_one(
            prm[o], init[o], refs[o], K, dK, cog, dcog, inj, logs[o], traces[o], stats[o : o + 1]
        )


@njit(cache=True, parallel=True, nogil=True)
def simulate_batch_parallel(prm, init, refs, K, dK, cog, dcog, inj, logs, traces, stats):
    """As :func:`simulate_batch`, the operating points spread over the cores."""
    for o in prange(prm.shape[0]):
        simulate_one(
            prm[o], init[o], refs[o], K, dK, cog, dcog, inj, logs[o], traces[o], stats[o : o + 1]
        )
