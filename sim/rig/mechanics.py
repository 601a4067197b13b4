"""The shaft and its loads: bearings, eddy-current brake, external drive (§6.3, §7.1.1).

:class:`Mechanics` is the shaft's inertia and bearing friction (§6.3.1), :class:`Brake`
the permanent-magnet eddy-current brake that sets a powered run's speed (eq. B.1,
§7.3), :class:`ExternalDrive` the DC motor and belt that turn the unpowered motor in
the open-circuit tests (§7.1.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._fields import _non_negative, _positive, _Replace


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
