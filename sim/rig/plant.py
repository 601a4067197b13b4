"""The inverter and winding of one phase, the truth of the current loop's plant (§6.4, §7.2).

:class:`Plant` holds what the hardware does: the winding's gain and lag behind the
PWM's transport delay (eqs 7.1–7.3), the bus, the dead time. :func:`winding_gain` is the
true gain of the winding that the thesis's identification, read through an imperfect
current chain, reports as 46.3 A (§7.2.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ._fields import _non_negative, _positive, _Replace
from .estimates import Estimates
from .sensors import CurrentSensor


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
