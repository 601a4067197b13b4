"""Parameters of the simulated test rig (chapter 6, §7.1–7.3, appendices A and B).

Each physical part of the Charles Darwin University rig is one frozen dataclass whose
fields are the symbols of the maths with the thesis's values as defaults. The rig's
*truth* (how the hardware really behaves: :class:`Plant`, :class:`CurrentSensor`,
:class:`TorqueSensor`, ...) is kept apart from the controller's *estimates* of it
(:class:`Estimates`: the datasheet numbers of §7.4.1) and from the controller's *tuning*
(:class:`CurrentController`, built from estimates by the Ziegler–Nichols rules of §7.2.2).
The differences between truth and estimate are the rig's imperfections; for the current
chain they are the alpha and beta of §5.1.2 (eqs 5.1, 5.2).

The parts live in one module each: :mod:`~sim.rig.plant` (inverter and winding),
:mod:`~sim.rig.controller` (PI settings, tuning and the loops' poles),
:mod:`~sim.rig.sensors` (current chain, encoder, torque sensor, DAQ),
:mod:`~sim.rig.mechanics` (shaft, brake, external drive) and :mod:`~sim.rig.estimates`.
This module assembles them into a :class:`Rig`, checks the current loops a rig closes
(:func:`loop_poles`, :func:`check_loop_stable`) and gives the presets; it re-exports the
parts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ._fields import _positive, _Replace
from .controller import CurrentController, _loop_poles, _loop_radius, dsp_gains
from .estimates import Estimates
from .mechanics import Brake, ExternalDrive, Mechanics
from .plant import KO_IDENTIFIED, Plant, winding_gain
from .records import DELAY_MAX
from .sensors import DAQ, ENCODER_STATES_MAX, CurrentSensor, Encoder, TorqueSensor

__all__ = [
    "DAQ",
    "ENCODER_STATES_MAX",
    "KO_IDENTIFIED",
    "PRESETS",
    "Brake",
    "CurrentController",
    "CurrentSensor",
    "Encoder",
    "Estimates",
    "ExternalDrive",
    "LoadCogging",
    "Mechanics",
    "Plant",
    "Rig",
    "TorqueSensor",
    "cdu_rig",
    "check_loop_stable",
    "dsp_gains",
    "loop_poles",
    "rig_for",
    "winding_gain",
]


@dataclass(frozen=True, kw_only=True, slots=True)
class LoadCogging(_Replace):
    """Cogging that changes with load (§3.2.5): off by default.

    Saturation of the stator teeth under current changes the slotting permeance the magnets
    see, so "cogging" is not quite independent of current (Gieras and Wing, Dai et al.,
    §3.2.5). First order: the cogging waveform scales with the instantaneous
    electromagnetic torque, ``tau_cog(theta) (1 + kappa tau_em / T_ref)``. The open-circuit
    test (§7.4.3) then measures the unloaded cogging, and the PTD's per-set-point cogging
    (§5.2.2, fig. 7.22) differs between set-points by about ``± 0.4 kappa`` over 1–5 Nm on
    top of the decoupling's own error. On the default rig the thesis's residual form shows
    ±4.0 % at ``kappa = 0`` and ±6.6 % at 0.1; fig. 7.22's ±6–8 %, which the thesis reads as
    determination error (§8.2.1), would mean ``kappa`` of about 0.08–0.15 if its excess
    were all physics.

    Parameters
    ----------
    kappa : float
        Relative change of the cogging at ``T_ref`` of electromagnetic torque.
    T_ref : float
        Torque the change is quoted at (Nm).
    """

    kappa: float = 0.0
    T_ref: float = 5.0

    def __post_init__(self) -> None:
        _positive(self, "T_ref")
        if not (math.isfinite(self.kappa) and abs(self.kappa) < 1.0):
            raise ValueError(
                f"LoadCogging.kappa must be a small relative change, got {self.kappa!r}"
            )


@dataclass(frozen=True, kw_only=True, slots=True)
class Rig(_Replace):
    """The whole simulated test rig: truth, estimates and controller settings.

    Parameters
    ----------
    plant : Plant
    controller : CurrentController
    current_sensor : CurrentSensor
    encoder : Encoder
    torque_sensor : TorqueSensor
    daq : DAQ
    mechanics : Mechanics
    brake : Brake
    drive : ExternalDrive
    estimates : Estimates
    load_cogging : LoadCogging
        Load-dependent cogging (§3.2.5), off by default.
    name : str
    """

    plant: Plant = field(default_factory=Plant)
    controller: CurrentController = field(default_factory=CurrentController)
    current_sensor: CurrentSensor = field(default_factory=CurrentSensor)
    encoder: Encoder = field(default_factory=Encoder)
    torque_sensor: TorqueSensor = field(default_factory=TorqueSensor)
    daq: DAQ = field(default_factory=DAQ)
    mechanics: Mechanics = field(default_factory=Mechanics)
    brake: Brake = field(default_factory=Brake)
    drive: ExternalDrive = field(default_factory=ExternalDrive)
    estimates: Estimates = field(default_factory=Estimates)
    load_cogging: LoadCogging = field(default_factory=LoadCogging)
    name: str = "rig"

    def __post_init__(self) -> None:
        for name, cls in (
            ("plant", Plant),
            ("controller", CurrentController),
            ("current_sensor", CurrentSensor),
            ("encoder", Encoder),
            ("torque_sensor", TorqueSensor),
            ("daq", DAQ),
            ("mechanics", Mechanics),
            ("brake", Brake),
            ("drive", ExternalDrive),
            ("estimates", Estimates),
            ("load_cogging", LoadCogging),
        ):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"Rig.{name} must be a {cls.__name__}")
        ts = self.controller.ts
        # the kernel's delay ring holds whole delays up to DELAY_MAX behind the PWM hold
        hi = DELAY_MAX + 0.5
        if not 0.5 * ts <= self.plant.tau_o <= hi * ts:
            raise ValueError(
                f"Plant.tau_o ({self.plant.tau_o:.3g} s) must lie between half a control "
                f"sample and {hi:g} samples ({0.5 * ts:.3g} .. {hi * ts:.3g} s)"
            )

    @property
    def alpha(self) -> np.ndarray:
        """Current scaling error per phase, ``w_p / w*_p`` (eq. 5.1 without the torque
        sensor's ``u_p / u*_p``): the true current is ``alpha i_ref + beta``."""
        return self.estimates.G_star / self.current_sensor.G

    @property
    def beta(self) -> np.ndarray:
        """Current offset error per phase, ``w_p (o*_p - o_p)`` in A (eq. 5.2 without the
        torque sensor's ``u_p / u*_p``)."""
        return (self.estimates.o_star - self.current_sensor.o) / self.current_sensor.G

    @property
    def torque_gain(self) -> float:
        """Overall measured/true torque gain at low frequency, ``u / u*`` (§7.5.1)."""
        return self.estimates.u_star * self.torque_sensor.gain_V

    def max_torque(self, f_hz: float) -> float:
        """Largest torque set-point the brake can hold at ``f_hz`` (Nm), §7.3."""
        w = 2.0 * math.pi * f_hz
        return self.brake.c * w + self.mechanics.friction(w)


def loop_poles(rig: Rig) -> np.ndarray:
    """Closed-loop poles of each phase's current loop, one row per phase.

    The plant is the exact sampled first-order lag (eqs 7.1, 7.3) behind the PWM hold
    and the transport delay of ``tau_o - ts/2`` (eq. 7.2), seen through the phase's true
    sensor gain relative to the controller's estimate; the controller is the PI
    ``Kp + Ki ts / (1 - z^-1)`` of the form in use (eqs 7.4–7.11). In powers of
    ``z^-1`` the characteristic polynomial is
    ``(1 - a z^-1)(1 - z^-1) + z^-(D+1) (b1 + b2 z^-1) (Kp + Ki ts - Kp z^-1)``.
    """
    return _loop_poles(rig.plant, rig.controller, rig.current_sensor, rig.estimates)


def check_loop_stable(rig: Rig) -> float:
    """Raise ValueError if a current loop is unstable; return the largest pole radius."""
    rad = _loop_radius(rig.plant, rig.controller, rig.current_sensor, rig.estimates)
    if not rad < 1.0:
        kp, kits = rig.controller.gains
        raise ValueError(
            f"current controller: the PI gains (Kp = {kp:.4g} duty/A, Ki ts = {kits:.4g}) "
            f"make the current loop unstable on this plant (largest closed-loop pole "
            f"|z| = {rad:.4f} >= 1; eqs 7.1-7.7)"
        )
    return rad


def cdu_rig() -> Rig:
    """The default rig, after the CDU experimental setup of chapter 6.

    Thesis values everywhere they are given; imperfections within the parts' datasheet
    limits: a current chain drawn within them (:class:`CurrentSensor`: alpha 1.011–1.020,
    beta −0.01 to +1.51 A, from the uncalibrated F2812 ADC and the LEMs' offsets), a
    torque sensor that sees 80 % of the torque (§7.5.1), 1 count RMS of ADC noise, the
    housing resonance at 756 Hz.
    """
    cs, est = CurrentSensor(), Estimates()
    return Rig(plant=Plant(Ko=winding_gain(cs, est)), current_sensor=cs, estimates=est, name="cdu")


def ideal_current_sensors(rig: Rig) -> Rig:
    """``rig`` with current chains that read true: no gain, offset or divider errors,
    and the controller's estimates equal to the chains' gain and offset (``alpha = 1``,
    ``beta = 0``, eqs 5.1–5.2); the ADC's noise and quantisation are kept."""
    cs = rig.current_sensor.replace(
        e_lem=(0.0, 0.0, 0.0),
        e_div=(0.0, 0.0, 0.0),
        e_adc=0.0,
        V_os=(0.0, 0.0, 0.0),
        n_os=(0.0, 0.0, 0.0),
    )
    est = rig.estimates.replace(G_star=float(cs.G[0]), o_star=float(cs.o[0]))
    return rig.replace(current_sensor=cs, estimates=est)


def rig_for(motor, rig: Rig | None = None) -> Rig:
    """``rig`` (default :func:`cdu_rig`) with an encoder of the motor's table length.

    The motor's tables are indexed by encoder state, so the encoder has ``motor.n_enc``
    states: Gray-coded when that is a power of two, binary otherwise (:class:`Encoder`).
    Every other part of the rig is kept.
    """
    rig = cdu_rig() if rig is None else rig
    if not isinstance(rig, Rig):
        raise ValueError("rig must be a sim.rig.Rig")
    n = int(motor.n_enc)
    if rig.encoder.n_states == n:
        return rig
    return rig.replace(encoder=rig.encoder.replace(n_states=n))


PRESETS = {"cdu": cdu_rig}
