"""The PI current controller: its settings and tuning, and the loops it closes (§6.4.3, §7.2).

:class:`CurrentController` holds the settings of the three phase loops, in floating point
(eqs 7.4–7.7) and in the DSP's fixed-point form (eqs 7.8–7.11);
:meth:`CurrentController.ziegler_nichols` tunes them from an identified plant (§7.2.2)
and :func:`dsp_gains` gives the DSP's integers. :func:`_loop_poles` are the poles of
the loops these settings close on a plant through its true sensor chain, which
:func:`~sim.rig.loop_poles` and :func:`~sim.rig.check_loop_stable` give for a rig.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ._fields import _positive, _Replace

if TYPE_CHECKING:
    from .estimates import Estimates
    from .plant import Plant
    from .sensors import CurrentSensor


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


def _loop_poles(pl: Plant, ctl: CurrentController, cs: CurrentSensor, est: Estimates) -> np.ndarray:
    """Closed-loop poles of each phase's current loop these parts make, one row per phase
    (:func:`~sim.rig.loop_poles` of a rig)."""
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
