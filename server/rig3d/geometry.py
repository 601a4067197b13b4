"""The CDU test rig of chapter 6 in figures: ``RigGeometry``, its dimensions.

The layout follows figs 6.1, 6.2 and A.1: the motor and the eddy-current brake share one
shaft on one pair of tapered roller bearings in the housing (§6.3.1), the rotor sits on
the side of the stator away from the bearings, and the housing stands on four piezo force
sensors (PCB 208C01) that form the reaction torque sensor on the 120 mm arm of §7.5.1.
:mod:`.scene` builds the viser scene from it.

Dimensions the thesis gives carry their source; the others are plausible values chosen to
make the proportions of fig. 6.2 and are marked ``plausible``. Lengths in metres; the
shaft axis is x, z is up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, kw_only=True, slots=True)
class RigGeometry:
    """Dimensions of the rig (m) and the counts of its repeated parts.

    Parameters
    ----------
    shaft_d : float
        Shaft diameter at the encoder, 30 mm (§6.3.2: "an encoder for a 30mm diameter
        axle").
    shaft_length : float
        Shaft length (plausible).
    bearing_bore, bearing_od, bearing_width : float
        SKF 40×80 tapered roller bearings (appendix A.1); width 19.75 mm from SKF's
        30208 (plausible reading of "40x80").
    n_slots : int
        Stator slots, 48 (§7.4.3: 48 slots / 8 pole pairs gives the 6th electrical
        cogging harmonic).
    n_magnets : int
        Rotor magnets, 16 (appendix A.1: "16 pole").
    stator_od, stator_id, stator_length : float
        Axial-flux stator (plausible: the motor's dimensions are not given).
    rotor_od, rotor_thickness, magnet_thickness : float
        Rotor disk and its magnets (plausible).
    brake_radius, brake_thickness, brake_magnet_radius : float
        Eddy-current disk radius a = 0.1 m and thickness 5 mm, pole face centres at
        m = 0.075 m (appendix B.1, the rig's ``Brake``).
    brake_magnet_l, brake_magnet_w, brake_magnet_t : float
        Rectangular N48 brake magnets 50 × 30 mm (eq. B.2); thickness plausible.
    n_brake_pole_pairs : int
        Five pole pairs: ten magnets facing each other across the disk (appendix B.1).
    arm : float
        Distance between the two rows of force sensors, the 120 mm moment arm of the
        reaction torque sensor (eq. 7.21).
    sensor_spacing : float
        Distance between the two sensors of one row along the shaft (plausible).
    sensor_d, sensor_h : float
        PCB 208C01 body, about 16 mm across and 16 mm high (plausible).
    housing_width, housing_length, housing_height : float
        Housing block (plausible).
    base_length, base_width, base_thickness : float
        Welded base plate (plausible).
    encoder_od, encoder_width : float
        PCA ANHM-30 hollow-shaft absolute encoder, 4096 states (plausible size).
    n_enc : int
        Encoder states per revolution, 4096 (§6.3.2).
    """

    shaft_d: float = 0.030
    shaft_length: float = 0.42
    bearing_bore: float = 0.040
    bearing_od: float = 0.080
    bearing_width: float = 0.01975
    n_slots: int = 48
    n_magnets: int = 16
    stator_od: float = 0.200
    stator_id: float = 0.090
    stator_length: float = 0.035
    rotor_od: float = 0.200
    rotor_thickness: float = 0.010
    magnet_thickness: float = 0.005
    brake_radius: float = 0.100
    brake_thickness: float = 0.005
    brake_magnet_radius: float = 0.075
    brake_magnet_l: float = 0.050
    brake_magnet_w: float = 0.030
    brake_magnet_t: float = 0.012
    n_brake_pole_pairs: int = 5
    arm: float = 0.120
    sensor_spacing: float = 0.120
    sensor_d: float = 0.016
    sensor_h: float = 0.016
    housing_width: float = 0.240
    housing_length: float = 0.100
    housing_height: float = 0.240
    base_length: float = 0.520
    base_width: float = 0.300
    base_thickness: float = 0.015
    n_enc: int = 4096
    encoder_od: float = 0.075
    encoder_width: float = 0.025

    def __post_init__(self) -> None:
        for name in ("n_slots", "n_magnets", "n_brake_pole_pairs", "n_enc"):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or v < 1:
                raise ValueError(f"RigGeometry.{name} must be a positive integer, got {v!r}")
        if self.n_magnets % 2:
            raise ValueError("RigGeometry.n_magnets must be even (north and south poles)")
        if not self.brake_magnet_radius + self.brake_magnet_l / 2 <= self.brake_radius + 0.02:
            raise ValueError("RigGeometry: the brake magnets must face the brake disk")

    # Heights and stations along the shaft, derived once from the dimensions.
    @property
    def axis_z(self) -> float:
        """Height of the shaft axis above the top of the base plate."""
        return self.sensor_h + self.housing_height / 2

    @property
    def ring_radius(self) -> float:
        """Radius of the ring of stator teeth and of rotor magnets: mid-way between the
        stator's bore and its outer diameter."""
        return (self.stator_od + self.stator_id) / 4

    @property
    def x_stator(self) -> float:
        """Station of the stator's centre on the shaft."""
        return self.housing_length / 2 + self.stator_length / 2

    @property
    def x_rotor(self) -> float:
        """Station of the rotor disk, on the side of the stator away from the bearings."""
        return self.housing_length / 2 + self.stator_length + 0.004 + self.rotor_thickness / 2

    @property
    def x_brake(self) -> float:
        """Station of the eddy-current disk, beyond the bearings (plausible)."""
        return -self.housing_length / 2 - 0.070

    @property
    def x_encoder(self) -> float:
        """Station of the encoder at the shaft's end (plausible)."""
        return -self.shaft_length / 2 + self.encoder_width / 2

    def sensor_positions(self) -> np.ndarray:
        """Sensor centres in the housing frame (4, 3): two rows at y = ±arm/2."""
        sx, sy = self.sensor_spacing / 2, self.arm / 2
        z = -self.axis_z + self.sensor_h / 2
        return np.array([[-sx, -sy, z], [sx, -sy, z], [-sx, sy, z], [sx, sy, z]])

    def sensor_forces(self, tau: float | np.ndarray) -> np.ndarray:
        """Force on each sensor (N) from the reaction torque ``tau`` (Nm) on the housing.

        The torque about the shaft loads the two rows in opposite senses:
        ``F_i = sign(y_i) tau / (n |y_i|)``, so that ``sum(y_i F_i) = tau`` (eq. 7.21).
        """
        y = self.sensor_positions()[:, 1]
        tau = np.asarray(tau, dtype=float)
        return np.sign(y) * tau[..., None] / (len(y) * np.abs(y))
