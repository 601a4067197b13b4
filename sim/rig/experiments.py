"""The experiments of chapter 7 (§7.1–7.3) on the simulated rig.

Each function runs the rig the way the thesis ran the real one and returns a plain
result object (arrays for the figures, scalars for the comparison with the thesis);
``summary()`` gives the scalars as a JSON-ready dict. Figures are drawn elsewhere.

- :func:`back_emf_test` — figs 7.2–7.4, 7.10, 7.11 (external drive, §7.1.1, §7.4.2)
- :func:`cogging_test` — figs 7.12–7.16 (same runs, reaction torque, §7.4.3)
- :func:`plant_identification` — figs 7.6, 7.7 and the tuning of eqs 7.1–7.11 (§7.2)
- :func:`current_tracking` — figs 7.8, 7.9 and the duty check of §7.1.3
- :func:`torque_proportionality` — fig. 7.5 (§7.1.2)
- :func:`brake_capability` — §7.3
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

from ..memo import Memo, content_key
from ..methods import electrical_coefficients, reference_current, truncation_error
from ..motor import Motor, cdu_motor
from ..plain import plain as _plain
from ..thesis import RIG as THESIS  # the numbers the experiments are compared with
from ..thesis import SPEEDS_HZ  # the back-EMF and cogging test speeds (§7.1.1, §7.4.3)
from .params import CurrentController, Rig, cdu_rig, rig_for
from .run import OperatingPoint, run_locked, run_many, run_open_circuit
from .startup import check_rig_motor


class _Result:
    __slots__ = ()
    _scalars: tuple[str, ...] = ()  # the fields summary() reports
    _prefix: tuple[str, ...] = ()  # the THESIS keys (by first word) it is compared with

    def summary(self) -> dict:
        """The scalar results (and the thesis's values) as a JSON-ready dict."""
        out = {name: _plain(getattr(self, name)) for name in self._scalars}
        out["thesis"] = {k: v for k, v in THESIS.items() if k.split("_")[0] in self._prefix}
        return out

    def to_dict(self) -> dict:
        """Every field, arrays as lists."""
        return {f.name: _plain(getattr(self, f.name)) for f in fields(self)}


def _defaults(motor: Motor | None, rig: Rig | None) -> tuple[Motor, Rig]:
    motor = cdu_motor() if motor is None else motor
    return motor, (rig_for(motor) if rig is None else rig)


# ----------------------------------------------------------------------------------------
# Open-circuit tests: back EMF and dynamic cogging (§7.1.1, §7.4.2, §7.4.3)


@dataclass(frozen=True, kw_only=True, slots=True)
class BackEmfResult(_Result):
    """Back EMF measured with the external drive (figs 7.2–7.4, 7.10, 7.11).

    Parameters
    ----------
    speeds_hz : ndarray (n_speeds,)
        Drive speeds.
    v_raw : ndarray (n_speeds, n_enc, 3)
        Raw back EMF of the first logged revolution per speed (V), fig. 7.2.
    k_speed : ndarray (n_speeds, n_enc, 3)
        Normalised back EMF per speed, ``v / omega_inst`` averaged over revolutions
        (V·s/rad).
    k_mean : ndarray (n_enc, 3)
        Average over the speeds (fig. 7.3).
    error_pct : ndarray (n_speeds, n_enc, 3)
        ``100 (k_speed - k_mean) / max|k_mean|`` (fig. 7.4).
    max_error_pct : float
        Largest error between speeds (thesis: below 0.2 %).
    speed_ripple_pct : float
        Peak-to-peak speed ripple at the lowest speed in % of its mean (cogging, §7.1.1).
    orders : ndarray
        Electrical harmonic orders 0..20.
    harmonics : ndarray (21, 3)
        Harmonic magnitudes relative to each phase's fundamental (fig. 7.10).
    truncation_pct : ndarray (21, 3)
        RMS error of cutting the series after each order, % of RMS (fig. 7.11).
    truncation_at_9_pct : float
        Largest over phases at the 9th (thesis: about 0.2 %).
    k_true_error_pct : float
        Largest deviation of ``k_mean`` from the true table, % of its peak.
    """

    speeds_hz: np.ndarray
    v_raw: np.ndarray
    k_speed: np.ndarray
    k_mean: np.ndarray
    error_pct: np.ndarray
    max_error_pct: float
    speed_ripple_pct: float
    orders: np.ndarray
    harmonics: np.ndarray
    truncation_pct: np.ndarray
    truncation_at_9_pct: float
    k_true_error_pct: float

    _scalars = ("max_error_pct", "truncation_at_9_pct", "speed_ripple_pct", "k_true_error_pct")
    _prefix = ("back",)


@dataclass(frozen=True, kw_only=True, slots=True)
class CoggingResult(_Result):
    """Cogging torque measured dynamically with the motor unpowered (figs 7.12–7.16).

    Parameters
    ----------
    speeds_hz : ndarray (n_speeds,)
    tau_speed : ndarray (n_speeds, n_enc)
        Measured reaction torque per speed, averaged over revolutions, mean removed (Nm).
    tau_mean : ndarray (n_enc,)
        Average over speeds (figs 7.12, 7.13).
    error_pct : ndarray (n_speeds, n_enc)
        ``100 (tau_speed - tau_mean) / max|tau_mean|`` (figs 7.14, 7.15).
    max_error_pct : float
        Largest spread between speeds (thesis: at most 2.5 %).
    orders : ndarray
        Electrical orders 0..30.
    harmonics : ndarray
        Magnitudes relative to the largest (fig. 7.16).
    dominant_order : int
        The largest harmonic (thesis: the 6th, 48 slots / 8 pole pairs).
    gain_vs_true : float
        Least-squares ratio of the measured to the true cogging (the torque sensor's
        overall gain, which §7.5.1 finds to be about 0.8).
    """

    speeds_hz: np.ndarray
    tau_speed: np.ndarray
    tau_mean: np.ndarray
    error_pct: np.ndarray
    max_error_pct: float
    orders: np.ndarray
    harmonics: np.ndarray
    dominant_order: int
    gain_vs_true: float

    _scalars = ("max_error_pct", "dominant_order", "gain_vs_true")
    _prefix = ("cogging",)


def open_circuit_tests(
    motor: Motor | None = None,
    rig: Rig | None = None,
    *,
    speeds_hz: Sequence[float] = SPEEDS_HZ,
    revs: int = 3,
    seed: int = 0,
) -> tuple[BackEmfResult, CoggingResult]:
    """Turn the unpowered motor at each speed and analyse back EMF and cogging.

    As on the rig (§7.4.3) both come from the same runs: the phase voltages give the
    back EMF, the reaction torque sensor the cogging torque. With the bridge off the
    current chain takes no part, so a process runs the test once per motor and rig apart
    from the chain (:func:`_open_circuit_key`; a tolerance study's rigs share it) and
    gives each call its own copy of the result.
    """
    motor, rig = _defaults(motor, rig)
    speeds = np.asarray(speeds_hz, dtype=float)
    if speeds.ndim != 1 or speeds.size < 2:
        raise ValueError("speeds_hz: at least two speeds are needed to compare them")
    check_rig_motor(motor, rig)  # the chain's own check (its loops), cached or not
    key = _open_circuit_key(motor, rig, speeds, revs, seed)
    res = _OPEN_CIRCUIT.get(key, lambda: _open_circuit_analysis(motor, rig, speeds, revs, seed))
    return copy.deepcopy(res)  # the caller's own arrays


_OPEN_CIRCUIT: Memo[tuple[BackEmfResult, CoggingResult]] = Memo("open_circuit_tests", 4)
_CHAIN_ERRORS = frozenset({"e_lem", "e_div", "e_adc", "V_os", "n_os"})


def _open_circuit_key(motor: Motor, rig: Rig, speeds: np.ndarray, revs, seed) -> bytes:
    """What an open-circuit test's result depends on, bit for bit.

    The bridge is off, so no current flows (the kernel never advances the winding, the
    ADCs or their noise streams without power): the current chain's part errors and the
    winding's gain ``Ko`` leave the phase voltages, the speed and the reaction torque the
    analysis reads untouched (only the unused ``i_fb`` log shows the chain's offset).
    They are left out, so every rig of a tolerance study (:mod:`sim.campaign.tolerance`)
    shares one test; everything else of the motor and the rig is in the key.
    """
    cs = rig.current_sensor
    parts = tuple(
        (f.name, getattr(rig, f.name))
        for f in fields(rig)
        if f.name not in ("plant", "current_sensor", "name")
    )
    plant = tuple((f.name, getattr(rig.plant, f.name)) for f in fields(rig.plant) if f.name != "Ko")
    sensor = tuple((f.name, getattr(cs, f.name)) for f in fields(cs) if f.name not in _CHAIN_ERRORS)
    return content_key(motor.P, motor.K, motor.tau_cog, parts, plant, sensor, speeds, revs, seed)


def _open_circuit_analysis(
    motor: Motor, rig: Rig, speeds: np.ndarray, revs: int, seed: int
) -> tuple[BackEmfResult, CoggingResult]:
    """The runs and the analysis of :func:`open_circuit_tests`."""
    runs = run_open_circuit(motor, speeds, rig, revs=revs, seed=seed)
    P = motor.P
    # back EMF: normalise by the instantaneous velocity (§7.1.1)
    k_speed = np.stack([(r.v / r.omega_measured()[:, :, None]).mean(axis=0) for r in runs])
    k_mean = k_speed.mean(axis=0)
    peak = np.max(np.abs(k_mean), axis=0)
    err = 100.0 * (k_speed - k_mean) / peak
    w = runs[0].omega_measured()
    ripple = 100.0 * float((w.max() - w.min()) / w.mean())
    orders = np.arange(21)
    c = np.abs(electrical_coefficients(k_mean, P))[: orders.size]
    harm = c / c[1]
    trunc = np.array(
        [[100.0 * truncation_error(k_mean[:, p], P, L) for p in range(3)] for L in orders]
    )
    k_err = 100.0 * float(np.max(np.abs(k_mean - motor.K)) / np.max(np.abs(motor.K)))
    emf = BackEmfResult(
        speeds_hz=speeds,
        v_raw=np.stack([r.v[0] for r in runs]),
        k_speed=k_speed,
        k_mean=k_mean,
        error_pct=err,
        max_error_pct=float(np.max(np.abs(err))),
        speed_ripple_pct=ripple,
        orders=orders,
        harmonics=harm,
        truncation_pct=trunc,
        truncation_at_9_pct=float(np.max(trunc[9])),
        k_true_error_pct=k_err,
    )
    # cogging: the reaction torque, dynamic only (§6.5.2), averaged per position
    tau_speed = np.stack([r.tau_meas.mean(axis=0) for r in runs])
    tau_speed = tau_speed - tau_speed.mean(axis=1, keepdims=True)
    tau_mean = tau_speed.mean(axis=0)
    cerr = 100.0 * (tau_speed - tau_mean) / np.max(np.abs(tau_mean))
    corders = np.arange(31)
    cc = np.abs(electrical_coefficients(tau_mean, P))[: corders.size]
    cc[0] = 0.0  # the zero harmonic is not measured (§7.4.3)
    true = motor.tau_cog - motor.tau_cog.mean()
    gain = float(np.dot(tau_mean, true) / np.dot(true, true)) if np.any(true) else float("nan")
    cog = CoggingResult(
        speeds_hz=speeds,
        tau_speed=tau_speed,
        tau_mean=tau_mean,
        error_pct=cerr,
        max_error_pct=float(np.max(np.abs(cerr))),
        orders=corders,
        harmonics=cc / cc.max(),
        dominant_order=int(np.argmax(cc)),
        gain_vs_true=gain,
    )
    return emf, cog


def back_emf_test(motor=None, rig=None, **kw) -> BackEmfResult:
    """Back-EMF measurement over 0.5–1.0 Hz (figs 7.2–7.4, 7.10, 7.11)."""
    return open_circuit_tests(motor, rig, **kw)[0]


def cogging_test(motor=None, rig=None, **kw) -> CoggingResult:
    """Dynamic cogging measurement with the motor unpowered (figs 7.12–7.16)."""
    return open_circuit_tests(motor, rig, **kw)[1]


# ----------------------------------------------------------------------------------------
# Current controller (§7.2)


@dataclass(frozen=True, kw_only=True, slots=True)
class PlantIdResult(_Result):
    """Plant identification, step response and tuning (figs 7.6, 7.7; eqs 7.1–7.11).

    Parameters
    ----------
    f_hz : ndarray
        Frequencies of the estimate (Hz).
    H : ndarray (complex)
        Frequency response duty → current (A per unit duty), ``Pxy / Pxx`` as MATLAB's
        tfestimate (Welch's method).
    coherence : ndarray
        Magnitude-squared coherence.
    Ko, nu_o, tau_o : float
        First-order-plus-delay fit: gain (A), 63 % rise time and delay (s).
    delay_samples : float
        ``tau_o`` in control samples.
    delay_int : int
        The best of the whole-sample delays 0..5 (the thesis's "approx (nT delay)").
    phase_rms_deg : ndarray
        RMS phase misfit of the fit with each whole-sample delay (degrees).
    t_step : ndarray
        Time of the step responses (s).
    i_step_model : ndarray
        Step response of the identified model to a unit duty (A), fig. 7.7.
    i_step_rig : ndarray
        The rig's own response to a duty step, scaled to unit duty (A).
    rise_time_63 : float
        63 % rise time read from the model's step response after the delay (s).
    Kp, Ti : float
        Ziegler–Nichols PI from the identified numbers (eqs 7.4–7.7).
    Kp_dsp, Ki_dsp : int
        Its fixed-point form (eqs 7.8–7.11).
    """

    f_hz: np.ndarray
    H: np.ndarray
    coherence: np.ndarray
    Ko: float
    nu_o: float
    tau_o: float
    delay_samples: float
    delay_int: int
    phase_rms_deg: np.ndarray
    t_step: np.ndarray
    i_step_model: np.ndarray
    i_step_rig: np.ndarray
    rise_time_63: float
    Kp: float
    Ti: float
    Kp_dsp: int
    Ki_dsp: int

    _scalars = (
        "Ko",
        "nu_o",
        "tau_o",
        "delay_samples",
        "delay_int",
        "rise_time_63",
        "Kp",
        "Ti",
        "Kp_dsp",
        "Ki_dsp",
    )
    _prefix = ("plant", "Kp", "Ti", "Ki")

    def to_dict(self) -> dict:
        d = _Result.to_dict(self)
        d["H"] = {"re": self.H.real.tolist(), "im": self.H.imag.tolist()}
        return d


def _fopdt(f: np.ndarray, K: float, nu: float, tau: float) -> np.ndarray:
    s = 2j * np.pi * f
    return K * np.exp(-s * tau) / (1.0 + s * nu)  # eqs 7.1-7.3


def plant_identification(
    rig: Rig | None = None,
    *,
    n_samples: int = 2**18,
    duty_bias: float = 0.3,
    duty_rms: float = 0.15,
    n_skip: int = 1000,
    nperseg: int = 8192,
    f_fit_hz: float = 5e3,
    phase: int = 0,
    seed: int = 0,
) -> PlantIdResult:
    """Identify the winding as the thesis did (§7.2.1) and tune the PI from it (§7.2.2).

    With the rotor locked, random duty about a bias (so the current never crosses zero
    and the dead time stays out of the way) is injected open loop and the current read
    through the ADC with the datasheet scaling. The frequency response is
    ``csd(x, y) / welch(x)`` (MATLAB's tfestimate), fitted below ``f_fit_hz`` with a
    first-order lag and a delay (eqs 7.1–7.3); the delay is also compared in whole
    samples as in fig. 7.6. The first ``n_skip`` samples, while the current rises from
    rest to its bias, are left out. Fig. 7.7 is the step response of the fitted model. The PI
    follows by Ziegler–Nichols (eqs 7.4–7.11).
    """
    from scipy.optimize import least_squares
    from scipy.signal import coherence, csd, welch

    rig = cdu_rig() if rig is None else rig
    if phase not in (0, 1, 2):
        raise ValueError(f"phase must be 0, 1 or 2, got {phase!r}")
    fs = rig.controller.f_s
    ts = 1.0 / fs
    rng = np.random.default_rng(seed)
    duty = duty_bias + duty_rms * rng.standard_normal((n_samples + n_skip, 3))
    tr = run_locked(rig, n_samples=n_samples + n_skip, duty=duty, seed=seed)
    x = duty[n_skip:, phase]  # the first n_skip samples: the current rising from rest
    y = tr.i_fb[n_skip:, phase]
    f, Pxx = welch(x, fs=fs, nperseg=nperseg)
    _, Pxy = csd(x, y, fs=fs, nperseg=nperseg)
    _, Cxy = coherence(x, y, fs=fs, nperseg=nperseg)
    H = Pxy / Pxx  # H1 estimator, eq. 5.29
    sel = (f > 0) & (f <= f_fit_hz)
    fs_, Hs = f[sel], H[sel]

    wgt = 1.0 / np.sqrt(fs_)  # uniform weight per decade, as a Bode plot reads

    def resid(q, tau=None):
        K, nu = q[0], q[1]
        t = q[2] if tau is None else tau
        e = wgt * (_fopdt(fs_, K, nu, t) - Hs) / np.abs(Hs)
        return np.r_[e.real, e.imag]

    K0 = float(np.abs(H[1]))
    fit = least_squares(resid, [K0, 1e-3, 2 * ts], bounds=([0, 1e-6, 0], [np.inf, 1.0, 20 * ts]))
    K, nu, tau = (float(v) for v in fit.x)
    rms = []
    for n_del in range(6):  # fig. 7.6: approx (no delay) ... (3T delay)
        fn = least_squares(
            lambda q, t=n_del * ts: resid(q, t), [K, nu], bounds=([0, 1e-6], [np.inf, 1.0])
        )
        dph = np.angle(_fopdt(fs_, fn.x[0], fn.x[1], n_del * ts) / Hs, deg=True)
        rms.append(float(np.sqrt(np.sum(wgt**2 * dph**2) / np.sum(wgt**2))))
    delay_int = int(np.argmin(rms))
    t = np.arange(0, 7e-3, ts)  # fig. 7.7's 7 ms
    i_model = np.where(t > tau, K * (1.0 - np.exp(-(t - tau) / nu)), 0.0)
    step = 0.5
    rig_step = run_locked(rig, n_samples=t.size, duty=np.full(t.size, step), seed=seed)
    i_rig = rig_step.i_true[:, phase] / step
    k63 = np.argmax(i_model >= (1.0 - math.exp(-1.0)) * K)
    rise = float(t[k63] - tau)
    zn = CurrentController.ziegler_nichols(Ko=K, tau_o=delay_int * ts, nu_o=nu, f_s=fs)
    return PlantIdResult(
        f_hz=f,
        H=H,
        coherence=Cxy,
        Ko=K,
        nu_o=nu,
        tau_o=tau,
        delay_samples=tau / ts,
        delay_int=delay_int,
        phase_rms_deg=np.array(rms),
        t_step=t,
        i_step_model=i_model,
        i_step_rig=i_rig,
        rise_time_63=rise,
        Kp=zn.Kp,
        Ti=zn.Ti,
        Kp_dsp=zn.Kp_dsp,
        Ki_dsp=zn.Ki_dsp,
    )


@dataclass(frozen=True, kw_only=True, slots=True)
class TrackingResult(_Result):
    """Current controller verification (figs 7.8, 7.9) and the duty check (§7.1.3).

    Parameters
    ----------
    i_ref, i_fb : ndarray (n_e, 3)
        Reference and feedback current over one electrical revolution (A), fig. 7.8.
    error_pct : ndarray (n_e, 3)
        ``100 (i_fb - i_ref) / max|i_ref|`` (fig. 7.9).
    max_error_pct : float
        Largest error (thesis: up to about 4 %).
    true_error_rms_pct : float
        RMS of the true current's error over the run, % of the reference's peak.
    grid_tau_ref, grid_f_hz : ndarray
        Operating points of the duty check.
    grid_duty_state : ndarray
        Largest duty averaged over an encoder state (the pulse width) at each point.
    grid_duty_sample : ndarray
        Largest duty of any single PWM period at each point.
    duty_max : float
        Largest state-averaged duty over the range (thesis: not above 50 %).
    n_saturated : int
        PWM periods at the duty limit over all points (the infinite-bus assumption
        holds while this is 0).
    """

    i_ref: np.ndarray
    i_fb: np.ndarray
    error_pct: np.ndarray
    max_error_pct: float
    true_error_rms_pct: float
    grid_tau_ref: np.ndarray
    grid_f_hz: np.ndarray
    grid_duty_state: np.ndarray
    grid_duty_sample: np.ndarray
    duty_max: float
    n_saturated: int

    _scalars = (
        "max_error_pct",
        "true_error_rms_pct",
        "duty_max",
        "n_saturated",
        "grid_tau_ref",
        "grid_f_hz",
        "grid_duty_state",
        "grid_duty_sample",
    )
    _prefix = ("tracking", "duty")


def current_tracking(
    motor: Motor | None = None,
    rig: Rig | None = None,
    *,
    method: str = "tdm",
    tau_ref: float = 3.0,
    f_hz: float = 0.75,
    torques: Sequence[float] = (1.0, 3.0, 5.0),
    speeds_hz: Sequence[float] = (0.5, 1.0),
    revs: int = 1,
    seed: int = 0,
) -> TrackingResult:
    """Reference vs feedback current at one operating point, and the duty over a grid.

    Fig. 7.8 shows about ±15 A, the current of about 3 Nm; the duty check runs the
    corners and middle of the thesis's operating range (1–5 Nm, 0.5–1 Hz).
    """
    motor, rig = _defaults(motor, rig)
    ops = [OperatingPoint(tau_ref=tau_ref, f_hz=f_hz)]
    ops += [OperatingPoint(tau_ref=t, f_hz=f) for t in torques for f in speeds_hz]
    I_refs = [reference_current(motor, method, o.tau_ref) for o in ops]
    runs = run_many(motor, I_refs, ops, rig, revs=revs, seeds=seed)
    r0 = runs[0]
    n_e = motor.n_enc // motor.P
    i_ref, i_fb = r0.i_ref[0, :n_e], r0.i_fb[0, :n_e]
    peak = float(np.max(np.abs(r0.i_ref)))
    err = 100.0 * (i_fb - i_ref) / peak
    true_rms = 100.0 * float(np.sqrt(np.mean((r0.i_true - r0.i_ref) ** 2))) / peak
    grid = runs[1:]
    return TrackingResult(
        i_ref=i_ref,
        i_fb=i_fb,
        error_pct=err,
        max_error_pct=float(np.max(np.abs(100.0 * (r0.i_fb - r0.i_ref) / peak))),
        true_error_rms_pct=true_rms,
        grid_tau_ref=np.array([o.tau_ref for o in ops[1:]]),
        grid_f_hz=np.array([o.f_hz for o in ops[1:]]),
        grid_duty_state=np.array([float(np.max(np.abs(r.duty))) for r in grid]),
        grid_duty_sample=np.array([r.duty_max for r in grid]),
        duty_max=float(max(np.max(np.abs(r.duty)) for r in grid)),
        n_saturated=int(sum(r.n_saturated for r in runs)),
    )


# ----------------------------------------------------------------------------------------
# Torque proportional to current (§7.1.2)

INJECTED_ORDERS = (5, 11, 19, 29, 37, 45, 53, 67, 83, 101, 123, 149, 179, 211, 251, 277)
"""Mechanical orders injected for fig. 7.5: none a multiple of 8 (no electrical harmonic,
where cogging and current imbalance live, cf. fig. 7.18), all below 140 Hz at 0.5 Hz."""


@dataclass(frozen=True, kw_only=True, slots=True)
class ProportionalityResult(_Result):
    """Measured torque harmonics against injected ones (fig. 7.5).

    Parameters
    ----------
    orders : ndarray
        Injected mechanical orders.
    scales : ndarray
        Multipliers of the injection (1..5: "the current magnitude is increased five
        times").
    x : ndarray (n_scales, n_orders)
        Size of each injected electromagnetic torque harmonic (Nm).
    y : ndarray (n_scales, n_orders)
        Size of the same harmonic in the measured torque (Nm).
    slope, intercept : float
        Least-squares line ``y = slope x + intercept`` (thesis: 0.82, -0.00047).
    residual : ndarray
        ``y - (slope x + intercept)`` (Nm).
    residual_max : float
    gain_per_scale : ndarray
        Mean ``y / x`` at each scale: constant when torque is proportional to current.
    """

    orders: np.ndarray
    scales: np.ndarray
    x: np.ndarray
    y: np.ndarray
    slope: float
    intercept: float
    residual: np.ndarray
    residual_max: float
    gain_per_scale: np.ndarray

    _scalars = ("slope", "intercept", "residual_max", "gain_per_scale")
    _prefix = ("proportionality",)


def torque_proportionality(
    motor: Motor | None = None,
    rig: Rig | None = None,
    *,
    tau_ref: float = 3.0,
    f_hz: float = 0.5,
    amplitude: float = 0.01,
    scales: Sequence[float] = (1, 2, 3, 4, 5),
    orders: Sequence[int] = INJECTED_ORDERS,
    revs: int = 2,
    seed: int = 0,
) -> ProportionalityResult:
    """Inject torque harmonics through the reference current and measure them (§7.1.2).

    The TDM reference asks for ``tau_ref`` plus harmonics of ``scale * amplitude`` at
    ``orders`` (and cancels the cogging), as §5.4.2 injects harmonics with a PRCW method.
    """
    motor, rig = _defaults(motor, rig)
    orders = np.asarray(orders, dtype=int)
    if np.any(orders % motor.P == 0):
        raise ValueError("orders: injected mechanical orders must not be multiples of P")
    scales = np.asarray(scales, dtype=float)
    rng = np.random.default_rng(seed)
    phases = rng.uniform(0, 2 * np.pi, orders.size)
    th = motor.theta
    unit = np.sum(amplitude * np.sin(orders[None, :] * th[:, None] + phases[None, :]), axis=1)
    ops = [OperatingPoint(tau_ref=tau_ref, f_hz=f_hz)] * scales.size
    # tau_ref(θ) = tau_ref - tau_cog*(θ) + injection (§2.6.3 with a modified cogging)
    I_refs = [
        reference_current(motor, "tdm", tau_ref, tau_cog=motor.tau_cog - s * unit) for s in scales
    ]
    runs = run_many(motor, I_refs, ops, rig, revs=revs, seeds=seed)
    x = scales[:, None] * amplitude * np.ones(orders.size)[None, :]
    y = np.empty_like(x)
    for k, r in enumerate(runs):
        spec = np.abs(np.fft.rfft(r.tau_meas_avg)) * 2.0 / motor.n_enc
        y[k] = spec[orders]
    A = np.stack([x.ravel(), np.ones(x.size)], axis=1)
    (slope, intercept), *_ = np.linalg.lstsq(A, y.ravel(), rcond=None)
    res = y - (slope * x + intercept)
    return ProportionalityResult(
        orders=orders,
        scales=scales,
        x=x,
        y=y,
        slope=float(slope),
        intercept=float(intercept),
        residual=res,
        residual_max=float(np.max(np.abs(res))),
        gain_per_scale=np.mean(y / x, axis=1),
    )


# ----------------------------------------------------------------------------------------
# Eddy-current brake (§7.3)


@dataclass(frozen=True, kw_only=True, slots=True)
class BrakeResult(_Result):
    """Brake capability over the speed range (§7.3, appendix B.1).

    Parameters
    ----------
    speeds_hz : ndarray
    max_torque : ndarray
        Largest torque set-point the brake (full strength) and the friction hold (Nm).
    max_torque_05hz : float
        At 0.5 Hz (thesis: 5 Nm).
    c : float
        Schieber constant of the brake at full strength (Nm·s/rad), eq. B.1.
    sigma, B_z : float
        The conductivity (S/m) and flux density (T) chosen within appendix B.1's ranges.
    sim_f_hz : float
        Mean speed of a simulated run at the full-strength torque and 0.5 Hz.
    sim_strength : float
        Brake strength of that run.
    over_limit_error : str
        The error raised for a set-point 2 % above the capability at 0.5 Hz.
    """

    speeds_hz: np.ndarray
    max_torque: np.ndarray
    max_torque_05hz: float
    c: float
    sigma: float
    B_z: float
    sim_f_hz: float
    sim_strength: float
    over_limit_error: str

    _scalars = (
        "max_torque_05hz",
        "c",
        "sigma",
        "B_z",
        "sim_f_hz",
        "sim_strength",
        "over_limit_error",
    )
    _prefix = ("brake",)


def brake_capability(
    motor: Motor | None = None,
    rig: Rig | None = None,
    *,
    speeds_hz: Sequence[float] = SPEEDS_HZ,
    revs: int = 1,
    seed: int = 0,
) -> BrakeResult:
    """The largest torque the brake can hold at each speed, and a run at the limit."""
    motor, rig = _defaults(motor, rig)
    speeds = np.asarray(speeds_hz, dtype=float)
    tmax = np.array([rig.max_torque(f) for f in speeds])
    t05 = rig.max_torque(0.5)
    op = OperatingPoint(tau_ref=0.999 * t05, f_hz=0.5)
    r = run_many(
        motor, [reference_current(motor, "tdm", op.tau_ref)], [op], rig, revs=revs, seeds=seed
    )[0]
    over = OperatingPoint(tau_ref=1.02 * t05, f_hz=0.5)
    try:
        run_many(motor, [reference_current(motor, "tdm", over.tau_ref)], [over], rig, revs=1)
        msg = ""
    except ValueError as e:
        msg = str(e)
    return BrakeResult(
        speeds_hz=speeds,
        max_torque=tmax,
        max_torque_05hz=float(t05),
        c=rig.brake.c,
        sigma=rig.brake.sigma,
        B_z=rig.brake.B_z,
        sim_f_hz=r.f_hz_mean,
        sim_strength=r.strength,
        over_limit_error=msg,
    )


EXPERIMENTS = {
    "back-emf": back_emf_test,
    "cogging": cogging_test,
    "plant": plant_identification,
    "tracking": current_tracking,
    "proportionality": torque_proportionality,
    "brake": brake_capability,
}
"""The experiments by their command-line names."""
