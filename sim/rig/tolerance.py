"""The current chain's part tolerances and rigs drawn within them (§6.4.2, §7.4.1).

The datasheet scaling of §7.4.1 (eqs 7.12–7.19: 22.8 counts/A about 2276 counts) is exact
only for nominal parts. Each part of the chain deviates within its datasheet limit, and the
thesis says of none of them that it was trimmed or calibrated:

=======================  ==============  ==============================================
part                     limit           source
=======================  ==============  ==============================================
LEM gain                 ±0.7 %          LTS 25-NP accuracy at I_PN
LEM output at 0 A        ±25 mV (±1 A)   LTS 25-NP: 2.5 V ± 25 mV
divider resistors        ±1 %            assumed (common metal film): the thesis is silent
F2812 ADC gain           ±200 LSB        TMS320F2812 data sheet, internal reference
F2812 ADC offset         ±80 LSB         TMS320F2812 data sheet
channel-to-channel gain  ±8 LSB          TMS320F2812 data sheet
channel-to-channel off.  ±8 LSB          TMS320F2812 data sheet
=======================  ==============  ==============================================

The ADC's gain and offset errors are common to the three phases (one converter core); its
gain error also acts on the 1.67 V bias every phase sits on, so it moves the zero-current
reading by up to ±111 counts (±4.9 A). In the full-bridge topology (§6.4.1) the phases are
independent, so a common offset drives a zero-sequence current whose torque is the offset
times ``sum_p k_p``, the back EMF's triplen harmonics; an offset that differs between
phases gives torque at the fundamental, a gain that differs at the second (§3.3.2, figs
C.10–C.11).

:meth:`PartTolerances.draw` draws each deviation uniformly within its limit (the datasheet
limits are bounds, not spreads; a uniform draw is the pessimistic reading of them, so the
rigs drawn are worse than typical hardware). "Channel-to-channel ±8 LSB" is read as each
channel within ±8 LSB of the common value, so two channels may differ by up to 16 LSB.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._fields import _non_negative
from .params import Rig
from .plant import KO_IDENTIFIED, winding_gain
from .sensors import CurrentSensor


@dataclass(frozen=True, kw_only=True, slots=True)
class PartTolerances:
    """Datasheet limits of the current chain's parts (module table).

    Parameters
    ----------
    lem_gain : float
        LEM sensitivity error (relative).
    lem_offset_V : float
        LEM output at 0 A beyond 2.5 V (V).
    resistor : float
        Tolerance of each of the divider's two resistors (relative).
    adc_gain_lsb, adc_offset_lsb : float
        F2812 overall gain error (LSB at full scale) and offset error (LSB), common to the
        channels.
    channel_gain_lsb, channel_offset_lsb : float
        F2812 channel-to-channel gain and offset variation (LSB).
    full_scale : int
        ADC codes at full scale (4096).
    """

    lem_gain: float = 0.007
    lem_offset_V: float = 0.025
    resistor: float = 0.01
    adc_gain_lsb: float = 200.0
    adc_offset_lsb: float = 80.0
    channel_gain_lsb: float = 8.0
    channel_offset_lsb: float = 8.0
    full_scale: int = 4096

    def __post_init__(self) -> None:
        _non_negative(
            self,
            "lem_gain",
            "lem_offset_V",
            "resistor",
            "adc_gain_lsb",
            "adc_offset_lsb",
            "channel_gain_lsb",
            "channel_offset_lsb",
        )
        if self.resistor >= 0.5 or self.lem_gain >= 0.5:
            raise ValueError("PartTolerances: relative tolerances must be small")

    @property
    def divider_limit(self) -> float:
        """Largest relative error of the 2/3 divider ``R2 / (R1 + R2)``:
        ``(1 - 2/3) (x2 - x1)`` with ``|x| <= resistor``, plus the channel gain variation."""
        return 2.0 * self.resistor / 3.0 + self.channel_gain_lsb / self.full_scale

    def draw(self, rng: np.random.Generator, base: CurrentSensor | None = None) -> CurrentSensor:
        """One current chain with every deviation drawn uniformly within its limit.

        ``e_div`` carries the divider and the channel's gain variation, ``e_adc`` the
        common ADC gain, ``n_os`` the common ADC offset plus the channel's.
        """
        base = CurrentSensor() if base is None else base
        fs = self.full_scale

        def u(limit: float, n: int = 3) -> np.ndarray:
            return rng.uniform(-limit, limit, n)

        R = u(self.resistor, 6).reshape(2, 3)  # top and bottom resistor of each divider
        e_div = (R[1] - R[0]) / 3.0 + u(self.channel_gain_lsb / fs)
        e_lem = u(self.lem_gain)
        e_adc = float(u(self.adc_gain_lsb / fs, 1)[0])
        V_os = u(self.lem_offset_V)
        n_os = float(u(self.adc_offset_lsb, 1)[0]) + u(self.channel_offset_lsb)
        return base.replace(
            e_lem=tuple(e_lem),
            e_div=tuple(e_div),
            e_adc=e_adc,
            V_os=tuple(V_os),
            n_os=tuple(n_os),
        )

    def draw_many(self, n: int, *, seed: int = 0) -> list[CurrentSensor]:
        """``n`` chains from one seeded generator (draw k is the same for any n > k)."""
        if int(n) != n or n < 1:
            raise ValueError(f"draw_many: n must be a positive integer, got {n!r}")
        rng = np.random.default_rng(seed)
        return [self.draw(rng) for _ in range(int(n))]

    def violations(self, cs: CurrentSensor) -> list[str]:
        """The deviations of ``cs`` outside these limits (empty if it is a legal part set)."""
        fs = self.full_scale
        out = []
        checks = (
            ("e_lem", np.abs(cs.e_lem), self.lem_gain),
            ("e_div", np.abs(cs.e_div), self.divider_limit),
            ("e_adc", np.abs([cs.e_adc]), self.adc_gain_lsb / fs),
            ("V_os", np.abs(cs.V_os), self.lem_offset_V),
        )
        for name, v, lim in checks:
            if np.any(v > lim * (1 + 1e-9)):
                out.append(f"{name} {np.round(v, 6).tolist()} beyond ±{lim:.6g}")
        n_os = np.asarray(cs.n_os)
        common = float(np.mean(n_os))
        if abs(common) > self.adc_offset_lsb + self.channel_offset_lsb:
            lim = self.adc_offset_lsb + self.channel_offset_lsb
            out.append(
                f"n_os common {common:.3g} beyond ±{lim:g} LSB "
                f"({self.adc_offset_lsb:g} offset + {self.channel_offset_lsb:g} channel)"
            )
        if np.ptp(n_os) > 2 * self.channel_offset_lsb:
            out.append(f"n_os spread {np.ptp(n_os):.3g} beyond 2 × {self.channel_offset_lsb:g} LSB")
        return out


def with_chain(rig: Rig, cs: CurrentSensor, *, Ko_identified: float = KO_IDENTIFIED) -> Rig:
    """``rig`` with the current chain ``cs`` and the winding that chain identifies as eq.
    7.1's ``Ko_identified``: the identification (§7.2.1) reads the current through phase
    a's chain, ``1/alpha_a`` of the truth, so the true ``Ko`` is ``Ko_identified alpha_a``."""
    Ko = winding_gain(cs, rig.estimates, Ko_identified=Ko_identified)
    return rig.replace(current_sensor=cs, plant=rig.plant.replace(Ko=Ko))
