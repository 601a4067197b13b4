"""Parameters of the simulated test rig (chapter 6, §7.1–7.3, appendices A and B).

Each physical part of the Charles Darwin University rig is one frozen dataclass whose
fields are the symbols of the maths with the thesis's values as defaults. The rig's
*truth* (how the hardware really behaves: :class:`Plant`, :class:`CurrentSensor`,
:class:`TorqueSensor`, ...) is kept apart from the controller's *estimates* of it
(:class:`Estimates`: the datasheet numbers of §7.4.1) and from the controller's *tuning*
(:class:`CurrentController`, built from estimates by the Ziegler–Nichols rules of §7.2.2).
The differences between truth and estimate are the rig's imperfections; for the current
chain they are the alpha and beta of §5.1.2 (eqs 5.1, 5.2).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field

import numpy as np

from .records import DELAY_MAX


def _positive(obj, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        if not (
            isinstance(v, int | float | np.floating | np.integer) and math.isfinite(v) and v > 0
        ):
            raise ValueError(f"{type(obj).__name__}.{name} must be a positive number, got {v!r}")


def _non_negative(obj, *names: str) -> None:
    for name in names:
        v = getattr(obj, name)
        if not (
            isinstance(v, int | float | np.floating | np.integer) and math.isfinite(v) and v >= 0
        ):
            raise ValueError(
                f"{type(obj).__name__}.{name} must be a non-negative number, got {v!r}"
            )


def _triple(obj, name: str) -> None:
    v = getattr(obj, name)
    try:
        t = tuple(float(x) for x in np.broadcast_to(np.asarray(v, dtype=float), (3,)))
    except (ValueError, TypeError):
        raise ValueError(
            f"{type(obj).__name__}.{name} must be one value or one per phase (3), got {v!r}"
        ) from None
    if not all(math.isfinite(x) for x in t):
        raise ValueError(f"{type(obj).__name__}.{name} must be finite, got {v!r}")
    object.__setattr__(obj, name, t)


class _Replace:
    __slots__ = ()

    def replace(self, **changes):
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


# ----------------------------------------------------------------------------------------
# Current control: inverter + winding, controller settings (§6.4, §7.2)


@dataclass(frozen=True, kw_only=True, slots=True)
class Plant(_Replace):
    """One phase of the full-bridge inverter driving its winding: the truth (§6.4, §7.2.1).

    Each phase has its own H-bridge (full-bridge topology, fig. 6.3), so the three phase
    loops are independent and the star constraint lives only in the reference. In duty
    terms the winding is a first-order lag behind a transport delay,
    ``nu_o di/dt = Ko (d(t - tau_o) - e/V_bus) - i`` with ``e = k_p omega`` the back EMF,
    which the loop sees as a disturbance (eqs 7.1–7.3).

    Parameters
    ----------
    Ko : float
        Steady-state current per unit duty on the bus, ``V_bus / R`` (A), eq. 7.1.
        Default: the winding that the default current chain of phase a, uncalibrated,
        identifies as the thesis's 46.3 A (:func:`winding_gain`; 46.94 A;
        :func:`~sim.rig.plant_identification` reads 46.22 on the default rig, its fit's
        −0.2 % bias).
    nu_o : float
        63 % rise time of the winding, ``L / R`` (s), eq. 7.3.
    tau_o : float
        Delay of the plant as a first-order-plus-delay fit sees it (s), eq. 7.2: 3.0e-5 s,
        3 samples at 100 kHz. Half a sample of it is the PWM holding each duty over its
        period; the rest (2.5 samples) is transport: the ADC's input filter and
        conversion, the computation and the PWM's shadow-register update.
    V_bus : float
        DC bus voltage (V), §6.1.
    t_dead : float
        Inverter dead time per switching edge (s); with both legs of an H-bridge switching
        it costs ``2 t_dead f_pwm`` of duty against the current (IR2110 + IRF2907, §6.4.2).
    V_drop : float
        Extra voltage drop per conducting device (V). The MOSFETs' on-resistance is part
        of ``Ko``, so this is 0 by default.
    duty_max : float
        Largest duty magnitude the bridge can apply (bootstrap gate drivers need some
        off-time every period).
    i_dz : float
        Current (A) over which the dead-time error changes sign (the PWM current ripple).
    """

    Ko: float = field(default_factory=lambda: winding_gain(CurrentSensor(), Estimates()))
    nu_o: float = 1.1e-3  # eq. 7.3
    tau_o: float = 3.0e-5  # eq. 7.2
    V_bus: float = 24.0
    t_dead: float = 100e-9
    V_drop: float = 0.0
    duty_max: float = 0.95
    i_dz: float = 0.1

    def __post_init__(self) -> None:
        _positive(self, "Ko", "nu_o", "V_bus", "duty_max", "i_dz", "tau_o")
        _non_negative(self, "t_dead", "V_drop")
        if self.duty_max > 1.0:
            raise ValueError(
                f"Plant.duty_max cannot exceed 1 (full bus voltage), got {self.duty_max}"
            )

    def transport(self, ts: float) -> tuple[int, float]:
        """Transport delay behind the PWM hold, ``tau_o - ts/2``, as whole samples and the
        weight of the older of the two duties a step then straddles."""
        d = self.tau_o / ts - 0.5
        D = int(math.floor(d + 1e-9))
        f = min(max(d - D, 0.0), 1.0)
        a = math.exp(-ts / self.nu_o)
        w1 = (a ** (1.0 - f) - a) / (1.0 - a)  # exact first-order step, input switching at f ts
        return D, w1

    @property
    def R(self) -> float:
        """Loop resistance of one phase (Ω): winding, MOSFETs and wiring."""
        return self.V_bus / self.Ko

    @property
    def L(self) -> float:
        """Phase inductance (H), ``nu_o R``."""
        return self.nu_o * self.R


@dataclass(frozen=True, kw_only=True, slots=True)
class CurrentController(_Replace):
    """PI current loop settings, one loop per phase at ``f_s`` (§6.4.3, §7.2.2).

    The error is the reference table entry minus the ADC reading, both in ADC counts
    (the table is converted to counts off-line, §6.4.3). In the floating-point form the
    duty is ``d = Kp (e + ts/Ti sum e)`` with ``e`` in A (counts times ``w*``). In the
    DSP's fixed-point form (fig. 6.5, eqs 7.8–7.11) the proportional path is
    ``Kp_dsp e`` in Q``p_shift`` and the integral ``sum Ki_dsp e`` in Q``i_shift``;
    the shifts move the binary point (fig. 6.5: ``Vy = Vu 2^-5``), and the result, in
    current-equivalent counts, is written to the PWM compare registers around
    ``pwm_bias`` (fig. 6.5's 300 counts is each leg's 50 % point), which quantises the
    duty to ``1 / pwm_bias``.

    Parameters
    ----------
    f_s : float
        Control (and PWM) frequency (Hz), §7.2.
    Kp : float
        Proportional gain (duty per A), eq. 7.5.
    Ti : float
        Integral time (s), eq. 7.7.
    fixed_point : bool
        Run the DSP's integer form instead of the floating-point one.
    Kp_dsp, p_shift : int
        Fixed-point proportional gain and its shift, eqs 7.8–7.9 (23 >> 5).
    Ki_dsp, i_shift : int
        Fixed-point integral gain per sample and its shift, eqs 7.10–7.11 (327 >> 12).
    pwm_bias : int
        PWM compare counts of half a period (fig. 6.5).
    """

    f_s: float = 100e3
    Kp: float = 0.72  # eq. 7.5
    Ti: float = 9e-5  # eq. 7.7
    fixed_point: bool = True
    Kp_dsp: int = 23  # eq. 7.9
    p_shift: int = 5  # eq. 7.8
    Ki_dsp: int = 327  # eq. 7.11
    i_shift: int = 12  # eq. 7.10
    pwm_bias: int = 300  # fig. 6.5

    def __post_init__(self) -> None:
        _positive(self, "f_s", "Kp", "Ti")
        for name in ("Kp_dsp", "Ki_dsp", "pwm_bias"):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or v < 1:
                raise ValueError(f"CurrentController.{name} must be a positive integer, got {v!r}")
            object.__setattr__(self, name, int(v))
        for name in ("p_shift", "i_shift"):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or not 0 <= v <= 24:
                raise ValueError(f"CurrentController.{name} must be an integer in 0..24, got {v!r}")
            object.__setattr__(self, name, int(v))
        if self.p_shift > self.i_shift:
            raise ValueError("CurrentController: p_shift must not exceed i_shift")
        object.__setattr__(self, "fixed_point", bool(self.fixed_point))

    @property
    def ts(self) -> float:
        """Control sample time (s)."""
        return 1.0 / self.f_s

    @property
    def gains(self) -> tuple[float, float]:
        """Effective ``(Kp, Ki ts)`` of the form in use (duty per A, duty per A·sample)."""
        if self.fixed_point:
            return self.Kp_dsp / 2.0**self.p_shift, self.Ki_dsp / 2.0**self.i_shift
        return self.Kp, self.Kp * self.ts / self.Ti

    @classmethod
    def ziegler_nichols(
        cls, *, Ko: float, tau_o: float, nu_o: float, f_s: float = 100e3, **settings
    ) -> CurrentController:
        """PI tuning by the Ziegler–Nichols reaction-curve rules (§7.2.2).

        ``Kp = 0.9 nu_o / (Ko tau_o)`` (eq. 7.4), ``Ti = 3 tau_o`` (eq. 7.6), and the DSP
        integers of :func:`dsp_gains` (eqs 7.8–7.11).
        """
        for name, v in (("Ko", Ko), ("tau_o", tau_o), ("nu_o", nu_o), ("f_s", f_s)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"ziegler_nichols: {name} must be positive, got {v!r}")
        Kp = 0.9 * nu_o / (Ko * tau_o)  # eq. 7.4
        Ti = 3.0 * tau_o  # eq. 7.6
        p_shift = settings.pop("p_shift", 5)
        i_shift = settings.pop("i_shift", 12)
        Kp_dsp, Ki_dsp = dsp_gains(Kp=Kp, Ti=Ti, f_s=f_s, p_shift=p_shift, i_shift=i_shift)
        return cls(
            f_s=f_s,
            Kp=Kp,
            Ti=Ti,
            Kp_dsp=Kp_dsp,
            p_shift=p_shift,
            Ki_dsp=Ki_dsp,
            i_shift=i_shift,
            **settings,
        )


def dsp_gains(
    *, Kp: float, Ti: float, f_s: float = 100e3, p_shift: int = 5, i_shift: int = 12
) -> tuple[int, int]:
    """Fixed-point PI gains of the DSP, truncated as a C cast does (eqs 7.8–7.11).

    ``Kp_dsp = Kp 2^p_shift`` (eq. 7.8) and ``Ki_dsp = Kp / Ti 2^i_shift ts`` (eq. 7.10;
    the thesis prints ``Kp_dsp`` there, but its 327 is the value with ``Kp``:
    0.72 / 9e-5 · 2^12 · 1e-5 = 327.7). With the thesis's 0.72 and 9e-5: 23 and 327.
    """
    Kp_dsp = max(1, int(Kp * 2**p_shift))  # eq. 7.8
    Ki_dsp = max(1, int(Kp / Ti * 2**i_shift / f_s))  # eq. 7.10
    return Kp_dsp, Ki_dsp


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


def _loop_poles(pl: Plant, ctl: CurrentController, cs: CurrentSensor, est: Estimates) -> np.ndarray:
    """:func:`loop_poles` of the parts that make the loop."""
    a = math.exp(-ctl.ts / pl.nu_o)
    D, w1 = pl.transport(ctl.ts)
    kp, kits = ctl.gains
    den = np.convolve([1.0, -a], [1.0, -1.0])  # (np.polymul would drop leading zeros)
    out = []
    for g in cs.G / est.G_star:
        b = pl.Ko * (1.0 - a) * g
        num = np.r_[np.zeros(D + 1), b * (1.0 - w1), b * w1]
        loop = np.convolve(num, [kp + kits, -kp])
        char = np.zeros(max(den.size, loop.size))
        char[: den.size] += den
        char[: loop.size] += loop
        out.append(np.roots(np.trim_zeros(char, "b")))
    return np.array(out)


@functools.lru_cache(maxsize=64)
def _loop_radius(pl: Plant, ctl: CurrentController, cs: CurrentSensor, est: Estimates) -> float:
    """Largest closed-loop pole radius of the loops these parts make: every powered batch
    checks it, so the roots are found once per rig, not once per batch."""
    return float(np.max(np.abs(_loop_poles(pl, ctl, cs, est))))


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


# ----------------------------------------------------------------------------------------
# Sensors


@dataclass(frozen=True, kw_only=True, slots=True)
class CurrentSensor(_Replace):
    """Current sensor chain LEM LTS-25NP → divider → 12-bit ADC, per phase: the truth.

    Nominally (eqs 7.12–7.16) ``0.625 V / 25 A`` at the sensor, ``2/3`` in the divider and
    ``4096 counts / 3 V`` in the F2812's ADC: 22.76 counts/A about 2.5 V = 2275.6 counts.
    Each phase's parts deviate from nominal within their datasheet limits
    (:mod:`sim.rig.tolerance`): the LEM's accuracy of ±0.7 % and output of 2.5 V ± 25 mV
    (LTS 25-NP), 1 % divider resistors, and the F2812 ADC's gain (±200 LSB) and offset
    (±80 LSB) errors common to its channels with ±8 LSB channel-to-channel variation. The
    thesis calibrates none of them (§7.4.1 uses the datasheet scaling), and neither does the
    controller here (it uses the numbers of :class:`Estimates`): they are the alpha and
    beta of §5.1.2. The defaults are one rig drawn within those limits — draw 103 of
    ``PartTolerances().draw_many(200, seed=12345)``, the median rig of
    :func:`sim.campaign.tolerance.tolerance_study` by uncalibrated TDM ripple only (its
    common offset, 0.52 A, is the 13th percentile of the draws; its differential offset,
    1.49 A, the 77th; the draws are uniform to the limits, a pessimistic reading of them)
    — giving alpha 1.011–1.020 and beta −0.01 to +1.51 A (common ADC gain and offset
    errors move every phase's zero).

    Parameters
    ----------
    S_lem : float
        Nominal LEM sensitivity (V/A), eq. 7.12.
    V_ref : float
        LEM output at 0 A (V), §7.4.1.
    r_div : float
        Nominal divider ratio, eq. 7.13.
    counts_per_V : float
        Nominal ADC gain (counts/V), eq. 7.14.
    e_lem, e_div : 3 floats
        Relative gain error of each phase's LEM and divider.
    e_adc : float
        Relative gain error of the ADC, common to the phases.
    V_os : 3 floats
        LEM output offset at 0 A beyond ``V_ref`` (V).
    n_os : 3 floats
        ADC channel offsets (counts).
    noise : float
        RMS noise of a conversion (counts): the sensor's analog output is susceptible to
        the inverter's switching noise (§6.4.2).
    bits : int
        ADC resolution (12, §6.4.3).
    """

    S_lem: float = 0.625 / 25.0  # eq. 7.12
    V_ref: float = 2.5
    r_div: float = 2.0 / 3.0  # eq. 7.13
    counts_per_V: float = 4096.0 / 3.0  # eq. 7.14
    # draw 103 of PartTolerances().draw_many(200, seed=12345), see sim.rig.tolerance
    e_lem: tuple[float, float, float] = (0.001526944, 0.000334638, 0.006573052)
    e_div: tuple[float, float, float] = (0.003596234, -0.001273810, 0.000976401)
    e_adc: float = -0.016742842
    V_os: tuple[float, float, float] = (0.005214581, -0.014245463, 0.010386575)
    n_os: tuple[float, float, float] = (25.977390, 20.322717, 25.762335)
    noise: float = 1.0
    bits: int = 12

    def __post_init__(self) -> None:
        _positive(self, "S_lem", "V_ref", "r_div", "counts_per_V")
        _non_negative(self, "noise")
        for name in ("e_lem", "e_div", "V_os", "n_os"):
            _triple(self, name)
        if not math.isfinite(self.e_adc) or abs(self.e_adc) >= 0.5:
            raise ValueError(
                f"CurrentSensor.e_adc must be a small relative error, got {self.e_adc!r}"
            )
        if any(abs(e) >= 0.5 for e in self.e_lem + self.e_div):
            raise ValueError("CurrentSensor: gain errors must be small relative errors")
        if isinstance(self.bits, bool) or int(self.bits) != self.bits or not 8 <= self.bits <= 16:
            raise ValueError(f"CurrentSensor.bits must be an integer in 8..16, got {self.bits!r}")

    @property
    def n_max(self) -> int:
        """Largest ADC reading (counts)."""
        return 2**self.bits - 1

    @property
    def G(self) -> np.ndarray:
        """True gain of each phase's chain (counts/A), eq. 7.16 with the parts' errors."""
        e = np.asarray(self.e_lem), np.asarray(self.e_div)
        return (
            self.S_lem * (1 + e[0]) * self.r_div * (1 + e[1]) * self.counts_per_V * (1 + self.e_adc)
        )

    @property
    def o(self) -> np.ndarray:
        """True reading of each phase at 0 A (counts), cf. eq. 7.19."""
        V0 = self.V_ref + np.asarray(self.V_os)
        return V0 * self.r_div * (1 + np.asarray(self.e_div)) * self.counts_per_V * (
            1 + self.e_adc
        ) + np.asarray(self.n_os)


ENCODER_STATES_MAX = 1 << 20
"""Most encoder states per revolution the rig takes (the motor files' own limit)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class Encoder(_Replace):
    """Absolute encoder of ``n_states`` states per mechanical revolution (§6.4.2, §6.5.2).

    Its state at the mechanical angle ``theta`` is ``floor(theta n_states / 2 pi) mod
    n_states`` (:meth:`state`): the same quantisation whatever the resolution, and the
    motor's tables are indexed by it. With ``n_states = 2**n`` it is a Gray-code encoder
    like the rig's PCA ANHM-30RR-MAA1/4096 (4096 states): it outputs the reflected binary
    code of its state, one bit changing per state, and the interface PCB's XOR chain
    converts the code back to binary before logging (§6.5.2, :mod:`sim.rig.gray`). A
    reflected binary code is cyclic only over a power of two (from ``N - 1`` back to
    ``0`` more than one bit changes otherwise), so an encoder of any other ``N`` is a
    general absolute (or index-referenced incremental) encoder whose output is the state
    itself.

    Parameters
    ----------
    n_states : int
        States per mechanical revolution, 8 .. 2**20 (4096: the thesis's encoder).
    """

    n_states: int = 4096  # PCA ANHM-30RR-MAA1/4096, §6.4.2

    def __post_init__(self) -> None:
        n = self.n_states
        if (
            isinstance(n, bool)
            or not isinstance(n, int | np.integer)
            or not 8 <= n <= ENCODER_STATES_MAX
        ):
            raise ValueError(
                f"Encoder.n_states must be an integer in 8..{ENCODER_STATES_MAX}, got {n!r}"
            )
        object.__setattr__(self, "n_states", int(n))

    @property
    def n_enc(self) -> int:
        """States per mechanical revolution."""
        return self.n_states

    @property
    def gray(self) -> bool:
        """Whether the encoder outputs Gray code (``n_states`` a power of two, §6.5.2)."""
        return self.n_states & (self.n_states - 1) == 0

    @property
    def bits(self) -> int | None:
        """Bits of the Gray code (``log2 n_states``), ``None`` for a binary encoder."""
        return self.n_states.bit_length() - 1 if self.gray else None

    @property
    def kind(self) -> str:
        """What the encoder is, for reports."""
        if self.gray:
            return f"{self.bits}-bit Gray-code absolute encoder ({self.n_states} states)"
        return f"absolute encoder of {self.n_states} states (binary output)"

    def state(self, theta) -> np.ndarray:
        """Encoder state of the mechanical angle ``theta`` (rad):
        ``floor(theta n_states / 2 pi) mod n_states``."""
        th = np.asarray(theta, dtype=float)
        return np.mod(np.floor(th * (self.n_states / (2.0 * math.pi))), self.n_states).astype(
            np.int64
        )


@dataclass(frozen=True, kw_only=True, slots=True)
class TorqueSensor(_Replace):
    """Reaction torque sensor: the housing on four piezo force sensors (§6.5.2): the truth.

    The housing carries the stator and the bearings; its reaction torque is the motor's
    torque (eq. 3.3, electromagnetic plus cogging) less the bearing friction. The
    housing rests on the piezos like a mass on a spring, first natural frequency
    ``f_n`` (modal analysis, appendix B.2) with light damping ``zeta``; the piezos lose
    the DC part (first-order high-pass, ``tau_hp``). Only the fraction ``share`` of the
    housing torque flows through the piezos (the rest through the mounting bolts'
    parallel stiffness): the overall gain the thesis found, about 0.8 (§7.5.1, fig. 7.5's
    slope 0.82). The DAQ reads the summed signal with noise and 16-bit quantisation.

    Parameters
    ----------
    S : float
        Force sensor sensitivity PCB 208C01 (V/N), eq. 7.20 (calibration certificate).
    arm : float
        Moment arm of the sensors on the housing base (m), eq. 7.21.
    share : float
        Fraction of the housing torque the sensors carry (overall gain, §7.5.1).
    f_n : float
        First natural frequency of the housing on the sensors (Hz), appendix B.2.
    zeta : float
        Damping ratio of that mode.
    tau_hp : float
        Time constant of the piezo chain's DC loss (s).
    noise : float
        RMS noise of the measured torque at each logged sample (Nm).
    V_lsb : float
        DAQ resolution on the torque channel (V): 16 bits over ±10 V (NI PCI-6259).
    """

    S: float = 0.109  # eq. 7.20
    arm: float = 0.120  # eq. 7.21
    share: float = 0.80  # §7.5.1
    f_n: float = 756.0  # appendix B.2
    zeta: float = 0.03
    tau_hp: float = 5.0
    noise: float = 1.5e-3
    V_lsb: float = 20.0 / 65536

    def __post_init__(self) -> None:
        _positive(self, "S", "arm", "share", "f_n", "zeta", "tau_hp")
        _non_negative(self, "noise", "V_lsb")

    @property
    def gain_V(self) -> float:
        """True volts out per Nm on the housing, ``share S / arm`` (cf. eqs 7.21–7.22)."""
        return self.share * self.S / self.arm

    def response(self, f_hz: np.ndarray) -> np.ndarray:
        """Continuous-time transfer function from housing torque to sensed torque."""
        s = 2j * np.pi * np.asarray(f_hz, dtype=float)
        wn = 2 * np.pi * self.f_n
        res = wn**2 / (s**2 + 2 * self.zeta * wn * s + wn**2)
        hp = s * self.tau_hp / (1 + s * self.tau_hp)
        return res * hp


@dataclass(frozen=True, kw_only=True, slots=True)
class DAQ(_Replace):
    """Data acquisition of the phase voltages for the back-EMF test (§6.5.2, §7.1.1).

    Parameters
    ----------
    v_noise : float
        RMS noise of a phase-voltage reading (V).
    v_lsb : float
        Resolution of a phase-voltage reading (V): 16 bits over ±1 V (NI PCI-6259).
    """

    v_noise: float = 0.2e-3
    v_lsb: float = 2.0 / 65536

    def __post_init__(self) -> None:
        _non_negative(self, "v_noise", "v_lsb")


# ----------------------------------------------------------------------------------------
# Mechanics and load


@dataclass(frozen=True, kw_only=True, slots=True)
class Mechanics(_Replace):
    """Motor and eddy-current brake disk on one shaft and one pair of bearings (§6.3.1).

    Parameters
    ----------
    J_rotor : float
        Inertia of the axial-flux rotor with its magnets, hub and shaft (kg·m²): about
        1.8 kg with the magnets at 0.09 m.
    J_disk : float
        Inertia of the brake's 2024 aluminium disk, radius 0.1 m and 5 mm thick (kg·m²),
        appendix B.1.
    T_c : float
        Coulomb friction of the tapered roller bearings with contactless seals (Nm).
    b : float
        Viscous friction (Nm·s/rad).
    """

    J_rotor: float = 15e-3
    J_disk: float = 2.2e-3
    T_c: float = 0.04
    b: float = 1.0e-3

    def __post_init__(self) -> None:
        _positive(self, "J_rotor", "J_disk")
        _non_negative(self, "T_c", "b")

    @property
    def J(self) -> float:
        """Total inertia on the shaft (kg·m²)."""
        return self.J_rotor + self.J_disk

    def friction(self, omega: float) -> float:
        """Bearing friction torque at speed omega (Nm), opposing the motion."""
        return float(np.sign(omega) * self.T_c + self.b * omega)


@dataclass(frozen=True, kw_only=True, slots=True)
class Brake(_Replace):
    """Permanent-magnet eddy-current brake (§6.3, appendix B.1).

    Schieber's low-speed model (eq. B.1) gives the torque of one pole on the disk,
    ``T = 1/2 sigma delta omega pi r^2 m^2 B_z^2 (1 - (r/a)^2 / (1 - (m/a)^2)^2)``,
    proportional to speed. The ten N48 magnets face each other in pairs across the disk,
    five poles; fig. B.2's range of 3–9 Nm at 0.5 Hz over the thesis's ranges of sigma
    and B_z is that of five poles. The brake strength is set by the phase between the
    two magnet rings: ``strength`` in [0, 1] multiplies the torque (``B_z^2``), 1 with
    opposite poles aligned. sigma is taken mid-range of the 2024 aluminium data and B_z
    inside the supplier's 0.8–1.1 T so that the largest torque at 0.5 Hz, with the
    bearing friction, is the 5 Nm the thesis found (§7.3).

    Parameters
    ----------
    sigma : float
        Disk conductivity (S/m), 1.734e7–2.764e7 for 2024 aluminium (appendix B.1).
    delta : float
        Disk thickness (m).
    r : float
        Equivalent radius of a 50 × 30 mm magnet (m), eq. B.2.
    m : float
        Distance of the disk axis to the pole face centre (m).
    a : float
        Disk radius (m).
    B_z : float
        Air-gap flux density at full strength (T), 0.8–1.1 T.
    n_poles : int
        Number of poles acting on the disk.
    """

    sigma: float = 2.2e7
    delta: float = 0.005
    r: float = 0.022  # eq. B.2
    m: float = 0.075
    a: float = 0.100
    B_z: float = 0.9476
    n_poles: int = 5

    def __post_init__(self) -> None:
        _positive(self, "sigma", "delta", "r", "m", "a", "B_z")
        if not self.m + self.r <= self.a:
            raise ValueError("Brake: the magnets (m + r) must lie on the disk (radius a)")
        if isinstance(self.n_poles, bool) or int(self.n_poles) != self.n_poles or self.n_poles < 1:
            raise ValueError(f"Brake.n_poles must be a positive integer, got {self.n_poles!r}")

    @property
    def c(self) -> float:
        """Brake torque per unit speed at full strength (Nm·s/rad), eq. B.1 times poles."""
        geom = 1.0 - (self.r / self.a) ** 2 / (1.0 - (self.m / self.a) ** 2) ** 2
        return (
            self.n_poles
            * 0.5
            * self.sigma
            * self.delta
            * math.pi
            * self.r**2
            * self.m**2
            * self.B_z**2
            * geom
        )  # eq. B.1

    def torque(self, omega, strength: float = 1.0):
        """Brake torque (Nm) at speed omega (rad/s) and strength in [0, 1], eq. B.1."""
        if not 0.0 <= strength <= 1.0:
            raise ValueError(f"brake strength must be in [0, 1], got {strength}")
        return strength * self.c * np.asarray(omega, dtype=float)


@dataclass(frozen=True, kw_only=True, slots=True)
class ExternalDrive(_Replace):
    """DC motor turning the unpowered test motor through a belt (§7.1.1, fig. 7.1).

    Two v-belt pulleys and a large o-ring; quantities are referred to the test motor's
    shaft. The DC motor runs on a fixed voltage: a speed source behind its torque–speed
    slope ``B_d``; the o-ring is a spring ``K_belt`` with damping ``C_belt``. The cogging
    torque drives the test rotor against this compliant drive, which gives the speed
    ripple the thesis saw in the raw back EMF (fig. 7.2).

    Parameters
    ----------
    J_d : float
        Inertia of the DC motor and pulleys referred to the test shaft (kg·m²).
    B_d : float
        Torque–speed slope of the DC motor referred to the test shaft (Nm·s/rad).
    K_belt : float
        Torsional stiffness of the belt referred to the test shaft (Nm/rad).
    C_belt : float
        Belt damping (Nm·s/rad).
    ratio : float
        Speed ratio DC motor : test motor (for reports).
    """

    J_d: float = 0.02
    B_d: float = 2.0
    K_belt: float = 60.0
    C_belt: float = 0.15
    ratio: float = 20.0

    def __post_init__(self) -> None:
        _positive(self, "J_d", "B_d", "K_belt", "ratio")
        _non_negative(self, "C_belt")


# ----------------------------------------------------------------------------------------
# Estimates and the rig


@dataclass(frozen=True, kw_only=True, slots=True)
class Estimates(_Replace):
    """The controller's and the analyst's datasheet estimates (§7.4.1).

    Parameters
    ----------
    G_star : float
        Estimated current chain gain (counts/A), eq. 7.16; ``w* = 1/G_star`` (eq. 7.18).
    o_star : float
        Estimated current chain offset (counts), eq. 7.19.
    u_star : float
        Estimated torque transducer gain (Nm/V), eq. 7.23.
    """

    G_star: float = 22.8  # eq. 7.16
    o_star: float = 2276.0  # eq. 7.19
    u_star: float = 1.10  # eq. 7.23

    def __post_init__(self) -> None:
        _positive(self, "G_star", "o_star", "u_star")

    @property
    def w_star(self) -> float:
        """Estimated current per ADC count (A/count), eqs 7.17–7.18."""
        return 1.0 / self.G_star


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


KO_IDENTIFIED = 46.3
"""Eq. 7.1's plant gain (A per unit duty) as the thesis identified it through its chain."""


def winding_gain(
    cs: CurrentSensor, est: Estimates, *, Ko_identified: float = KO_IDENTIFIED
) -> float:
    """True ``Ko`` of the winding that the current chain ``cs`` identifies as
    ``Ko_identified`` (eq. 7.1).

    The plant identification (§7.2.1) reads the current through phase a's chain with the
    controller's estimate ``w*``: ``1/alpha_a`` of the truth (eq. 5.1), so the true gain
    is ``Ko_identified alpha_a`` with ``alpha_a = G*/G_a``.
    """
    return float(Ko_identified * (est.G_star / cs.G)[0])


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
