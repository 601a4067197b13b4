"""The open-circuit tests: back EMF and dynamic cogging (§7.1.1, §7.4.2, §7.4.3).

The unpowered motor is turned by the external drive at each test speed; the phase
voltages give the back EMF (figs 7.2–7.4, 7.10, 7.11), the reaction torque sensor the
cogging torque (figs 7.12–7.16), from the same runs.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

from ...harmonic_limits import electrical_coefficients, truncation_error
from ...memo import Memo, content_key
from ...motor import Motor
from ...thesis import SPEEDS_HZ  # the back-EMF and cogging test speeds (§7.1.1, §7.4.3)
from ..checks import check_rig_motor
from ..params import Rig
from ..run import run_open_circuit
from ._result import _defaults, _Result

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
