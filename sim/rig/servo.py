"""A servo drive's motion controller on the rig: the drive mode (ODrive, moteus).

The thesis's rig commands its phase currents from reference tables (§6.4.3). A servo
drive instead closes position and velocity loops on its encoder and commutates a q
current sinusoidally (field-oriented control): :class:`Servo` holds such a drive's
loops, rate and estimator, :func:`run_servo` runs one on the rig (its inertia, bearing
friction and brake, §6.3.1; its 100 kHz current loops with their sensor errors,
§6.4.3), in the compiled kernel (:mod:`sim.rig.kernel.servo`). The drive's own
calibration procedures run inside it (:data:`~sim.rig.records.PROC_ODRIVE`,
:data:`~sim.rig.records.PROC_LEARN`); see :mod:`sim.peers`.

Units are SI and mechanical radians throughout: a firmware's turns, counts and
``(turn/s)/turn`` gains are converted where its preset is made.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..methods import q_axis, torque_constant
from ..motor import Motor
from ._fields import _Replace
from .checks import check_rig_motor, check_seed
from .params import Rig, rig_for
from .records import (
    COMMUTE_FOC,
    COMMUTE_TABLES,
    COMP_IQ_LINEAR,
    COMP_NONE,
    COMP_TORQUE_BINS,
    DLOG,
    DSTAT,
    INIT,
    MAP_MAX,
    PROC_LEARN,
    PROC_NONE,
    PROC_ODRIVE,
    SERVO,
    SERVO_POSITION,
    SERVO_TORQUE,
    SERVO_VELOCITY,
)
from .startup import DriveArrays, make_batch, rig_params, simulate
from .startup import tables as motor_tables

MODES = {"torque": SERVO_TORQUE, "velocity": SERVO_VELOCITY, "position": SERVO_POSITION}
"""The drive's control modes."""
COMPS = {"torque_bins": COMP_TORQUE_BINS, "iq_linear": COMP_IQ_LINEAR}
"""How a compensation map is applied in the drive: ``torque_bins`` (Nm, the bin of the
position estimate added to the torque command, ODrive v0.5.x; the bin of a negative
position is taken with ``floor``, where the firmware truncates towards zero),
``iq_linear`` (A, interpolated on the encoder's raw count and added to the q current,
ODrive's auto-anticog; moteus interpolates on its filtered position instead, half a
state on at speed, which :meth:`sim.peers.maps.LearntMap.per_state` applies)."""
PROCS = {"odrive": PROC_ODRIVE, "learn": PROC_LEARN}
"""Calibration procedures that run inside the drive."""


@dataclass(frozen=True, kw_only=True, slots=True)
class Servo(_Replace):
    """A drive's cascaded motion controller: position P -> velocity PI -> torque command
    (limited) -> q current ``torque / K_t``, commutated sinusoidally at the encoder's
    state, run every ``1 / f_ctrl`` on a phase-locked-loop estimate of the encoder.

    Parameters
    ----------
    name : str
        What the drive is (shown with results).
    f_ctrl : float
        The drive's control rate (Hz): a tick every ``f_s / f_ctrl`` of the rig's
        control samples on average.
    pll_kp, pll_ki : float
        The encoder estimator's gains (1/s, 1/s²), on the encoder's count.
    pll_snap : bool
        The estimator's speed is set to 0 when below ``0.5 pll_ki / f_ctrl`` counts/s
        (ODrive's ``Encoder::update``).
    pos_gain : float
        Position loop ((rad/s)/rad).
    vel_gain : float
        Velocity loop (Nm/(rad/s)).
    vel_int_gain : float
        Velocity integrator (Nm/(rad/s)/s); its torque leaks (×0.99 a tick) while the
        torque command is limited.
    vel_limit : float
        Velocity command limit (rad/s).
    torque_limit : float
        Torque command limit (Nm).
    """

    name: str = "servo"
    f_ctrl: float = 8000.0
    pll_kp: float = 2000.0
    pll_ki: float = 1.0e6
    pll_snap: bool = True
    pos_gain: float = 20.0
    vel_gain: float = 1.0
    vel_int_gain: float = 10.0
    vel_limit: float = 4.0 * math.pi
    torque_limit: float = 6.0

    def __post_init__(self) -> None:
        for f in ("f_ctrl", "pll_kp", "pll_ki", "vel_limit", "torque_limit"):
            v = getattr(self, f)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"Servo.{f} must be a positive number, got {v!r}")
        for f in ("pos_gain", "vel_gain", "vel_int_gain"):
            v = getattr(self, f)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ValueError(f"Servo.{f} must be a number >= 0, got {v!r}")


@dataclass(frozen=True, slots=True)
class ServoRun:
    """What a drive-mode run gives: the drive's log, its map and counters.

    ``log`` holds one :data:`~sim.rig.records.DLOG` row every ``log_stride`` control
    samples (``t``, the drive's ``pos`` and ``vel`` estimates and the true ``theta``
    and ``omega``, ``torque_cmd``, ``vel_int``, ``iq_cmd``, ``iq_meas``, ``tau_true``);
    ``map`` is the compensation map after the run (a procedure's result); ``stats`` the
    drive's :data:`~sim.rig.records.DSTAT` counters; ``t_run`` the simulated time (s).
    """

    servo: Servo
    log: np.ndarray
    map: np.ndarray
    stats: np.ndarray
    t_run: float
    n_samples: int = field(default=0)

    @property
    def revolutions(self) -> float:
        """Revolutions the shaft turned through, all directions counted (from the log)."""
        th = self.log["theta"]
        return float(np.sum(np.abs(np.diff(th))) / (2.0 * math.pi)) if th.size > 1 else 0.0


def _servo_record(
    servo: Servo, motor: Motor, rig: Rig, mode: str, sets: tuple, comp: str | None, proc: dict
) -> np.ndarray:
    """The kernel's :data:`~sim.rig.records.SERVO` record of one run."""
    ts = rig.controller.ts
    num, den = _tick_ratio(servo.f_ctrl, 1.0 / ts)
    pos_set, vel_set, torque_ff, log_stride, n_bins, ramp, tables = sets
    d = np.zeros((), SERVO)
    d["mode"] = MODES[mode]
    d["tick_num"], d["tick_den"] = num, den
    d["dt"] = 1.0 / servo.f_ctrl
    d["pll_kp"], d["pll_ki"], d["pll_snap"] = servo.pll_kp, servo.pll_ki, servo.pll_snap
    d["pos_gain"], d["vel_gain"] = servo.pos_gain, servo.vel_gain
    d["vel_int_gain"] = servo.vel_int_gain
    d["vel_limit"], d["torque_limit"] = servo.vel_limit, servo.torque_limit
    d["kt"] = torque_constant(motor)
    d["pos_set"], d["vel_set"], d["torque_ff"] = pos_set, vel_set, torque_ff
    d["torque_ff1"], d["t_step"], d["t_ramp"] = (torque_ff, 0.0, 0.0) if ramp is None else ramp
    d["commutation"] = COMMUTE_FOC if tables is None else COMMUTE_TABLES
    d["proc"] = PROCS[proc["name"]] if proc else PROC_NONE
    d["comp"] = COMPS[comp] if comp else COMP_NONE
    d["n_bins"] = n_bins
    d["cal_pos_thr"] = proc.get("pos_thr", 0.0) if proc else 0.0
    d["cal_vel_thr"] = proc.get("vel_thr", 0.0) if proc else 0.0
    d["learn_gain"] = proc.get("gain", 0.0) if proc else 0.0
    d["learn_max"] = proc.get("max", 0.0) if proc else 0.0
    d["log_stride"] = log_stride
    return d


def _tick_ratio(f_ctrl: float, f_s: float) -> tuple[int, int]:
    """``(num, den)``: the drive ticks ``num`` times in ``den`` control samples."""
    if f_ctrl > f_s:
        raise ValueError(
            f"the drive's control rate ({f_ctrl:g} Hz) exceeds the rig's current loop "
            f"rate ({f_s:g} Hz)"
        )
    from fractions import Fraction

    r = Fraction(f_ctrl / f_s).limit_denominator(100000)
    return r.numerator, r.denominator


def run_servo(
    motor: Motor,
    servo: Servo,
    *,
    rig: Rig | None = None,
    mode: str = "velocity",
    duration: float,
    pos_set: float = 0.0,
    vel_set: float = 0.0,
    torque_ff: float = 0.0,
    comp: str | None = None,
    comp_map: np.ndarray | None = None,
    n_bins: int = 1024,
    procedure: dict | None = None,
    log_hz: float = 1000.0,
    brake: float = 0.0,
    position: float = 0.0,
    omega: float = 0.0,
    seed: int = 1,
    commutation: Motor | None = None,
    tables: tuple[np.ndarray, np.ndarray] | None = None,
    torque_to: tuple[float, float, float] | None = None,
) -> ServoRun:
    """Run ``servo`` on the rig for ``duration`` seconds (or until its procedure ends).

    ``mode`` is ``torque``, ``velocity`` or ``position``; ``pos_set`` (rad from encoder
    state 0, moving at ``vel_set`` in position mode), ``vel_set`` (rad/s) and
    ``torque_ff`` (Nm) are its set-points. ``comp`` with ``comp_map`` (``n_bins`` values
    over a turn) is a compensation applied (:data:`COMPS`); ``procedure`` a calibration
    run in the drive: ``{"name": "odrive", "pos_thr": rad, "vel_thr": rad/s}`` or
    ``{"name": "learn", "gain": A/(rad/s)/s, "max": A}``, which writes the map. The
    shaft starts at ``position`` (rad) and ``omega`` (rad/s), with the brake at
    ``brake`` strength (0–1, eq. B.1). The log has a row every ``1 / log_hz`` s. The
    drive commutates on the back EMF of ``commutation`` (its estimate of the motor, by
    default the true one): the unit q-axis currents and ``K_t`` of its fundamental;
    with ``tables = (A, B)`` (each (n_enc, 3): A and A/Nm) it commutates by them instead,
    ``i = A + B tau`` for a torque command ``tau`` (tables affine in the torque, as eq.
    5.15's are). ``torque_to = (tau1, t_step, t_ramp)`` moves the feed-forward from
    ``torque_ff`` to ``tau1`` from ``t_step`` over ``t_ramp`` seconds (0: a step).
    """
    rig = rig_for(motor) if rig is None else rig
    check_rig_motor(motor, rig)
    seed = check_seed(seed)
    if mode not in MODES:
        raise ValueError(f"mode must be one of {sorted(MODES)}, got {mode!r}")
    if comp is not None and comp not in COMPS:
        raise ValueError(f"comp must be one of {sorted(COMPS)} or None, got {comp!r}")
    if procedure is not None and procedure.get("name") not in PROCS:
        raise ValueError(f"procedure name must be one of {sorted(PROCS)}")
    if not (isinstance(n_bins, int) and 1 <= n_bins <= MAP_MAX):
        raise ValueError(f"n_bins must be an integer in 1..{MAP_MAX}, got {n_bins!r}")
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a positive number of seconds, got {duration!r}")
    if not 0.0 <= brake <= 1.0:
        raise ValueError(f"brake strength must be in 0..1, got {brake!r}")
    ts = rig.controller.ts
    n_steps = int(math.ceil(duration / ts))
    stride = max(1, int(round(1.0 / (log_hz * ts))))
    mp = np.zeros((1, n_bins))
    if comp_map is not None:
        cm = np.asarray(comp_map, dtype=float)
        if cm.shape != (n_bins,) or not np.all(np.isfinite(cm)):
            raise ValueError(f"comp_map must be {n_bins} finite values")
        mp[0] = cm
    tab = np.zeros((1, 1, 6))
    if tables is not None:
        A, B = (np.asarray(x, dtype=float) for x in tables)
        if A.shape != (motor.n_enc, 3) or B.shape != A.shape:
            raise ValueError(f"tables: A and B must each be ({motor.n_enc}, 3) arrays")
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
            raise ValueError("tables: A and B must be finite")
        tab = np.concatenate([A, B], axis=1)[None]
    if torque_to is not None:
        tau1, t_step, t_ramp = (float(x) for x in torque_to)
        if not (math.isfinite(tau1) and t_step >= 0 and t_ramp >= 0):
            raise ValueError("torque_to: (tau1, t_step >= 0, t_ramp >= 0) expected")
        torque_to = (tau1, t_step, t_ramp)
    sets = (pos_set, vel_set, torque_ff, stride, n_bins, torque_to, tables)
    est = motor if commutation is None else commutation
    if est.n_enc != motor.n_enc:
        raise ValueError("commutation: the estimate must have the motor's encoder states")
    d = _servo_record(servo, est, rig, mode, sets, comp, procedure or {})
    prm = rig_params(rig)
    prm["c_brake"] = brake * rig.brake.c
    init = np.zeros((), INIT)
    n_per_rad = prm["n_per_rad"]
    init["x"] = position * n_per_rad
    init["omega"] = omega
    init["seed"] = seed
    init["s_log0"] = -(1 << 62)  # no position-based logs
    init["n_log"] = 0
    init["n_steps"] = n_steps
    init["n_expect"] = n_steps
    uq = np.ascontiguousarray(q_axis(est), dtype=float)
    arrays = DriveArrays(
        np.atleast_1d(d),
        mp,
        np.zeros((1, n_steps // stride + 1), DLOG),
        np.zeros(1, DSTAT),
        uq,
        np.ascontiguousarray(tab),
    )
    refs = np.zeros((1, 1, 3), np.int64)  # unused: the drive makes the references
    batch = make_batch([prm], [init], refs, motor_tables(motor), drive=arrays)
    _, _, stats = simulate(batch)
    n = int(stats["n_samples"][0])
    log = arrays.dlog[0][: min(arrays.dlog.shape[1], n // stride + (1 if n % stride else 0))]
    return ServoRun(servo, log.copy(), arrays.maps[0].copy(), arrays.dstat[0].copy(), n * ts, n)
