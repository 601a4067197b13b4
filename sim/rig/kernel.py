"""The compiled inner loop of the simulated rig: one fixed 100 kHz step at a time.

Per control sample, for each of the three independent phase loops (§6.4.1):

1. the ADC converts the true current through the phase's true sensor chain, with noise
   and 12-bit quantisation (eqs 7.12–7.16);
2. the PI controller compares it with the reference table entry of the current encoder
   state, both in ADC counts (§6.4.3), in floating point or in the DSP's fixed-point form
   (eqs 7.4–7.11), and saturates the duty;
3. the winding advances by the exact step of its first-order lag driven by the duty
   held by the PWM and delayed by the transport delay (whole samples from a ring buffer,
   the fraction as the exact split of the step between two held duties), less the dead
   time and the back EMF (eqs 7.1–7.3).

Then the shaft: motor, cogging, brake (eq. B.1) and friction torques (or the external
drive's belt), semi-implicit Euler; the housing on its piezos: an exactly discretised
resonator and high-pass (appendix B.2, §6.5.2). When the encoder state changes, the
state goes to Gray code and back (§6.5.2), the controller's reference moves on, and one
row of each position-based log is written (§6.5.1). No Python runs per sample and no
memory is allocated in the loop.

The parameters travel as a flat float64 vector with the named indices below (one row
per operating point); :mod:`sim.rig.run` builds it from the dataclasses.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .gray import from_gray, to_gray

# ---- parameter vector ------------------------------------------------------------------
TS = 0  # control sample time (s)
A_PL = 1  # exp(-ts / nu_o), winding step (eq. 7.3)
KO = 2  # A per unit duty (eq. 7.1)
DELAY = 3  # whole samples of the transport delay behind the PWM hold (eq. 7.2)
VBUS = 4  # bus voltage (V)
DEAD = 5  # dead time and device drop as duty
I_DZ = 6  # current over which the dead-time error changes sign (A)
DMAX = 7  # duty limit
FIXED = 8  # 1: DSP fixed-point PI
KP = 9  # float PI: duty per A (eq. 7.5)
KITS = 10  # float PI: Kp ts / Ti
KP_DSP = 11  # eq. 7.9
KI_DSP = 12  # eq. 7.11
QSHIFT = 13  # i_shift - p_shift
PWM_M = 14  # Q(i_shift) current-equivalent counts -> PWM counts, multiplier
PWM_S = 15  # ... and shift
BIAS = 16  # PWM counts per unit duty (fig. 6.5)
W_STAR = 17  # A per count, controller's estimate (eq. 7.18)
O_STAR = 18  # counts, controller's estimate (eq. 7.19)
ADC_MAX = 19  # largest reading
ADC_NOISE = 20  # RMS counts
G0 = 21  # true chain gains (counts/A), 3 entries
O0 = 24  # true chain offsets (counts), 3 entries
JINV = 27  # 1 / J
TC = 28  # Coulomb friction (Nm)
BV = 29  # viscous friction (Nm s/rad)
CBRAKE = 30  # brake strength x Schieber constant (Nm s/rad), eq. B.1
DJINV = 31  # external drive: 1 / J_d
DB = 32  # external drive: torque-speed slope
DK = 33  # belt stiffness
DC = 34  # belt damping
DWSET = 35  # drive's no-load speed (rad/s)
RES = 36  # housing resonator: Phi00, Phi01, Phi10, Phi11, Gam0, Gam1
HPA = 42  # 1 - exp(-ts / tau_hp)
TGV = 43  # true volts per Nm of housing torque
USTAR = 44  # Nm per V, estimate (eq. 7.23)
TNOISE = 45  # RMS noise of the torque channel (V)
TLSB = 46  # torque channel resolution (V)
VNOISE = 47  # phase voltage noise (V)
VLSB = 48  # phase voltage resolution (V)
SPR = 49  # encoder states per rad
LOOP = 50  # LOOP_CLOSED, LOOP_OPEN, LOOP_OFF
MECH = 51  # MECH_FREE, MECH_DRIVE, MECH_LOCKED
X0 = 52  # initial position (encoder states, absolute)
W0 = 53  # initial speed (rad/s)
I0 = 54  # initial currents (A), 3
ACC0 = 57  # initial integrators (float: duty; fixed: Q(i_shift) counts), 3
D0 = 60  # initial duty in the delay line, 3
Y0 = 63  # resonator initial deflection (Nm)
YD0 = 64  # ... and its rate
HP0 = 65  # high-pass state (Nm)
PHI0 = 66  # belt stretch (rad)
WD0 = 67  # drive speed (rad/s)
SLOG0 = 68  # absolute encoder state of the first log row
NLOG = 69  # log rows
NMAX = 70  # sample limit
SEED = 71
W1 = 72  # weight of the older duty in a step: the delay's fractional part
KCOG = 73  # load-dependent cogging: relative change per Nm of electromagnetic torque
NP = 74

LOOP_CLOSED = 0
LOOP_OPEN = 1
LOOP_OFF = 2
MECH_FREE = 0
MECH_DRIVE = 1
MECH_LOCKED = 2

# ---- log fields (one row per encoder state change, §6.5.1) -----------------------------
F_T = 0  # time of the edge (s)
F_OMEGA = 1  # true speed (rad/s)
F_TAU_MEAS = 2  # measured torque (Nm, datasheet gain)
F_TAU_TRUE = 3  # true motor torque, electromagnetic + cogging, averaged over the state (Nm)
F_I_REF = 4  # reference current, the controller's table (A), 3
F_I_FB = 7  # feedback current as the controller reads it (A), 3
F_I_TRUE = 10  # true current (A), 3
F_DUTY = 13  # duty command averaged over the state (the PWM pulse width), 3
F_V = 16  # phase voltage (V): applied, averaged over the state (powered), or the
# measured back EMF at the edge (open circuit), 3
NF = 19

# ---- trace fields (one row per control sample, on request) -----------------------------
T_I_TRUE = 0
T_I_FB = 3
T_DUTY = 6
T_OMEGA = 9
T_TAU_SENS = 10  # sensor output in Nm through u* (noise-free)
T_TAU_H = 11  # true housing torque (Nm)
NT = 12

# ---- statistics -------------------------------------------------------------------------
S_SAMPLES = 0
S_LOGGED = 1
S_DUTY_MAX = 2
S_SATURATED = 3
S_E_EMF = 4  # energy into the back EMFs (J)
S_E_MECH = 5  # mechanical work of the electromagnetic torque (J)
S_DONE = 6
NS = 7

_IH_SCALE = 1.0 / 37837.22824601  # 1 / std of the sum of four 16-bit uniforms


@njit(cache=True)
def _seed(seed):
    z = np.uint64(seed) + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    if z == np.uint64(0):
        z = np.uint64(1)
    return z


@njit(cache=True)
def _next(s):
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
    if lsb > 0.0:
        return np.floor(v / lsb + 0.5) * lsb
    return v


@njit(cache=True)
def simulate_one(prm, ref_c, K, dK, cog, dcog, inj, log, trace, stats):
    """Run one operating point; see the module docstring. Writes log, trace and stats."""
    n = K.shape[0]
    ts = prm[TS]
    a = prm[A_PL]
    bk = (1.0 - a) * prm[KO]
    D = np.int64(prm[DELAY])
    w1 = prm[W1]
    kcog = prm[KCOG]
    w2 = 1.0 - w1
    vbus = prm[VBUS]
    vinv = 1.0 / vbus
    dead = prm[DEAD]
    idz_inv = 1.0 / prm[I_DZ]
    dmax = prm[DMAX]
    fixed = prm[FIXED] != 0.0
    kp = prm[KP]
    kits = prm[KITS]
    kpd = np.int64(prm[KP_DSP])
    kid = np.int64(prm[KI_DSP])
    qsh = np.int64(prm[QSHIFT])
    pwm_m = np.int64(prm[PWM_M])
    pwm_s = np.int64(prm[PWM_S])
    bias = prm[BIAS]
    bias_inv = 1.0 / bias
    upmax = np.int64(np.floor(dmax * bias))
    wst = prm[W_STAR]
    ost = prm[O_STAR]
    adc_max = prm[ADC_MAX]
    sig = prm[ADC_NOISE]
    jinv = prm[JINV]
    tc = prm[TC]
    bv = prm[BV]
    cb = prm[CBRAKE]
    djinv = prm[DJINV]
    db = prm[DB]
    dk = prm[DK]
    dc = prm[DC]
    wset = prm[DWSET]
    r00 = prm[RES]
    r01 = prm[RES + 1]
    r10 = prm[RES + 2]
    r11 = prm[RES + 3]
    g0 = prm[RES + 4]
    g1 = prm[RES + 5]
    hpa = prm[HPA]
    tgv = prm[TGV]
    ustar = prm[USTAR]
    tnoise = prm[TNOISE]
    tlsb = prm[TLSB]
    vnoise = prm[VNOISE]
    vlsb = prm[VLSB]
    spr = prm[SPR]
    loop = np.int64(prm[LOOP])
    mech = np.int64(prm[MECH])
    powered = loop != LOOP_OFF
    slog0 = np.int64(prm[SLOG0])
    nlog = np.int64(prm[NLOG])
    nmax = np.int64(prm[NMAX])
    ntr = trace.shape[0]
    ninj = inj.shape[0]

    G = np.empty(3)
    O = np.empty(3)
    i = np.empty(3)
    accf = np.empty(3)
    acci = np.empty(3, np.int64)
    buf = np.empty((3, 8))
    c = np.empty(3, np.int64)
    r = np.empty(3, np.int64)
    d = np.empty(3)
    va = np.zeros(3)
    kv = np.empty(3)
    dsum = np.zeros(3)
    vsum = np.zeros(3)
    tsum = 0.0
    nsum = 0
    for p in range(3):
        G[p] = prm[G0 + p]
        O[p] = prm[O0 + p]
        i[p] = prm[I0 + p]
        accf[p] = prm[ACC0 + p]
        acci[p] = np.int64(np.round(prm[ACC0 + p]))
        d[p] = prm[D0 + p]
        for q in range(8):
            buf[p, q] = prm[D0 + p]
        c[p] = np.int64(np.floor(O[p] + G[p] * i[p] + 0.5))
    x = prm[X0]
    w = prm[W0]
    y = prm[Y0]
    yd = prm[YD0]
    hp = prm[HP0]
    phi = prm[PHI0]
    wd = prm[WD0]
    s_abs = np.int64(np.floor(x))
    s = s_abs % n
    enc = from_gray(to_gray(s))
    for p in range(3):
        r[p] = ref_c[enc, p]
    rng = _seed(np.int64(prm[SEED]))
    rngs = np.empty(3, np.uint64)
    for p in range(3):
        rngs[p] = _seed(np.int64(prm[SEED]) * 4 + 1 + p)  # one ADC noise stream per phase

    duty_seen = 0.0
    nsat = 0
    e_emf = 0.0
    e_mech = 0.0
    nlogged = 0
    done = False
    k = np.int64(0)
    while k < nmax:
        fr = x - np.floor(x)
        for p in range(3):
            kv[p] = K[s, p] + fr * dK[s, p]
        tcog = cog[s] + fr * dcog[s]
        tau_em = 0.0
        if powered:
            for p in range(3):
                # ADC reading through the true chain (eqs 7.12-7.16)
                rp = _next(rngs[p])
                rngs[p] = rp
                cc = np.floor(O[p] + G[p] * i[p] + sig * _normal(rp) + 0.5)
                if cc < 0.0:
                    cc = 0.0
                elif cc > adc_max:
                    cc = adc_max
                c[p] = np.int64(cc)
                if loop == LOOP_CLOSED:
                    e = r[p] - c[p]  # counts, §6.4.3
                    if fixed:  # fig. 6.5, eqs 7.8-7.11
                        acci[p] += kid * e
                        uq = ((kpd * e) << qsh) + acci[p]
                        up = (uq * pwm_m) >> pwm_s
                        if up > upmax:
                            up = upmax
                            acci[p] -= kid * e
                            nsat += 1
                        elif up < -upmax:
                            up = -upmax
                            acci[p] -= kid * e
                            nsat += 1
                        dp = up * bias_inv
                    else:  # eqs 7.4-7.7
                        ea = e * wst
                        accf[p] += kits * ea
                        u = kp * ea + accf[p]
                        if u > dmax:
                            u = dmax
                            accf[p] -= kits * ea
                            nsat += 1
                        elif u < -dmax:
                            u = -dmax
                            accf[p] -= kits * ea
                            nsat += 1
                        dp = u
                else:  # injected duty (plant identification, §7.2.1)
                    dp = 0.0
                    if ninj > 0:
                        dp = inj[k if k < ninj else ninj - 1, p]
                    if dp > dmax:
                        dp = dmax
                    elif dp < -dmax:
                        dp = -dmax
                d[p] = dp
                if abs(dp) > duty_seen:
                    duty_seen = abs(dp)
                buf[p, k & 7] = dp
                # transport delay (eq. 7.2): D + f samples, split over two held duties
                dd = w1 * buf[p, (k - D - 1) & 7] + w2 * buf[p, (k - D) & 7]
                sg = i[p] * idz_inv
                if sg > 1.0:
                    sg = 1.0
                elif sg < -1.0:
                    sg = -1.0
                da = dd - dead * sg
                emf = kv[p] * w  # back EMF, eq. 2.2
                inew = a * i[p] + bk * (da - emf * vinv)  # exact step, eqs 7.1 and 7.3
                imid = 0.5 * (i[p] + inew)
                e_emf += emf * imid * ts
                tau_em += kv[p] * imid  # eq. 2.3
                i[p] = inew
                va[p] = da * vbus
                dsum[p] += dp
                vsum[p] += va[p]
            tcog *= 1.0 + kcog * tau_em  # saturation under load (§3.2.5)
        tsum += tau_em + tcog
        nsum += 1
        # shaft (§6.3.1)
        if mech == MECH_FREE:
            fric = (tc if w > 0.0 else -tc if w < 0.0 else 0.0) + bv * w
            w += ts * jinv * (tau_em + tcog - fric - cb * w)  # eq. B.1 brake
        elif mech == MECH_DRIVE:  # §7.1.1
            fric = (tc if w > 0.0 else -tc if w < 0.0 else 0.0) + bv * w
            tb = dk * phi + dc * (wd - w)
            w += ts * jinv * (tau_em + tcog + tb - fric)
            wd += ts * djinv * (db * (wset - wd) - tb)
            phi += ts * (wd - w)
        else:
            fric = 0.0
        e_mech += tau_em * w * ts
        x_old = x
        x += w * ts * spr
        # housing on the piezos: reaction torque (eq. 3.3), resonance (B.2), DC loss
        th = tau_em + tcog - fric
        y_new = r00 * y + r01 * yd + g0 * th
        yd = r10 * y + r11 * yd + g1 * th
        y = y_new
        hp += hpa * (y - hp)
        vs = (y - hp) * tgv
        if k < ntr:
            for p in range(3):
                trace[k, T_I_TRUE + p] = i[p]
                trace[k, T_I_FB + p] = (c[p] - ost) * wst
                trace[k, T_DUTY + p] = d[p]
            trace[k, T_OMEGA] = w
            trace[k, T_TAU_SENS] = ustar * vs
            trace[k, T_TAU_H] = th
        k += 1
        # encoder (§6.4.2) and position-based logging (§6.5.1)
        s_new = np.int64(np.floor(x))
        if s_new != s_abs:
            edge = s_new if x > x_old else s_new + 1
            frac = (edge - x_old) / (x - x_old)
            s_abs = s_new
            s = s_abs % n
            enc = from_gray(to_gray(s))  # encoder output -> interface PCB XOR chain
            for p in range(3):
                r[p] = ref_c[enc, p]
            j = s_abs - slog0
            if j >= 1 and j <= nlog:  # averages over the state just left
                log[j - 1, F_TAU_TRUE] = tsum / nsum
                if powered:
                    for p in range(3):
                        log[j - 1, F_DUTY + p] = dsum[p] / nsum
                        log[j - 1, F_V + p] = vsum[p] / nsum
            for p in range(3):
                dsum[p] = 0.0
                vsum[p] = 0.0
            tsum = 0.0
            nsum = 0
            if j == nlog:
                done = True
                break
            if j >= 0 and j < nlog:
                log[j, F_T] = (k - 1 + frac) * ts
                log[j, F_OMEGA] = w
                rng = _next(rng)
                vm = _quantise(vs + tnoise * _normal(rng), tlsb)
                log[j, F_TAU_MEAS] = ustar * vm  # eq. 7.24
                fr2 = x - np.floor(x)
                for p in range(3):
                    log[j, F_I_REF + p] = (r[p] - ost) * wst
                    log[j, F_I_FB + p] = (c[p] - ost) * wst
                    log[j, F_I_TRUE + p] = i[p]
                    if not powered:
                        rng = _next(rng)
                        ke = K[s, p] + fr2 * dK[s, p]
                        log[j, F_V + p] = _quantise(ke * w + vnoise * _normal(rng), vlsb)
                nlogged += 1
    stats[S_SAMPLES] = k
    stats[S_LOGGED] = nlogged
    stats[S_DUTY_MAX] = duty_seen
    stats[S_SATURATED] = nsat
    stats[S_E_EMF] = e_emf
    stats[S_E_MECH] = e_mech
    stats[S_DONE] = 1.0 if (done or nlog == 0) else 0.0


@njit(cache=True)
def simulate_batch(prm, refs, K, dK, cog, dcog, inj, logs, traces, stats):
    """Run every operating point (rows of ``prm``, ``refs``, ``logs``) on one core."""
    for o in range(prm.shape[0]):
        simulate_one(prm[o], refs[o], K, dK, cog, dcog, inj, logs[o], traces[o], stats[o])


@njit(cache=True, parallel=True)
def simulate_batch_parallel(prm, refs, K, dK, cog, dcog, inj, logs, traces, stats):
    """As :func:`simulate_batch`, the operating points spread over the cores."""
    for o in prange(prm.shape[0]):
        simulate_one(prm[o], refs[o], K, dK, cog, dcog, inj, logs[o], traces[o], stats[o])
