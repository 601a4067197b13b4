"""The records the compiled rig kernel reads and writes: numpy structured dtypes.

One :data:`PARAMS` record per operating point holds the rig's constants in the form the
kernel steps with (discretised, in counts or duty), one :data:`INIT` record the start-up
state, the noise seed and the logging window; the kernel writes one :data:`LOG` record
per encoder state change (§6.5.1), optionally one :data:`TRACE` record per control
sample, and one :data:`STATS` record per run. Field names are the thesis's symbols
(``Ko``, ``Kp_dsp``, ``w_star``, ``tau_meas``); integers are integer fields. A batch is
a plain structured array of each, so it passes to ``prange`` and pickles to a worker as
one buffer per array.

This module needs numpy only, so the rig's parameter checks can share its constants
without loading the compiler.
"""

from __future__ import annotations

import numpy as np

# ---- the transport delay's ring buffer --------------------------------------------------
DELAY_RING = 8
"""Duties the kernel remembers per phase (a power of two: the index is ``k & 7``)."""
DELAY_MAX = DELAY_RING - 2
"""Largest whole-sample transport delay ``D`` the ring holds: a step reads the duties of
``D`` and ``D + 1`` samples back (eq. 7.2) while the current one is written, so
``D + 2 <= DELAY_RING``. :class:`~sim.rig.Rig` refuses a ``tau_o`` beyond
``DELAY_MAX + 1/2`` samples (the PWM hold's half sample on top)."""
assert DELAY_RING & (DELAY_RING - 1) == 0

# ---- modes ------------------------------------------------------------------------------
LOOP_CLOSED = 0  # PI current loops on the reference table (§6.4.3)
LOOP_OPEN = 1  # injected duty (plant identification, §7.2.1)
LOOP_OFF = 2  # bridge off: open circuit (§7.1.1)
MECH_FREE = 0  # shaft on the brake and the bearings (§6.3.1)
MECH_DRIVE = 1  # shaft turned by the external drive's belt (§7.1.1)
MECH_LOCKED = 2  # rotor locked (§7.2)

PARAMS = np.dtype(
    [
        # winding and bridge (eqs 7.1-7.3)
        ("ts", "f8"),  # control sample time (s)
        ("a_o", "f8"),  # exp(-ts / nu_o): the winding's exact step, eq. 7.3
        ("Ko", "f8"),  # A per unit duty, eq. 7.1
        ("D", "i8"),  # whole samples of the transport delay behind the PWM hold, eq. 7.2
        ("w1", "f8"),  # weight of the older duty in a step: the delay's fractional part
        ("V_bus", "f8"),  # bus voltage (V)
        ("d_dead", "f8"),  # dead time and device drop as duty (§6.4.2)
        ("i_dz", "f8"),  # current over which the dead-time error changes sign (A)
        ("duty_max", "f8"),  # duty limit
        # current controller (§6.4.3, eqs 7.4-7.11)
        ("fixed_point", "?"),  # the DSP's fixed-point PI (fig. 6.5)
        ("Kp", "f8"),  # floating PI: duty per A, eq. 7.5
        ("Ki_ts", "f8"),  # floating PI: Kp ts / Ti, eq. 7.7
        ("Kp_dsp", "i8"),  # eq. 7.9
        ("Ki_dsp", "i8"),  # eq. 7.11
        ("q_shift", "i8"),  # i_shift - p_shift: aligns Kp_dsp e with the integral (eq. 7.8)
        ("pwm_m", "i8"),  # Q(i_shift) current-equivalent counts -> PWM counts: multiplier
        ("pwm_s", "i8"),  # ... and shift
        ("pwm_bias", "i8"),  # PWM counts per unit duty (fig. 6.5)
        ("w_star", "f8"),  # A per count, controller's estimate, eq. 7.18
        ("o_star", "f8"),  # counts, controller's estimate, eq. 7.19
        # current sensor chains, the truth (eqs 7.12-7.16)
        ("n_max", "i8"),  # largest ADC reading (counts)
        ("noise_adc", "f8"),  # RMS noise of a conversion (counts)
        ("G", "f8", (3,)),  # true chain gains (counts/A)
        ("o", "f8", (3,)),  # true chain offsets (counts)
        # shaft, brake, external drive (§6.3.1, eq. B.1, §7.1.1)
        ("J_inv", "f8"),  # 1 / J
        ("T_c", "f8"),  # Coulomb friction (Nm)
        ("b", "f8"),  # viscous friction (Nm s/rad)
        ("c_brake", "f8"),  # brake strength x Schieber constant (Nm s/rad), eq. B.1
        ("J_d_inv", "f8"),  # external drive: 1 / J_d
        ("B_d", "f8"),  # external drive: torque-speed slope (Nm s/rad)
        ("K_belt", "f8"),  # belt stiffness (Nm/rad)
        ("C_belt", "f8"),  # belt damping (Nm s/rad)
        ("omega_set", "f8"),  # the drive's no-load speed (rad/s)
        # housing on the piezos and the data acquisition (appendix B.2, §6.5.2)
        ("Phi", "f8", (2, 2)),  # housing mode's exact ZOH transition matrix
        ("Gamma", "f8", (2,)),  # ... and its input column
        ("a_hp", "f8"),  # 1 - exp(-ts / tau_hp): the piezos' DC loss
        ("gain_V", "f8"),  # true volts per Nm of housing torque
        ("u_star", "f8"),  # Nm per V, estimate, eq. 7.23
        ("noise_V", "f8"),  # RMS noise of the torque channel (V)
        ("V_lsb", "f8"),  # torque channel resolution (V)
        ("v_noise", "f8"),  # phase voltage noise (V)
        ("v_lsb", "f8"),  # phase voltage resolution (V)
        # encoder, load-dependent cogging, modes
        ("n_per_rad", "f8"),  # encoder states per rad
        ("gray", "?"),  # the encoder outputs Gray code (2^n states), decoded by the PCB
        ("kappa_cog", "f8"),  # relative change of the cogging per Nm of tau_em (§3.2.5)
        ("loop", "i8"),  # LOOP_CLOSED, LOOP_OPEN, LOOP_OFF
        ("mech", "i8"),  # MECH_FREE, MECH_DRIVE, MECH_LOCKED
    ]
)
"""Constants of one operating point's run, in the form the kernel steps with."""

INIT = np.dtype(
    [
        ("x", "f8"),  # position (encoder states, absolute)
        ("omega", "f8"),  # speed (rad/s)
        ("i", "f8", (3,)),  # currents (A)
        ("acc", "f8", (3,)),  # floating PI integrators (duty)
        ("acc_q", "i8", (3,)),  # fixed-point PI integrators, Q(i_shift) counts
        ("d", "f8", (3,)),  # duty held in the delay line
        ("y", "f8"),  # housing deflection (Nm)
        ("y_dot", "f8"),  # ... and its rate (Nm/s)
        ("hp", "f8"),  # high-pass state (Nm)
        ("phi", "f8"),  # belt stretch (rad)
        ("omega_d", "f8"),  # drive speed (rad/s)
        ("seed", "i8"),  # seed of the noise streams
        ("s_log0", "i8"),  # absolute encoder state of the first log row
        ("n_log", "i8"),  # log rows
        ("n_steps", "i8"),  # sample limit
        ("n_expect", "i8"),  # samples the run is expected to take (progress reports only)
    ]
)
"""Start-up state, noise seed and logging window of one run."""

LOG = np.dtype(
    [
        ("t", "f8"),  # time of the edge (s)
        ("omega", "f8"),  # true speed (rad/s)
        ("tau_meas", "f8"),  # measured torque (Nm, datasheet gain), eq. 7.24
        ("tau_true", "f8"),  # true motor torque, electromagnetic + cogging, state average
        ("i_ref", "f8", (3,)),  # reference current, the controller's table (A)
        ("i_fb", "f8", (3,)),  # feedback current as the controller reads it (A)
        ("i_true", "f8", (3,)),  # true current (A)
        ("duty", "f8", (3,)),  # duty command averaged over the state (PWM pulse width)
        ("v", "f8", (3,)),  # phase voltage (V): applied, averaged over the state
        # (powered), or the measured back EMF at the edge (open circuit)
    ]
)
"""One row of the position-based logs: written on each encoder state change (§6.5.1)."""

TRACE = np.dtype(
    [
        ("i_true", "f8", (3,)),  # true current (A)
        ("i_fb", "f8", (3,)),  # current as the controller reads it (A)
        ("duty", "f8", (3,)),  # duty command
        ("omega", "f8"),  # speed (rad/s)
        ("tau_sens", "f8"),  # sensor output in Nm through u* (noise-free)
        ("tau_h", "f8"),  # true housing torque (Nm)
    ]
)
"""One control sample of the 100 kHz trace (on request)."""

STATS = np.dtype(
    [
        ("n_samples", "i8"),  # control samples simulated
        ("n_logged", "i8"),  # log rows written
        ("duty_max", "f8"),  # largest duty magnitude of a PWM period
        ("n_saturated", "i8"),  # phase-samples at the duty limit
        ("e_emf", "f8"),  # energy into the back EMFs (J)
        ("e_mech", "f8"),  # mechanical work of the electromagnetic torque (J)
        ("done", "?"),  # every log row was written
    ]
)
"""Counters of one run. While a run is under way the kernel writes ``n_samples`` and
``n_logged`` every :data:`PROGRESS_STRIDE` samples, so that another thread can follow it."""

PROGRESS_STRIDE = 1 << 16
"""Control samples between the kernel's progress writes (a power of two)."""
assert PROGRESS_STRIDE & (PROGRESS_STRIDE - 1) == 0

# ---- the drive's motion controller (drive mode) -----------------------------------------
SERVO_OFF = 0  # no motion controller: the reference tables of the current loops (§6.4.3)
SERVO_TORQUE = 1  # the drive's torque command: ``torque_ff`` plus its compensation
SERVO_VELOCITY = 2  # velocity PI on the encoder's estimate -> torque command
SERVO_POSITION = 3  # position P -> velocity PI -> torque command
PROC_NONE = 0  # no calibration procedure runs in the drive
PROC_ODRIVE = 1  # ODrive v0.5.x anticogging calibration: one bin per settled position
PROC_LEARN = 2  # ODrive's on-line learning (auto-anticog): the map follows the velocity error
COMP_NONE = 0  # no compensation map applied
COMP_TORQUE_BINS = 1  # map (Nm) of the bin the position estimate is in, added to the torque
COMP_IQ_LINEAR = 2  # map (A) interpolated on the encoder's count, added to the q current
COMMUTE_FOC = 0  # sinusoidal: the q current on the unit q-axis currents
COMMUTE_TABLES = 1  # reference tables affine in the torque command: A + B tau (A, A/Nm)
MAP_MAX = 4096
"""Bins of a drive's compensation map at most."""

SERVO = np.dtype(
    [
        ("mode", "i8"),  # SERVO_OFF, SERVO_TORQUE, SERVO_VELOCITY, SERVO_POSITION
        ("tick_num", "i8"),  # the drive ticks tick_num times every tick_den samples
        ("tick_den", "i8"),
        ("dt", "f8"),  # the drive's control period (s)
        ("pll_kp", "f8"),  # encoder estimator: position gain (1/s)
        ("pll_ki", "f8"),  # ... and velocity gain (1/s^2)
        ("pll_snap", "?"),  # ... its speed set to 0 below 0.5 dt pll_ki (ODrive's estimator)
        ("pos_gain", "f8"),  # position loop ((rad/s)/rad)
        ("vel_gain", "f8"),  # velocity loop (Nm per rad/s)
        ("vel_int_gain", "f8"),  # velocity integrator (Nm per rad/s per s)
        ("vel_limit", "f8"),  # velocity command limit (rad/s)
        ("torque_limit", "f8"),  # torque command limit (Nm)
        ("kt", "f8"),  # torque per A of q current (Nm/A)
        ("pos_set", "f8"),  # position set-point (rad, from encoder state 0)
        ("vel_set", "f8"),  # velocity set-point (rad/s); the position set-point moves with
        # it in SERVO_POSITION
        ("torque_ff", "f8"),  # torque feed-forward (Nm) ...
        ("torque_ff1", "f8"),  # ... moving to this one (Nm)
        ("t_step", "f8"),  # ... from this time (s)
        ("t_ramp", "f8"),  # ... over this long (s; 0: a step)
        ("commutation", "i8"),  # COMMUTE_FOC or COMMUTE_TABLES
        ("proc", "i8"),  # PROC_NONE, PROC_ODRIVE, PROC_LEARN
        ("comp", "i8"),  # COMP_NONE, COMP_TORQUE_BINS, COMP_IQ_LINEAR
        ("n_bins", "i8"),  # bins of the map over one revolution
        ("cal_pos_thr", "f8"),  # PROC_ODRIVE: position error to sample a bin (rad)
        ("cal_vel_thr", "f8"),  # ... and speed (rad/s)
        ("learn_gain", "f8"),  # PROC_LEARN: A per (rad/s) of velocity error per s
        ("learn_max", "f8"),  # ... each bin's limit (A)
        ("log_stride", "i8"),  # samples between two rows of the drive's log
    ]
)
"""The drive's motion controller and its procedure for one operating point."""

DLOG = np.dtype(
    [
        ("t", "f8"),  # time (s)
        ("pos", "f8"),  # the drive's position estimate (rad)
        ("vel", "f8"),  # the drive's velocity estimate (rad/s)
        ("theta", "f8"),  # true position (rad)
        ("omega", "f8"),  # true speed (rad/s)
        ("torque_cmd", "f8"),  # torque command with its compensation (Nm)
        ("vel_int", "f8"),  # velocity integrator's torque (Nm)
        ("iq_cmd", "f8"),  # q current command (A)
        ("iq_meas", "f8"),  # q current as the drive measures it (A)
        ("tau_true", "f8"),  # true motor torque, electromagnetic + cogging (Nm)
    ]
)
"""One row of the drive's log, every ``log_stride`` samples."""

DSTAT = np.dtype(
    [
        ("bins_done", "i8"),  # PROC_ODRIVE: bins sampled
        ("t_done", "f8"),  # PROC_ODRIVE: time the last bin was sampled (s), else 0
        ("n_ticks", "i8"),  # drive ticks run
        ("n_limited", "i8"),  # ticks with the torque command at its limit
    ]
)
"""Counters of the drive of one run."""
