"""Packing a rig run for the kernel, and starting it in its steady state.

:func:`rig_params` turns a :class:`~sim.rig.Rig` into the kernel's
:data:`~sim.rig.records.PARAMS` record; :func:`powered_start`, :func:`open_circuit_start`
and :func:`locked_start` give the :data:`~sim.rig.records.INIT` record (and the few
per-point parameters) of each kind of run: every powered or driven run starts from its
steady state (speed, currents and integrators at their settled values), so that only a
short prefix for the loops' own settling is simulated and discarded. A :class:`Batch`
holds every input of one compiled call; :func:`simulate` runs it, in the groups of
:func:`~sim.rig.schedule.lane_groups`. Every input is checked before anything is
simulated (:mod:`sim.rig.checks`, whose names this module re-exports).
"""

from __future__ import annotations

import functools
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np

from ..motor import Motor
from . import kernel as kn
from .checks import (
    EXACT_INT,
    F_HZ_MAX,
    check_pi_exact,
    check_revs,
    check_rig_motor,
    check_seed,
    check_speed,
)
from .params import Rig
from .records import (
    DLOG,
    DSTAT,
    INIT,
    LOG,
    LOOP_CLOSED,
    LOOP_OFF,
    LOOP_OPEN,
    MECH_DRIVE,
    MECH_FREE,
    MECH_LOCKED,
    PARAMS,
    SERVO,
    STATS,
    TRACE,
)
from .results import OperatingPoint
from .schedule import N_LANES, lane_groups

__all__ = [
    "EXACT_INT",
    "F_HZ_MAX",
    "N_LANES",
    "PROGRESS_POLL_S",
    "PWM_SHIFT",
    "Batch",
    "Progress",
    "batch_fraction",
    "check_pi_exact",
    "check_revs",
    "check_rig_motor",
    "check_seed",
    "check_speed",
    "lane_groups",
    "locked_start",
    "make_batch",
    "open_circuit_decay",
    "open_circuit_start",
    "powered_start",
    "reference_counts",
    "rig_params",
    "simulate",
    "tables",
]

# ---- packing ----------------------------------------------------------------------------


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


def tables(motor: Motor) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The motor's back EMF and cogging tables and their steps to the next state,
    ``(K, dK, cog, dcog)``: the kernel interpolates linearly inside a state."""
    K = np.ascontiguousarray(motor.K, dtype=float)
    cog = np.ascontiguousarray(motor.tau_cog, dtype=float)
    dK = np.roll(K, -1, axis=0) - K
    dcog = np.roll(cog, -1) - cog
    return K, dK, cog, dcog


def _resonator(rig: Rig) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH discretisation of the housing mode (appendix B.2): ``(Phi, Gamma)``,
    read-only (the same for every rig of the same sample time and mode)."""
    tsn = rig.torque_sensor
    return _resonator_of(rig.controller.ts, tsn.f_n, tsn.zeta)


@functools.lru_cache(maxsize=16)
def _resonator_of(ts: float, f_n: float, zeta: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_resonator` of the sample time ``ts`` (s) and the mode's ``f_n`` (Hz) and
    ``zeta``: one matrix exponential per mode, not per batch."""
    from scipy.linalg import expm

    wn = 2.0 * math.pi * f_n
    M = np.zeros((3, 3))
    M[0, 1] = 1.0
    M[1, 0] = -(wn**2)
    M[1, 1] = -2.0 * zeta * wn
    M[1, 2] = wn**2
    E = expm(M * ts)
    Phi, Gamma = E[:2, :2].copy(), E[:2, 2].copy()
    Phi.flags.writeable = False
    Gamma.flags.writeable = False
    return Phi, Gamma


PWM_SHIFT = 24
"""Shift of the fixed-point scaling from Q(i_shift) current counts to PWM counts."""


def rig_params(rig: Rig) -> np.ndarray:
    """The kernel's :data:`~sim.rig.records.PARAMS` record (shape ``()``) of ``rig``, with
    a closed current loop on the free shaft and the brake off."""
    pl, ctl, cs, est = rig.plant, rig.controller, rig.current_sensor, rig.estimates
    tsn, mech, drv, daq = rig.torque_sensor, rig.mechanics, rig.drive, rig.daq
    ts = ctl.ts
    p = np.zeros((), PARAMS)
    p["ts"] = ts
    p["a_o"] = math.exp(-ts / pl.nu_o)  # eq. 7.3
    p["Ko"] = pl.Ko  # eq. 7.1
    D, w1 = pl.transport(ts)  # eq. 7.2
    p["D"], p["w1"] = D, w1
    p["V_bus"] = pl.V_bus
    p["d_dead"] = 2.0 * pl.t_dead * ctl.f_s + 2.0 * pl.V_drop / pl.V_bus
    p["i_dz"] = pl.i_dz
    p["duty_max"] = pl.duty_max
    p["fixed_point"] = ctl.fixed_point
    p["Kp"] = ctl.Kp
    p["Ki_ts"] = ctl.Kp * ts / ctl.Ti
    p["Kp_dsp"] = ctl.Kp_dsp
    p["Ki_dsp"] = ctl.Ki_dsp
    p["q_shift"] = ctl.i_shift - ctl.p_shift
    p["pwm_m"] = round(ctl.pwm_bias * 2.0**PWM_SHIFT / (2.0**ctl.i_shift * est.G_star))
    p["pwm_s"] = PWM_SHIFT
    p["pwm_bias"] = ctl.pwm_bias
    p["w_star"] = est.w_star
    p["o_star"] = est.o_star
    p["n_max"] = cs.n_max
    p["noise_adc"] = cs.noise
    p["G"] = cs.G
    p["o"] = cs.o
    p["J_inv"] = 1.0 / mech.J
    p["T_c"] = mech.T_c
    p["b"] = mech.b
    p["J_d_inv"] = 1.0 / drv.J_d
    p["B_d"] = drv.B_d
    p["K_belt"] = drv.K_belt
    p["C_belt"] = drv.C_belt
    p["Phi"], p["Gamma"] = _resonator(rig)
    p["a_hp"] = 1.0 - math.exp(-ts / tsn.tau_hp)
    p["gain_V"] = tsn.gain_V
    p["u_star"] = est.u_star
    p["noise_V"] = tsn.noise / est.u_star
    p["V_lsb"] = tsn.V_lsb
    p["v_noise"] = daq.v_noise
    p["v_lsb"] = daq.v_lsb
    p["n_per_rad"] = rig.encoder.n_enc / (2.0 * math.pi)
    p["gray"] = rig.encoder.gray  # §6.5.2
    p["kappa_cog"] = rig.load_cogging.kappa / rig.load_cogging.T_ref
    p["loop"] = LOOP_CLOSED
    p["mech"] = MECH_FREE
    return p


# ---- start-up ---------------------------------------------------------------------------


def _window(init: np.ndarray, n: int, n_settle: int, revs: int, t_total: float, ts: float):
    """Start ``n_settle`` states before a revolution boundary and log ``revs`` revolutions
    from there; allow half as long again as ``t_total`` before giving up."""
    s_log0 = n * math.ceil((n_settle + 1) / n)
    init["s_log0"] = s_log0
    init["x"] = s_log0 - n_settle + 0.5
    init["n_log"] = revs * n
    init["n_steps"] = int(1.5 * t_total / ts) + 20000
    init["n_expect"] = max(1, int(t_total / ts))


def _brake_strength(op: OperatingPoint, rig: Rig) -> float:
    """Brake strength (0–1) that holds ``op.f_hz`` at ``op.tau_ref`` (eq. B.1, §7.3);
    ValueError when the brake at full strength, or the bearings alone, cannot."""
    w_set = op.omega
    t_max = rig.max_torque(op.f_hz)
    fric_set = rig.mechanics.friction(w_set)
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
    return (op.tau_ref - fric_set) / (rig.brake.c * w_set)  # eq. B.1


def powered_start(
    motor: Motor,
    ref_c: np.ndarray,
    op: OperatingPoint,
    rig: Rig,
    revs: int,
    seed: int,
    base: np.ndarray,
    tabs: tuple,
) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Parameters and steady start of a powered run at ``op`` (§7.3).

    The brake strength that holds ``op.f_hz`` at ``op.tau_ref`` follows from eq. B.1;
    the speed, currents, integrators and housing start where they settle with the
    true currents the sensor chains make of the reference (eqs 5.1–5.2).

    Returns
    -------
    prm : PARAMS record
    init : INIT record
    strength : float
        Brake strength (0–1).
    omega_settle : float
        Predicted steady speed (rad/s).
    """
    K, dK, cog, dcog = tabs
    n = motor.n_enc
    cs, pl, mech, tsn = rig.current_sensor, rig.plant, rig.mechanics, rig.torque_sensor
    check_speed(op.f_hz, rig)
    strength = _brake_strength(op, rig)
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
    check_speed(w0 / (2 * math.pi), rig)
    ts = rig.controller.ts
    t_mech = mech.J / (cb + mech.b)
    t_settle = 4.0 * t_mech + 5.0 / (tsn.zeta * 2 * math.pi * tsn.f_n) + 0.005
    n_settle = math.ceil(t_settle * w0 * base["n_per_rad"]) + 2
    prm = base.copy()
    prm["c_brake"] = cb
    init = np.zeros((), INIT)
    _window(init, n, n_settle, revs, t_settle + revs * 2 * math.pi / w0, ts)
    s0 = int(math.floor(init["x"])) % n
    i0 = i_tab[s0]
    k0 = K[s0] + 0.5 * dK[s0]
    d0 = i0 / pl.Ko + k0 * w0 / pl.V_bus + base["d_dead"] * np.clip(i0 / pl.i_dz, -1, 1)
    fric0 = mech.friction(w0)
    init["omega"] = w0
    init["i"] = i0
    ctl = rig.controller
    if ctl.fixed_point:  # integrators that output d0 with zero error
        init["acc_q"] = np.round(d0 * 2.0**ctl.i_shift * rig.estimates.G_star).astype(np.int64)
    else:
        init["acc"] = d0
    init["d"] = d0
    init["y"] = float(k0 @ i0 + cog[s0] + 0.5 * dcog[s0]) - fric0
    init["hp"] = tau_mean - fric0
    init["seed"] = seed
    return prm, init, strength, w0


def open_circuit_decay(rig: Rig) -> float:
    """Slowest decay rate of the shaft, belt and drive (1/s), §7.1.1."""
    mech, drv = rig.mechanics, rig.drive
    J, Jd, Kb, Cb, Bd = mech.J, drv.J_d, drv.K_belt, drv.C_belt, drv.B_d
    A = np.array(
        [
            [-(mech.b + Cb) / J, Cb / J, Kb / J],
            [Cb / Jd, -(Bd + Cb) / Jd, -Kb / Jd],
            [-1.0, 1.0, 0.0],
        ]
    )
    return float(np.min(-np.linalg.eigvals(A).real))


def open_circuit_start(
    f_hz: float, rig: Rig, revs: int, seed: int, base: np.ndarray, tabs: tuple, decay: float
) -> tuple[np.ndarray, np.ndarray, float]:
    """Parameters and steady start of the unpowered motor turned by the external drive at
    ``f_hz`` (§7.1.1): bridge off, brake off, belt stretched to carry the friction.
    Returns ``(prm, init, omega_settle)``."""
    mech, drv, tsn = rig.mechanics, rig.drive, rig.torque_sensor
    n = rig.encoder.n_enc
    t_settle = 5.0 / decay + 5.0 / (tsn.zeta * 2 * math.pi * tsn.f_n)
    w_set = 2.0 * math.pi * f_hz
    w0 = (drv.B_d * w_set - mech.T_c) / (drv.B_d + mech.b)
    if not w0 > 0:
        raise ValueError(f"the external drive cannot turn the rotor at {f_hz} Hz")
    prm = base.copy()
    prm["loop"] = LOOP_OFF
    prm["mech"] = MECH_DRIVE
    prm["omega_set"] = w_set
    init = np.zeros((), INIT)
    n_settle = math.ceil(t_settle * w0 * base["n_per_rad"]) + 2
    _window(init, n, n_settle, revs, t_settle + revs / f_hz, rig.controller.ts)
    s0 = int(math.floor(init["x"])) % n
    fric0 = mech.friction(w0)
    init["omega"] = w0
    init["omega_d"] = w0
    init["phi"] = fric0 / drv.K_belt
    init["y"] = float(tabs[2][s0]) - fric0
    init["hp"] = -fric0
    init["seed"] = seed
    return prm, init, w0


def locked_start(
    rig: Rig, enc: int, n_samples: int, seed: int, *, open_loop: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Parameters and start of a locked-rotor run from rest at encoder state ``enc``
    (§6.3.1, §7.2): no logs, ``n_samples`` samples. Returns ``(prm, init)``."""
    prm = rig_params(rig)
    prm["mech"] = MECH_LOCKED
    prm["loop"] = LOOP_OPEN if open_loop else LOOP_CLOSED
    init = np.zeros((), INIT)
    init["x"] = enc + 0.5
    init["n_log"] = 0
    init["n_steps"] = n_samples
    init["n_expect"] = n_samples
    init["seed"] = seed
    return prm, init


# ---- one compiled call ------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Batch:
    """Every input of one compiled call: one row per operating point.

    A batch is plain arrays (structured records for ``prm`` and ``init``), so it
    pickles to a worker as a few buffers.

    Parameters
    ----------
    prm : ndarray (n_ops,) of PARAMS
    init : ndarray (n_ops,) of INIT
    refs : ndarray (n_ops, n_enc, 3) of int64
        Reference tables in ADC counts.
    tables : tuple of ndarray
        ``(K, dK, cog, dcog)`` of the motor, see :func:`tables`.
    inj : ndarray (n_inj, 3)
        Injected duty (open loop), may be empty.
    n_trace : int
        Trace rows per point (0: no trace).
    """

    prm: np.ndarray
    init: np.ndarray
    refs: np.ndarray
    tables: tuple
    inj: np.ndarray
    n_trace: int = 0
    drive: DriveArrays | None = None


@dataclass(frozen=True, slots=True)
class DriveArrays:
    """The drive's inputs and outputs of a batch in drive mode (:mod:`sim.rig.kernel.servo`),
    one row per operating point.

    Parameters
    ----------
    drv : ndarray (n_ops,) of SERVO
    maps : ndarray (n_ops, n_bins) of float
        Each point's compensation map: read by the drive, and written by its procedure.
    dlog : ndarray (n_ops, n_dlog) of DLOG
        The drive's log, written by the kernel.
    dstat : ndarray (n_ops,) of DSTAT
        The drive's counters, written by the kernel.
    uq : ndarray (n_enc, 3)
        Unit q-axis currents per encoder state (:func:`sim.methods.q_axis`).
    tab : ndarray (n_ops, n_enc, 6)
        Each point's commutation tables ``A`` (A) and ``B`` (A/Nm) per encoder state and
        phase (``COMMUTE_TABLES``); one row of zeros for sinusoidal commutation.
    """

    drv: np.ndarray
    maps: np.ndarray
    dlog: np.ndarray
    dstat: np.ndarray
    uq: np.ndarray
    tab: np.ndarray

    def as_args(self) -> tuple:
        """The kernel's ``dv`` argument."""
        return (self.drv, self.maps, self.dlog, self.dstat, self.uq, self.tab)


def no_drive(n_ops: int) -> tuple:
    """The kernel's ``dv`` argument of a batch without a drive: every point
    ``SERVO_OFF``, empty maps and logs (the same types, so one compiled loop serves)."""
    return (
        np.zeros(n_ops, SERVO),
        np.zeros((n_ops, 1)),
        np.zeros((n_ops, 0), DLOG),
        np.zeros(n_ops, DSTAT),
        np.zeros((1, 3)),
        np.zeros((n_ops, 1, 6)),
    )


def make_batch(
    prm, init, refs, tabs, inj=None, *, trace: bool = False, drive: DriveArrays | None = None
) -> Batch:
    """A :class:`Batch` of the per-point records ``prm`` and ``init`` (sequences or
    arrays) and reference tables; with ``trace``, room for every sample of the longest
    run; with ``drive``, in drive mode. The fixed-point PI's range is checked
    (:func:`check_pi_exact`)."""
    prm = np.ascontiguousarray(np.stack(prm) if not isinstance(prm, np.ndarray) else prm)
    init = np.ascontiguousarray(np.stack(init) if not isinstance(init, np.ndarray) else init)
    check_pi_exact(prm, init)
    inj = np.zeros((0, 3)) if inj is None else np.ascontiguousarray(inj, dtype=float)
    n_trace = int(init["n_steps"].max()) if trace else 0
    return Batch(prm, init, np.ascontiguousarray(refs), tabs, inj, n_trace, drive)


Progress = Callable[[float, str], None]
"""``progress(fraction, message)``: how far a run has got (0..1) and what it is doing."""

PROGRESS_POLL_S = 0.5
"""Seconds between two progress reports of a running batch."""


def batch_fraction(init: np.ndarray, stats: np.ndarray) -> float:
    """How far a running batch has got (0..1), from the counters the kernel writes: each
    finished point counts whole, a running one by its samples against those expected."""
    expect = np.maximum(init["n_expect"], 1).astype(float)
    part = np.minimum(stats["n_samples"] / expect, 0.99)
    part = np.where(stats["done"], 1.0, part)
    return float(np.mean(part))


def simulate(
    batch: Batch, parallel: bool = False, progress: Progress | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Run a batch in compiled calls (one per :func:`lane_groups` group, usually one);
    returns the ``(logs, traces, stats)`` records, shaped ``(n_ops, n_log)``,
    ``(n_ops, n_trace)`` and ``(n_ops,)``. With ``parallel``, the points are spread over
    the cores (``numba.get_num_threads()``); the numbers simulated are the same.

    With ``progress``, the compiled calls (which release the GIL) run in a thread and
    this one reports :func:`batch_fraction` of their counters every
    :data:`PROGRESS_POLL_S` s; the numbers simulated are the same either way.
    """
    n_ops = batch.prm.shape[0]
    logs = np.zeros((n_ops, int(batch.init["n_log"].max())), LOG)
    traces = np.zeros((n_ops, batch.n_trace), TRACE)
    stats = np.zeros(n_ops, STATS)
    K, dK, cog, dcog = batch.tables
    n_cores = numba.get_num_threads() if parallel else 1
    dv = no_drive(n_ops) if batch.drive is None else batch.drive.as_args()
    data = (
        *(batch.prm, batch.init, batch.refs, K, dK, cog, dcog, batch.inj),
        *(logs, traces, stats, dv),
    )
    calls = []
    for orders in lane_groups(batch.prm, batch.init, n_cores):
        if orders.shape[0] > 1:
            calls.append((kn.simulate_batch_parallel, (*data, orders, N_LANES)))
        else:
            calls.append((kn.simulate_batch, (*data, orders[0], N_LANES)))

    def run_all() -> None:
        for fn, args in calls:
            fn(*args)

    if progress is None:
        run_all()
        return logs, traces, stats
    failed: list[BaseException] = []

    def work() -> None:
        try:
            run_all()
        except BaseException as e:  # handed to the caller's thread
            failed.append(e)

    worker = threading.Thread(target=work, name="rig-kernel", daemon=True)
    worker.start()
    while True:
        worker.join(PROGRESS_POLL_S)
        if not worker.is_alive():
            break
        f = batch_fraction(batch.init, stats)
        n_done = int(np.count_nonzero(stats["done"]))
        progress(f, f"rig: {n_done} of {n_ops} point(s) done, {100 * f:.0f} % simulated")
    if failed:
        raise failed[0]
    progress(1.0, f"rig: {n_ops} point(s) done")
    return logs, traces, stats
