"""The motor and the rig warming over a run (§9.1.2's temperature).

- Copper winding: ``R(T) = R_0 (1 + a_Cu dT)``, ``a_Cu = +0.39 %/K`` (annealed copper,
  0.00393 /K at 20 °C, IEC 60028). The rig's winding is ``nu_o di/dt = Ko d - i`` with
  ``Ko = V_bus / R`` and ``nu_o = L / R`` (eqs 7.1, 7.3): both divide by ``1 + a_Cu dT``.
- NdFeB magnets: the remanence ``B_r(T) = B_r0 (1 + a_Br dT)``, ``a_Br = −0.12 %/K`` (the
  reversible temperature coefficient of sintered NdFeB's remanence that typical grade
  data sheets give, −0.10 to −0.13 %/K). The back EMF is proportional to the magnets'
  flux, ``K(T) = K_0 (1 + a_Br dT)``; the cogging torque to the co-energy of the air
  gap, the square of that flux, ``tau_cog(T) = tau_cog0 (1 + a_Br dT)^2`` (−9.4 % at
  +40 K where the back EMF is −4.8 %).
"""

from __future__ import annotations

from ..motor import Motor
from ..rig import Rig

A_COPPER = 0.0039
"""Winding resistance per kelvin (1/K)."""
A_REMANENCE = -0.0012
"""NdFeB remanence per kelvin (1/K)."""


def warm_motor(motor: Motor, dT: float) -> Motor:
    """The motor ``dT`` kelvin warmer: back EMF and cogging from its magnets' remanence."""
    k = 1.0 + A_REMANENCE * float(dT)
    return Motor(P=motor.P, K=motor.K * k, tau_cog=motor.tau_cog * k * k, name=motor.name)


def warm_rig(rig: Rig, dT: float) -> Rig:
    """The rig with its motor's winding ``dT`` kelvin warmer (resistance up, eqs 7.1, 7.3)."""
    r = 1.0 + A_COPPER * float(dT)
    return rig.replace(plant=rig.plant.replace(Ko=rig.plant.Ko / r, nu_o=rig.plant.nu_o / r))
