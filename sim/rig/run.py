"""Running the simulated rig: operating points in, position-based logs out (§6.5.1).

``run`` simulates one operating point, ``run_many`` many in one compiled call (the way a
campaign uses the rig); ``run_open_circuit`` turns the unpowered motor with the external
drive (§7.1.1); ``run_locked`` holds the rotor for current-loop tests (§7.2). Every input
is checked before anything is simulated, and every run starts from its steady state
(speed, currents and integrators at their settled values), so that only a short prefix
for the loops' own settling is simulated and discarded.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..evaluate import T_MAX_RIG, pulsating_pct
from ..methods import reference_current
from ..motor import Motor
from . import kernel as kn
from .params import Rig, cdu_rig

RIG_FDM_OPTIONS = {"L": 9}
"""FDM options on the rig: back EMF cut after the 9th electrical harmonic (§7.4.2)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class OperatingPoint:
    """An operating point set as on the rig: a torque set-point and a speed (§7.3).

    The brake strength that holds ``f_hz`` at ``tau_ref`` is derived from the brake's
    model (eq. B.1); the speed then settles by itself where the motor's actual mean
    torque meets the brake and the friction.

    Parameters
    ----------
    tau_ref : float
        Torque set-point (Nm).
    f_hz : float
        Set speed (Hz, mechanical revolutions per second).
    """

    tau_ref: float
    f_hz: float

    def __post_init__(self) -> None:
        if not math.isfinite(self.tau_ref):
            raise ValueError(f"tau_ref must be finite, got {self.tau_ref!r}")
        if not (math.isfinite(self.f_hz) and self.f_hz > 0):
            raise ValueError(f"f_hz (speed) must be positive, got {self.f_hz!r}")

    @property
    def omega(self) -> float:
        """Set speed (rad/s)."""
        return 2.0 * math.pi * self.f_hz


@dataclass(frozen=True, kw_only=True, slots=True)
class Trace:
    """The 100 kHz trace of a run, returned only when asked for.

    Parameters
    ----------
    t : ndarray (n,)
        Time of each sample (s).
    i_true, i_fb, duty : ndarray (n, 3)
        True current (A), current as the controller reads it (A), duty command.
    omega : ndarray (n,)
        Speed (rad/s).
    tau_sens : ndarray (n,)
        Torque sensor output through the datasheet gain, noise-free (Nm).
    tau_h : ndarray (n,)
        True reaction torque on the housing (Nm).
    """

    t: np.ndarray
    i_true: np.ndarray
    i_fb: np.ndarray
    duty: np.ndarray
    omega: np.ndarray
    tau_sens: np.ndarray
    tau_h: np.ndarray


@dataclass(frozen=True, kw_only=True, slots=True)
class RigRun:
    """Position-based logs of one run: one row per encoder state change (§6.5.1).

    Arrays are shaped ``(revs, n_enc)`` or ``(revs, n_enc, 3)`` and indexed
    ``[revolution, encoder state, phase]``.

    Parameters
    ----------
    op : OperatingPoint or None
        The operating point (None for open-circuit runs).
    mode : str
        ``"powered"`` or ``"open-circuit"``.
    t : ndarray
        Time of each encoder edge (s).
    omega : ndarray
        True speed at the edge (rad/s).
    tau_meas : ndarray
        Torque measured by the reaction torque sensor through its datasheet gain (Nm).
    tau_true : ndarray
        True motor torque, electromagnetic plus cogging, averaged over the state (Nm).
    i_ref, i_fb, i_true : ndarray
        Reference and feedback currents as the controller holds them (A, datasheet
        scaling), and the true currents (A).
    duty : ndarray
        Duty per phase averaged over the state (the PWM pulse width as a fraction of the
        bus voltage).
    v : ndarray
        Phase voltage (V): the bridge's average output over the state when powered, the
        measured back EMF at the edge in open circuit.
    strength : float
        Brake strength (0–1).
    omega_settle : float
        Predicted steady speed (rad/s).
    n_samples : int
        Control samples simulated (settling prefix included).
    duty_max : float
        Largest duty magnitude of any single PWM period (the proportional path kicks at
        every step of the reference staircase; ``duty`` holds the state averages).
    n_saturated : int
        Phase-samples at the duty limit.
    energy_emf, energy_mech : float
        Energy into the back EMFs and mechanical work of the electromagnetic torque (J).
    seed : int
    trace : Trace or None
    """

    op: OperatingPoint | None
    mode: str
    t: np.ndarray
    omega: np.ndarray
    tau_meas: np.ndarray
    tau_true: np.ndarray
    i_ref: np.ndarray
    i_fb: np.ndarray
    i_true: np.ndarray
    duty: np.ndarray
    v: np.ndarray
    strength: float
    omega_settle: float
    n_samples: int
    duty_max: float
    n_saturated: int
    energy_emf: float
    energy_mech: float
    seed: int
    trace: Trace | None = None

    @property
    def revs(self) -> int:
        """Logged revolutions."""
        return self.t.shape[0]

    @property
    def n_enc(self) -> int:
        """Encoder states per revolution."""
        return self.t.shape[1]

    @property
    def omega_mean(self) -> float:
        """Mean speed over the logged revolutions, from the edge times (rad/s)."""
        t = self.t.reshape(-1)
        return 2.0 * math.pi / self.n_enc * (t.size - 1) / (t[-1] - t[0])

    @property
    def f_hz_mean(self) -> float:
        """Mean speed (Hz)."""
        return self.omega_mean / (2.0 * math.pi)

    def omega_measured(self) -> np.ndarray:
        """Instantaneous speed at each edge from the edge times, central differences
        (rad/s), shape ``(revs, n_enc)``: what the rig's counter-timer gives."""
        t = self.t.reshape(-1)
        dth = 2.0 * math.pi / self.n_enc
        w = np.empty_like(t)
        w[1:-1] = 2.0 * dth / (t[2:] - t[:-2])
        w[0] = dth / (t[1] - t[0])
        w[-1] = dth / (t[-1] - t[-2])
        return w.reshape(self.t.shape)

    @property
    def tau_meas_avg(self) -> np.ndarray:
        """Measured torque averaged over the revolutions, per state (Nm)."""
        return self.tau_meas.mean(axis=0)

    @property
    def pulsating_pct(self) -> float:
        """RMS pulsating torque as measured, in % of ``T_max`` (eq. 2.45), revolution-
        synchronous average."""
        return pulsating_pct(self.tau_meas_avg, T_MAX_RIG)

    @property
    def pulsating_pct_true(self) -> float:
        """RMS pulsating of the true motor torque in % of ``T_max`` (eq. 2.45)."""
        return pulsating_pct(self.tau_true.mean(axis=0), T_MAX_RIG)

    @property
    def rms_current(self) -> float:
        """Total RMS of the true phase currents (A)."""
        return float(np.sqrt(np.mean(np.sum(self.i_true**2, axis=-1))))

    @property
    def tracking_error_pct(self) -> float:
        """Largest ``|i_fb - i_ref|`` in % of the reference's peak (figs 7.8, 7.9)."""
        peak = float(np.max(np.abs(self.i_ref)))
        if peak == 0.0:
            return 0.0
        return 100.0 * float(np.max(np.abs(self.i_fb - self.i_ref))) / peak

    def metrics(self) -> dict:
        """Scalar metrics as a plain dict."""
        out = {
            "mode": self.mode,
            "revs": self.revs,
            "f_hz_mean": self.f_hz_mean,
            "omega_mean": self.omega_mean,
            "pulsating_pct": self.pulsating_pct,
            "pulsating_pct_true": self.pulsating_pct_true,
            "rms_current": self.rms_current,
            "tracking_error_pct": self.tracking_error_pct,
            "duty_max": self.duty_max,
            "duty_max_state": float(np.max(np.abs(self.duty))),
            "n_saturated": self.n_saturated,
            "brake_strength": self.strength,
            "n_samples": self.n_samples,
            "seed": self.seed,
        }
        if self.op is not None:
            out["tau_ref"] = self.op.tau_ref
            out["f_hz_set"] = self.op.f_hz
        return out


# ----------------------------------------------------------------------------------------
# Checks


F_HZ_MAX = 20.0
"""Highest speed the rig simulates (Hz): the encoder moves under one state per sample."""


def loop_poles(rig: Rig) -> np.ndarray:
    """Closed-loop poles of each phase's current loop, one row per phase.

    The plant is the exact sampled first-order lag (eqs 7.1, 7.3) behind the PWM hold
    and the transport delay of ``tau_o - ts/2`` (eq. 7.2), seen through the phase's true
    sensor gain relative to the controller's estimate; the controller is the PI
    ``Kp + Ki ts / (1 - z^-1)`` of the form in use (eqs 7.4–7.11). In powers of
    ``z^-1`` the characteristic polynomial is
    ``(1 - a z^-1)(1 - z^-1) + z^-(D+1) (b1 + b2 z^-1) (Kp + Ki ts - Kp z^-1)``.
    """
    pl, ctl = rig.plant, rig.controller
    a = math.exp(-ctl.ts / pl.nu_o)
    D, w1 = pl.transport(ctl.ts)
    kp, kits = ctl.gains
    den = np.convolve([1.0, -a], [1.0, -1.0])  # (np.polymul would drop leading zeros)
    out = []
    for g in rig.current_sensor.G / rig.estimates.G_star:
        b = pl.Ko * (1.0 - a) * g
        num = np.r_[np.zeros(D + 1), b * (1.0 - w1), b * w1]
        loop = np.convolve(num, [kp + kits, -kp])
        char = np.zeros(max(den.size, loop.size))
        char[: den.size] += den
        char[: loop.size] += loop
        out.append(np.roots(np.trim_zeros(char, "b")))
    return np.array(out)


def check_loop_stable(rig: Rig) -> float:
    """Raise ValueError if a current loop is unstable; return the largest pole radius."""
    rad = float(np.max(np.abs(loop_poles(rig))))
    if not rad < 1.0:
        kp, kits = rig.controller.gains
        raise ValueError(
            f"current controller: the PI gains (Kp = {kp:.4g} duty/A, Ki ts = {kits:.4g}) "
            f"make the current loop unstable on this plant (largest closed-loop pole "
            f"|z| = {rad:.4f} >= 1; eqs 7.1-7.7)"
        )
    return rad


def _check_rig_motor(motor: Motor, rig: Rig) -> None:
    if not isinstance(motor, Motor):
        raise ValueError("motor must be a sim.motor.Motor")
    if not isinstance(rig, Rig):
        raise ValueError("rig must be a sim.rig.Rig")
    if motor.n_enc != rig.encoder.n_enc:
        raise ValueError(
            f"motor tables have {motor.n_enc} encoder states but the rig's encoder has "
            f"{rig.encoder.n_enc}"
        )
    check_loop_stable(rig)


def _check_revs(revs) -> int:
    if isinstance(revs, bool) or int(revs) != revs or revs < 1:
        raise ValueError(f"revs must be a positive integer, got {revs!r}")
    return int(revs)


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or int(seed) != seed or not 0 <= seed < 2**53:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed)


def _check_speed(f_hz: float) -> None:
    if not (math.isfinite(f_hz) and f_hz > 0):
        raise ValueError(f"speed must be positive, got {f_hz!r} Hz")
    if f_hz > F_HZ_MAX:
        raise ValueError(f"speed {f_hz} Hz is above the rig's limit of {F_HZ_MAX} Hz")


def reference_counts(I_ref: np.ndarray, rig: Rig, n_enc: int) -> np.ndarray:
    """Reference table converted to ADC counts off-line (§6.4.3): ``i / w* + o*``."""
    I_ref = np.asarray(I_ref, dtype=float)
    if I_ref.shape != (n_enc, 3):
        raise ValueError(f"I_ref must have shape ({n_enc}, 3), got {I_ref.shape}")
    if not np.all(np.isfinite(I_ref)):
        raise ValueError("I_ref: the reference current table has NaN or infinite values")
    est = rig.estimates
    n = np.rint(I_ref * est.G_star + est.o_star)
    lo, hi = 0, rig.current_sensor.n_max
    if n.min() < lo or n.max() > hi:
        i_lo = (lo - est.o_star) / est.G_star
        i_hi = (hi - est.o_star) / est.G_star
        raise ValueError(
            f"I_ref: the reference current ({I_ref.min():.1f} .. {I_ref.max():.1f} A) is "
            f"outside the current sensor's ADC range ({i_lo:.1f} .. {i_hi:.1f} A)"
        )
    return n.astype(np.int64)


# ----------------------------------------------------------------------------------------
# Parameter vectors


def _resonator(rig: Rig) -> np.ndarray:
    from scipy.linalg import expm

    ts = rig.controller.ts
    tsn = rig.torque_sensor
    wn = 2.0 * math.pi * tsn.f_n
    M = np.zeros((3, 3))
    M[0, 1] = 1.0
    M[1, 0] = -(wn**2)
    M[1, 1] = -2.0 * tsn.zeta * wn
    M[1, 2] = wn**2
    E = expm(M * ts)  # exact ZOH discretisation of the housing mode (appendix B.2)
    return np.array([E[0, 0], E[0, 1], E[1, 0], E[1, 1], E[0, 2], E[1, 2]])


def _tables(motor: Motor) -> tuple[np.ndarray, ...]:
    K = np.ascontiguousarray(motor.K, dtype=float)
    cog = np.ascontiguousarray(motor.tau_cog, dtype=float)
    dK = np.roll(K, -1, axis=0) - K
    dcog = np.roll(cog, -1) - cog
    return K, dK, cog, dcog


def _base_params(rig: Rig) -> np.ndarray:
    pl, ctl, cs, est = rig.plant, rig.controller, rig.current_sensor, rig.estimates
    tsn, mech, drv, daq = rig.torque_sensor, rig.mechanics, rig.drive, rig.daq
    ts = ctl.ts
    p = np.zeros(kn.NP)
    p[kn.TS] = ts
    p[kn.A_PL] = math.exp(-ts / pl.nu_o)  # eq. 7.3
    p[kn.KO] = pl.Ko  # eq. 7.1
    p[kn.DELAY], p[kn.W1] = pl.transport(ts)  # eq. 7.2
    p[kn.VBUS] = pl.V_bus
    p[kn.DEAD] = 2.0 * pl.t_dead * ctl.f_s + 2.0 * pl.V_drop / pl.V_bus
    p[kn.I_DZ] = pl.i_dz
    p[kn.DMAX] = pl.duty_max
    p[kn.FIXED] = 1.0 if ctl.fixed_point else 0.0
    p[kn.KP] = ctl.Kp
    p[kn.KITS] = ctl.Kp * ts / ctl.Ti
    p[kn.KP_DSP] = ctl.Kp_dsp
    p[kn.KI_DSP] = ctl.Ki_dsp
    p[kn.QSHIFT] = ctl.i_shift - ctl.p_shift
    pwm_s = 24
    p[kn.PWM_M] = round(ctl.pwm_bias * 2.0**pwm_s / (2.0**ctl.i_shift * est.G_star))
    p[kn.PWM_S] = pwm_s
    p[kn.BIAS] = ctl.pwm_bias
    p[kn.W_STAR] = est.w_star
    p[kn.O_STAR] = est.o_star
    p[kn.ADC_MAX] = cs.n_max
    p[kn.ADC_NOISE] = cs.noise
    p[kn.G0 : kn.G0 + 3] = cs.G
    p[kn.O0 : kn.O0 + 3] = cs.o
    p[kn.JINV] = 1.0 / mech.J
    p[kn.TC] = mech.T_c
    p[kn.BV] = mech.b
    p[kn.DJINV] = 1.0 / drv.J_d
    p[kn.DB] = drv.B_d
    p[kn.DK] = drv.K_belt
    p[kn.DC] = drv.C_belt
    p[kn.RES : kn.RES + 6] = _resonator(rig)
    p[kn.HPA] = 1.0 - math.exp(-ts / tsn.tau_hp)
    p[kn.TGV] = tsn.gain_V
    p[kn.USTAR] = est.u_star
    p[kn.TNOISE] = tsn.noise / est.u_star
    p[kn.TLSB] = tsn.V_lsb
    p[kn.VNOISE] = daq.v_noise
    p[kn.VLSB] = daq.v_lsb
    p[kn.SPR] = rig.encoder.n_enc / (2.0 * math.pi)
    p[kn.KCOG] = rig.load_cogging.kappa / rig.load_cogging.T_ref
    return p


def _acc_for_duty(rig: Rig, d0: np.ndarray) -> np.ndarray:
    """Integrator contents that output duty d0 with zero error."""
    ctl = rig.controller
    if ctl.fixed_point:
        return np.round(d0 * 2.0**ctl.i_shift * rig.estimates.G_star)
    return d0.copy()


def _window(p: np.ndarray, n: int, n_settle: int, revs: int, t_total: float, ts: float) -> None:
    slog0 = n * math.ceil((n_settle + 1) / n)
    p[kn.SLOG0] = slog0
    p[kn.X0] = slog0 - n_settle + 0.5
    p[kn.NLOG] = revs * n
    p[kn.NMAX] = int(1.5 * t_total / ts) + 20000


def _powered_params(
    motor: Motor,
    ref_c: np.ndarray,
    op: OperatingPoint,
    rig: Rig,
    revs: int,
    seed: int,
    base: np.ndarray,
    tables: tuple,
) -> tuple[np.ndarray, float, float]:
    K, dK, cog, dcog = tables
    n = motor.n_enc
    cs, pl, mech, tsn = rig.current_sensor, rig.plant, rig.mechanics, rig.torque_sensor
    _check_speed(op.f_hz)
    w_set = op.omega
    t_max = rig.max_torque(op.f_hz)
    fric_set = mech.friction(w_set)
    if op.tau_ref > t_max:
        raise ValueError(
            f"the brake cannot hold {op.tau_ref:g} Nm at {op.f_hz:g} Hz: at full strength "
            f"its torque there plus friction is {t_max:.3f} Nm (eq. B.1, §7.3)"
        )
    if op.tau_ref <= fric_set:
        raise ValueError(
            f"the torque set-point {op.tau_ref:g} Nm does not exceed the bearing friction "
            f"at {op.f_hz:g} Hz ({fric_set:.3f} Nm): the brake cannot set that speed"
        )
    strength = (op.tau_ref - fric_set) / (rig.brake.c * w_set)  # eq. B.1
    cb = strength * rig.brake.c
    # steady state from the true currents the sensor chains make of the reference
    i_tab = (ref_c - cs.o) / cs.G  # alpha i_ref + beta, eqs 5.1-5.2
    tau_mean = float(np.mean(np.sum(K * i_tab, axis=1) + cog))
    w0 = (tau_mean - mech.T_c) / (cb + mech.b)
    if not w0 > 0.0:
        raise ValueError(
            f"the motor's mean torque ({tau_mean:.3f} Nm) cannot overcome the bearing "
            "friction: the rotor would not turn"
        )
    _check_speed(w0 / (2 * math.pi))
    ts = rig.controller.ts
    t_mech = mech.J / (cb + mech.b)
    t_settle = 4.0 * t_mech + 5.0 / (tsn.zeta * 2 * math.pi * tsn.f_n) + 0.005
    n_settle = math.ceil(t_settle * w0 * base[kn.SPR]) + 2
    p = base.copy()
    _window(p, n, n_settle, revs, t_settle + revs * 2 * math.pi / w0, ts)
    s0 = int(math.floor(p[kn.X0])) % n
    i0 = i_tab[s0]
    k0 = K[s0] + 0.5 * dK[s0]
    d0 = i0 / pl.Ko + k0 * w0 / pl.V_bus + p[kn.DEAD] * np.clip(i0 / pl.i_dz, -1, 1)
    fric0 = mech.friction(w0)
    p[kn.CBRAKE] = cb
    p[kn.LOOP] = kn.LOOP_CLOSED
    p[kn.MECH] = kn.MECH_FREE
    p[kn.W0] = w0
    p[kn.I0 : kn.I0 + 3] = i0
    p[kn.ACC0 : kn.ACC0 + 3] = _acc_for_duty(rig, d0)
    p[kn.D0 : kn.D0 + 3] = d0
    p[kn.Y0] = float(k0 @ i0 + cog[s0] + 0.5 * dcog[s0]) - fric0
    p[kn.YD0] = 0.0
    p[kn.HP0] = tau_mean - fric0
    p[kn.SEED] = seed
    return p, strength, w0


def _allocate(n_ops: int, n_log: int, n_trace: int):
    logs = np.zeros((n_ops, n_log, kn.NF))
    traces = np.zeros((n_ops, n_trace, kn.NT))
    stats = np.zeros((n_ops, kn.NS))
    return logs, traces, stats


def _simulate(prm, refs, tables, inj, logs, traces, stats, parallel: bool) -> None:
    K, dK, cog, dcog = tables
    fn = kn.simulate_batch_parallel if parallel else kn.simulate_batch
    fn(
        np.ascontiguousarray(prm),
        np.ascontiguousarray(refs),
        K,
        dK,
        cog,
        dcog,
        np.ascontiguousarray(inj, dtype=float),
        logs,
        traces,
        stats,
    )


def _trace(tr: np.ndarray, ts: float) -> Trace:
    return Trace(
        t=np.arange(tr.shape[0]) * ts,
        i_true=tr[:, kn.T_I_TRUE : kn.T_I_TRUE + 3],
        i_fb=tr[:, kn.T_I_FB : kn.T_I_FB + 3],
        duty=tr[:, kn.T_DUTY : kn.T_DUTY + 3],
        omega=tr[:, kn.T_OMEGA],
        tau_sens=tr[:, kn.T_TAU_SENS],
        tau_h=tr[:, kn.T_TAU_H],
    )


def _result(log, st, revs, n, *, op, mode, strength, w0, seed, trace) -> RigRun:
    if st[kn.S_DONE] != 1.0:
        raise RuntimeError(
            f"rig run did not complete its {revs} revolution(s) ({int(st[kn.S_LOGGED])} of "
            f"{revs * n} states logged in {int(st[kn.S_SAMPLES])} samples): the rotor "
            "slowed down or stalled"
        )
    L = log.reshape(revs, n, kn.NF)

    def three(f: int) -> np.ndarray:
        return L[:, :, f : f + 3]

    return RigRun(
        op=op,
        mode=mode,
        t=L[:, :, kn.F_T],
        omega=L[:, :, kn.F_OMEGA],
        tau_meas=L[:, :, kn.F_TAU_MEAS],
        tau_true=L[:, :, kn.F_TAU_TRUE],
        i_ref=three(kn.F_I_REF),
        i_fb=three(kn.F_I_FB),
        i_true=three(kn.F_I_TRUE),
        duty=three(kn.F_DUTY),
        v=three(kn.F_V),
        strength=float(strength),
        omega_settle=float(w0),
        n_samples=int(st[kn.S_SAMPLES]),
        duty_max=float(st[kn.S_DUTY_MAX]),
        n_saturated=int(st[kn.S_SATURATED]),
        energy_emf=float(st[kn.S_E_EMF]),
        energy_mech=float(st[kn.S_E_MECH]),
        seed=int(seed),
        trace=trace,
    )


# ----------------------------------------------------------------------------------------
# Public entry points


def run_many(
    motor: Motor,
    I_refs: Sequence[np.ndarray] | np.ndarray,
    ops: Sequence[OperatingPoint],
    rig: Rig | None = None,
    *,
    revs: int = 2,
    seeds: int | Sequence[int] = 0,
    parallel: bool = False,
) -> list[RigRun]:
    """Run many operating points in one compiled call.

    Parameters
    ----------
    motor : Motor
        The true motor (back EMF and cogging tables indexed by encoder state).
    I_refs : sequence of ndarray (n_enc, 3), or ndarray (n_ops, n_enc, 3)
        Reference current tables (A), as the methods produce them.
    ops : sequence of OperatingPoint
    rig : Rig, optional
        Default :func:`cdu_rig`.
    revs : int
        Revolutions logged per operating point.
    seeds : int or sequence of int
        One seed per point, or a base seed (point k gets ``seeds + k``).
    parallel : bool
        Spread the points over the cores.

    Returns
    -------
    list of RigRun
    """
    rig = cdu_rig() if rig is None else rig
    _check_rig_motor(motor, rig)
    revs = _check_revs(revs)
    ops = list(ops)
    if not ops:
        raise ValueError("ops: at least one operating point is needed")
    for o in ops:
        if not isinstance(o, OperatingPoint):
            raise ValueError(f"ops must be OperatingPoint objects, got {type(o).__name__}")
    I_list = list(I_refs) if not isinstance(I_refs, np.ndarray) or I_refs.ndim == 3 else [I_refs]
    if len(I_list) != len(ops):
        raise ValueError(f"{len(I_list)} reference tables for {len(ops)} operating points")
    if isinstance(seeds, int | np.integer) and not isinstance(seeds, bool):
        seed_list = [_check_seed(seeds) + k for k in range(len(ops))]
    else:
        seed_list = [_check_seed(s) for s in seeds]
        if len(seed_list) != len(ops):
            raise ValueError(f"{len(seed_list)} seeds for {len(ops)} operating points")
    n = motor.n_enc
    tables = _tables(motor)
    base = _base_params(rig)
    refs = np.stack([reference_counts(I, rig, n) for I in I_list])
    prm, extra = [], []
    for ref_c, op, seed in zip(refs, ops, seed_list, strict=True):
        p, strength, w0 = _powered_params(motor, ref_c, op, rig, revs, seed, base, tables)
        prm.append(p)
        extra.append((strength, w0))
    logs, traces, stats = _allocate(len(ops), revs * n, 0)
    _simulate(np.stack(prm), refs, tables, np.zeros((0, 3)), logs, traces, stats, parallel)
    return [
        _result(
            logs[k],
            stats[k],
            revs,
            n,
            op=ops[k],
            mode="powered",
            strength=extra[k][0],
            w0=extra[k][1],
            seed=seed_list[k],
            trace=None,
        )
        for k in range(len(ops))
    ]


def run(
    motor: Motor,
    I_ref: np.ndarray,
    op: OperatingPoint,
    rig: Rig | None = None,
    *,
    revs: int = 2,
    seed: int = 0,
    trace: bool = False,
) -> RigRun:
    """Run one operating point on the rig and return its position-based logs.

    Parameters
    ----------
    motor : Motor
        The true motor.
    I_ref : ndarray (n_enc, 3)
        Reference current table (A).
    op : OperatingPoint
        Torque set-point and speed; the brake strength is derived (eq. B.1).
    rig : Rig, optional
        Default :func:`cdu_rig`.
    revs : int
        Logged revolutions.
    seed : int
        Seed of the noise sources.
    trace : bool
        Also return the 100 kHz trace of the whole run (memory grows with the run).
    """
    if not trace:
        return run_many(motor, [I_ref], [op], rig, revs=revs, seeds=[seed])[0]
    rig = cdu_rig() if rig is None else rig
    _check_rig_motor(motor, rig)
    revs = _check_revs(revs)
    seed = _check_seed(seed)
    n = motor.n_enc
    tables = _tables(motor)
    ref_c = reference_counts(I_ref, rig, n)
    p, strength, w0 = _powered_params(motor, ref_c, op, rig, revs, seed, _base_params(rig), tables)
    logs, traces, stats = _allocate(1, revs * n, int(p[kn.NMAX]))
    _simulate(p[None], ref_c[None], tables, np.zeros((0, 3)), logs, traces, stats, False)
    ns = int(stats[0, kn.S_SAMPLES])
    tr = _trace(traces[0, :ns], rig.controller.ts)
    return _result(
        logs[0],
        stats[0],
        revs,
        n,
        op=op,
        mode="powered",
        strength=strength,
        w0=w0,
        seed=seed,
        trace=tr,
    )


def run_method(
    motor: Motor,
    method: str,
    op: OperatingPoint,
    rig: Rig | None = None,
    *,
    star: bool = False,
    estimate: Motor | None = None,
    revs: int = 2,
    seed: int = 0,
    **options,
) -> RigRun:
    """Compute a method's reference on the estimate (default: the motor) and run it.

    FDM uses ``L = 9`` (§7.4.2) unless told otherwise.
    """
    est = motor if estimate is None else estimate
    if str(method).lower().rstrip("*") == "fdm":
        options = {**RIG_FDM_OPTIONS, **options}
    I_ref = reference_current(est, method, op.tau_ref, star=star, **options)
    return run(motor, I_ref, op, rig, revs=revs, seed=seed)


def run_open_circuit(
    motor: Motor,
    f_hz: float | Sequence[float],
    rig: Rig | None = None,
    *,
    revs: int = 2,
    seed: int = 0,
    parallel: bool = False,
) -> list[RigRun]:
    """Turn the unpowered motor with the external drive and log it (§7.1.1, §7.4.3).

    The bridge is off (no current), the brake at zero strength; the DC motor drives the
    rotor through the belt at ``f_hz``. The logs hold the measured phase voltages (the
    back EMF, ``v``) and the measured reaction torque (the cogging, ``tau_meas``).
    One run per speed, all in one compiled call.
    """
    rig = cdu_rig() if rig is None else rig
    _check_rig_motor(motor, rig)
    revs = _check_revs(revs)
    seed = _check_seed(seed)
    speeds = [float(f_hz)] if np.ndim(f_hz) == 0 else [float(f) for f in f_hz]
    if not speeds:
        raise ValueError("f_hz: at least one speed is needed")
    for f in speeds:
        _check_speed(f)
    n = motor.n_enc
    tables = _tables(motor)
    base = _base_params(rig)
    mech, drv, tsn = rig.mechanics, rig.drive, rig.torque_sensor
    J, Jd, Kb, Cb, Bd = mech.J, drv.J_d, drv.K_belt, drv.C_belt, drv.B_d
    A = np.array(
        [
            [-(mech.b + Cb) / J, Cb / J, Kb / J],
            [Cb / Jd, -(Bd + Cb) / Jd, -Kb / Jd],
            [-1.0, 1.0, 0.0],
        ]
    )
    decay = float(np.min(-np.linalg.eigvals(A).real))
    t_settle = 5.0 / decay + 5.0 / (tsn.zeta * 2 * math.pi * tsn.f_n)
    prm = []
    ref = np.full((n, 3), int(round(rig.estimates.o_star)), dtype=np.int64)
    for k, f in enumerate(speeds):
        w_set = 2.0 * math.pi * f
        w0 = (Bd * w_set - mech.T_c) / (Bd + mech.b)
        if not w0 > 0:
            raise ValueError(f"the external drive cannot turn the rotor at {f} Hz")
        p = base.copy()
        n_settle = math.ceil(t_settle * w0 * p[kn.SPR]) + 2
        _window(p, n, n_settle, revs, t_settle + revs / f, rig.controller.ts)
        s0 = int(math.floor(p[kn.X0])) % n
        fric0 = mech.friction(w0)
        p[kn.LOOP] = kn.LOOP_OFF
        p[kn.MECH] = kn.MECH_DRIVE
        p[kn.CBRAKE] = 0.0
        p[kn.W0] = w0
        p[kn.WD0] = w0
        p[kn.DWSET] = w_set
        p[kn.PHI0] = fric0 / Kb
        p[kn.Y0] = float(tables[2][s0]) - fric0
        p[kn.HP0] = -fric0
        p[kn.SEED] = seed + k
        prm.append(p)
    refs = np.broadcast_to(ref, (len(speeds), n, 3))
    logs, traces, stats = _allocate(len(speeds), revs * n, 0)
    _simulate(np.stack(prm), refs, tables, np.zeros((0, 3)), logs, traces, stats, parallel)
    return [
        _result(
            logs[k],
            stats[k],
            revs,
            n,
            op=None,
            mode="open-circuit",
            strength=0.0,
            w0=prm[k][kn.W0],
            seed=seed + k,
            trace=None,
        )
        for k in range(len(speeds))
    ]


def run_locked(
    rig: Rig | None = None,
    *,
    n_samples: int,
    motor: Motor | None = None,
    enc: int = 0,
    duty: np.ndarray | None = None,
    i_dc: float | Sequence[float] | None = None,
    seed: int = 0,
) -> Trace:
    """Current-loop test with the rotor locked (§6.3.1, §7.2), from rest (zero current).

    Either ``duty`` (open loop: the duty command of each sample, shape (n,) or (n, 3),
    as in the plant identification of §7.2.1) or ``i_dc`` (closed loop on a constant
    reference current per phase, A). Returns the 100 kHz trace.
    """
    rig = cdu_rig() if rig is None else rig
    if not isinstance(rig, Rig):
        raise ValueError("rig must be a sim.rig.Rig")
    if isinstance(n_samples, bool) or int(n_samples) != n_samples or n_samples < 1:
        raise ValueError(f"n_samples must be a positive integer, got {n_samples!r}")
    n_samples = int(n_samples)
    seed = _check_seed(seed)
    n = rig.encoder.n_enc
    if motor is None:
        motor = Motor(P=1, K=np.zeros((n, 3)))
    elif motor.n_enc != n:
        raise ValueError(f"motor has {motor.n_enc} encoder states, the rig's encoder {n}")
    if not (isinstance(enc, int | np.integer) and 0 <= enc < n):
        raise ValueError(f"enc must be an encoder state in 0..{n - 1}, got {enc!r}")
    if (duty is None) == (i_dc is None):
        raise ValueError("give exactly one of duty (open loop) and i_dc (closed loop)")
    p = _base_params(rig)
    p[kn.MECH] = kn.MECH_LOCKED
    p[kn.X0] = enc + 0.5
    p[kn.NLOG] = 0
    p[kn.NMAX] = n_samples
    p[kn.SEED] = seed
    if duty is not None:
        inj = np.asarray(duty, dtype=float)
        if inj.ndim == 1:
            inj = np.repeat(inj[:, None], 3, axis=1)
        if inj.ndim != 2 or inj.shape[1] != 3 or inj.shape[0] < 1:
            raise ValueError(f"duty must have shape (n,) or (n, 3), got {np.shape(duty)}")
        if not np.all(np.isfinite(inj)):
            raise ValueError("duty has NaN or infinite values")
        p[kn.LOOP] = kn.LOOP_OPEN
        ref = np.full((n, 3), int(round(rig.estimates.o_star)), dtype=np.int64)
    else:
        check_loop_stable(rig)
        i3 = np.broadcast_to(np.asarray(i_dc, dtype=float), (3,))
        ref = reference_counts(np.tile(i3, (n, 1)), rig, n)
        p[kn.LOOP] = kn.LOOP_CLOSED
        inj = np.zeros((0, 3))
    tables = _tables(motor)
    logs, traces, stats = _allocate(1, 0, n_samples)
    _simulate(p[None], ref[None], tables, inj, logs, traces, stats, False)
    return _trace(traces[0], rig.controller.ts)
