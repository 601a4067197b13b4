"""The rig's sensors, as the hardware behaves (§6.4.2, §6.4.3, §6.5.2, §7.4.1).

:class:`CurrentSensor` is each phase's chain from the LEM to the 12-bit ADC with its
parts' errors (eqs 7.12–7.16), :class:`Encoder` the absolute encoder that indexes every
table, :class:`TorqueSensor` the housing on its piezos (appendix B.2), :class:`DAQ` the
card that reads the phase voltages in the back-EMF test (§7.1.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._fields import _non_negative, _positive, _Replace, _triple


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
    controller here (it uses the numbers of :class:`~sim.rig.Estimates`): they are the
    alpha and beta of §5.1.2. The defaults are one rig drawn within those limits — draw 103 of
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
