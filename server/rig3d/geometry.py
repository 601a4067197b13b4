"""The CDU test rig of chapter 6 as a viser scene: ``RigGeometry`` and ``build_rig``.

The layout follows figs 6.1, 6.2 and A.1: the motor and the eddy-current brake share one
shaft on one pair of tapered roller bearings in the housing (§6.3.1), the rotor sits on
the side of the stator away from the bearings, and the housing stands on four piezo force
sensors (PCB 208C01) that form the reaction torque sensor on the 120 mm arm of §7.5.1.

Dimensions the thesis gives carry their source; the others are plausible values chosen to
make the proportions of fig. 6.2 and are marked ``plausible``. Lengths in metres.

Frames: the shaft axis is the scene's x axis, z is up. The rotating parts hang under
``<root>/shaft`` (one rotation about x turns them all); the housing, with the stator,
bearings and sensors, hangs under ``<root>/housing``, which tilts about x by the
housing's (exaggerated) deflection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

# Colours (RGB 0-255).
STEEL = (150, 156, 166)
ALUMINIUM = (196, 200, 206)
COPPER = (184, 115, 51)
MAGNET_N = (200, 60, 60)
MAGNET_S = (60, 90, 200)
HOUSING = (92, 108, 128)
BASE = (70, 74, 80)
ENCODER = (40, 40, 44)
PHASE_COLOURS = ((230, 90, 70), (70, 170, 90), (70, 120, 220))
BAR_Z = 0.10
"""Height of the current bars' zero line above the base plate (m)."""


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


@dataclass(slots=True)
class RigNodes:
    """The scene handles of one rig (viser handles, or any object with the same props)."""

    root: Any
    shaft: Any
    housing: Any
    rotor: Any
    sensors: list[Any] = field(default_factory=list)
    torque_arrow: Any = None
    current_bars: Any = None
    """Batch of the three true phase currents (z scale = current × BAR_M_PER_A)."""
    reference_bars: Any = None
    """Batch of the three reference currents, drawn as wireframes."""
    names: list[str] = field(default_factory=list)


def _quat_x(angle: float) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) of a rotation by ``angle`` about x."""
    return (math.cos(angle / 2), math.sin(angle / 2), 0.0, 0.0)


def _quat_z(angle: float) -> tuple[float, float, float, float]:
    return (math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2))


# viser's cylinders stand along their local z: this turns z onto the shaft axis x.
_Z_TO_X = (math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0)


def _ring_poses(n: int, radius: float, x: float, phase: float = 0.0):
    """Positions and orientations of ``n`` parts evenly spaced on a ring about x."""
    ang = phase + 2 * np.pi * np.arange(n) / n
    pos = np.stack([np.full(n, x), radius * np.cos(ang), radius * np.sin(ang)], axis=1)
    # Each part's local y axis points radially: rotate about x by the ring angle.
    wxyz = np.stack([np.cos(ang / 2), np.sin(ang / 2), 0 * ang, 0 * ang], axis=1)
    return pos, wxyz


def _box_mesh(lx: float, ly: float, lz: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangle faces of a box centred at the origin."""
    v = np.array(
        [
            [sx * lx / 2, sy * ly / 2, sz * lz / 2]
            for sx in (-1, 1)
            for sy in (-1, 1)
            for sz in (-1, 1)
        ],
        dtype=np.float32,
    )
    f = np.array(
        [
            [0, 1, 3],
            [0, 3, 2],
            [4, 6, 7],
            [4, 7, 5],
            [0, 4, 5],
            [0, 5, 1],
            [2, 3, 7],
            [2, 7, 6],
            [0, 2, 6],
            [0, 6, 4],
            [1, 5, 7],
            [1, 7, 3],
        ],
        dtype=np.uint32,
    )
    return v, f


def build_rig(
    scene: Any,
    geom: RigGeometry | None = None,
    *,
    root: str = "/rig",
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> RigNodes:
    """Add one rig under ``root`` to a viser scene (``server.scene`` or ``client.scene``).

    Returns the handles that playback moves: the shaft (rotation about x), the housing
    (deflection about x), the four sensors (colour), the torque arrow and the current bars.
    """
    g = geom or RigGeometry()
    names: list[str] = []

    def named(n: str) -> str:
        names.append(n)
        return n

    zc = g.axis_z
    top = scene.add_frame(named(root), show_axes=False, position=offset)
    scene.add_box(
        named(f"{root}/base"),
        color=BASE,
        dimensions=(g.base_length, g.base_width, g.base_thickness),
        position=(0.0, 0.0, -g.base_thickness / 2),
    )
    # The housing frame sits on the shaft axis, so its deflection turns about the axis.
    housing = scene.add_frame(named(f"{root}/housing"), show_axes=False, position=(0.0, 0.0, zc))
    scene.add_box(
        named(f"{root}/housing/body"),
        color=HOUSING,
        dimensions=(g.housing_length, g.housing_width, g.housing_height),
        opacity=0.55,
    )
    scene.add_box(
        named(f"{root}/housing/foot"),
        color=HOUSING,
        dimensions=(g.sensor_spacing + 0.05, g.arm + 0.05, 0.012),
        position=(0.0, 0.0, -g.housing_height / 2 - 0.006 + 0.012),
    )
    for i, x in enumerate(
        (-g.housing_length / 2 + g.bearing_width / 2, g.housing_length / 2 - g.bearing_width / 2),
        start=1,
    ):
        scene.add_cylinder(
            named(f"{root}/housing/bearing_{i}"),
            radius=g.bearing_od / 2,
            height=g.bearing_width,
            color=STEEL,
            wxyz=_Z_TO_X,
            position=(x, 0.0, 0.0),
        )
    # Stator: yoke ring and 48 teeth carrying copper coils (batched).
    scene.add_cylinder(
        named(f"{root}/housing/stator"),
        radius=g.stator_od / 2,
        height=g.stator_length * 0.6,
        color=STEEL,
        wxyz=_Z_TO_X,
        position=(g.x_stator - g.stator_length * 0.2, 0.0, 0.0),
    )
    r_mid = (g.stator_od + g.stator_id) / 4
    tooth_v, tooth_f = _box_mesh(
        g.stator_length * 0.4,
        (g.stator_od - g.stator_id) / 2,
        math.pi * g.stator_id / g.n_slots * 0.8,
    )
    pos, wxyz = _ring_poses(g.n_slots, r_mid, g.x_stator + g.stator_length * 0.3)
    scene.add_batched_meshes_simple(
        named(f"{root}/housing/stator/coils"),
        vertices=tooth_v,
        faces=tooth_f,
        batched_wxyzs=wxyz,
        batched_positions=pos - np.array([g.x_stator - g.stator_length * 0.2, 0, 0]),
        batched_colors=COPPER,
    )
    sensors = []
    for i, p in enumerate(g.sensor_positions(), start=1):
        sensors.append(
            scene.add_cylinder(
                named(f"{root}/housing/sensor_{i}"),
                radius=g.sensor_d / 2,
                height=g.sensor_h,
                color=(128, 128, 128),
                position=tuple(p),
            )
        )
    # Rotating group on the shaft axis.
    shaft = scene.add_frame(named(f"{root}/shaft"), show_axes=False, position=(0.0, 0.0, zc))
    scene.add_cylinder(
        named(f"{root}/shaft/axle"),
        radius=g.shaft_d / 2,
        height=g.shaft_length,
        color=STEEL,
        wxyz=_Z_TO_X,
        position=(0.0, 0.0, 0.0),
    )
    rotor = scene.add_cylinder(
        named(f"{root}/shaft/rotor"),
        radius=g.rotor_od / 2,
        height=g.rotor_thickness,
        color=STEEL,
        wxyz=_Z_TO_X,
        position=(g.x_rotor, 0.0, 0.0),
    )
    # Rotor magnets on the face towards the stator (axial flux), alternating N and S.
    mag_v, mag_f = _box_mesh(
        g.magnet_thickness,
        (g.rotor_od - g.stator_id) / 2 * 0.9,
        math.pi * g.rotor_od / g.n_magnets * 0.6,
    )
    pos, wxyz = _ring_poses(
        g.n_magnets, r_mid, g.x_rotor - g.rotor_thickness / 2 - g.magnet_thickness / 2
    )
    colours = np.array(
        [MAGNET_N if k % 2 == 0 else MAGNET_S for k in range(g.n_magnets)], dtype=np.uint8
    )
    scene.add_batched_meshes_simple(
        named(f"{root}/shaft/magnets"),
        vertices=mag_v,
        faces=mag_f,
        batched_wxyzs=wxyz,
        batched_positions=pos,
        batched_colors=colours,
    )
    scene.add_cylinder(
        named(f"{root}/shaft/brake_disk"),
        radius=g.brake_radius,
        height=g.brake_thickness,
        color=ALUMINIUM,
        wxyz=_Z_TO_X,
        position=(g.x_brake, 0.0, 0.0),
    )
    # The encoder's code disk turns; a white index mark shows position zero.
    scene.add_cylinder(
        named(f"{root}/shaft/encoder_disk"),
        radius=g.encoder_od / 2 * 0.9,
        height=0.002,
        color=(220, 200, 120),
        wxyz=_Z_TO_X,
        position=(g.x_encoder - g.encoder_width / 2 - 0.002, 0.0, 0.0),
    )
    scene.add_box(
        named(f"{root}/shaft/index_mark"),
        color=(255, 255, 255),
        dimensions=(0.004, 0.004, g.encoder_od * 0.4),
        position=(g.x_encoder - g.encoder_width / 2 - 0.004, 0.0, g.encoder_od * 0.22),
    )
    # Static parts off the housing: encoder body and the brake's magnet rings.
    scene.add_cylinder(
        named(f"{root}/encoder"),
        radius=g.encoder_od / 2,
        height=g.encoder_width,
        color=ENCODER,
        wxyz=_Z_TO_X,
        position=(g.x_encoder, 0.0, zc),
    )
    bm_v, bm_f = _box_mesh(g.brake_magnet_t, g.brake_magnet_l, g.brake_magnet_w)
    n_bm = g.n_brake_pole_pairs
    gap = g.brake_thickness / 2 + 0.002 + g.brake_magnet_t / 2
    p_a, q_a = _ring_poses(n_bm, g.brake_magnet_radius, g.x_brake - gap)
    p_b, q_b = _ring_poses(n_bm, g.brake_magnet_radius, g.x_brake + gap)
    scene.add_batched_meshes_simple(
        named(f"{root}/brake_magnets"),
        vertices=bm_v,
        faces=bm_f,
        batched_wxyzs=np.concatenate([q_a, q_b]),
        batched_positions=np.concatenate([p_a, p_b]) + np.array([0.0, 0.0, zc]),
        batched_colors=np.array([MAGNET_N] * n_bm + [MAGNET_S] * n_bm, dtype=np.uint8),
    )
    # Torque arrow along the shaft axis above the housing; length follows the torque.
    arrow = scene.add_arrows(
        named(f"{root}/torque_arrow"),
        points=np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]], dtype=np.float32),
        colors=(240, 180, 40),
        shaft_radius=0.006,
        head_radius=0.014,
        head_length=0.025,
        position=(0.0, 0.0, zc + g.housing_height / 2 + 0.06),
    )
    # Phase current bars beside the base: solid = true current, wireframe = reference.
    # Unit-height boxes standing on z = 0, one batch each; playback sets their z scale
    # (negative for a negative current), one message per batch and frame.
    bar_v, bar_f = _box_mesh(0.02, 0.02, 1.0)
    bar_v[:, 2] += 0.5
    xs = g.base_length / 2 - 0.03 - 0.035 * (2 - np.arange(3))
    bar_pos = np.stack([xs, np.full(3, -g.base_width / 2 - 0.04), np.full(3, BAR_Z)], 1)
    unit = np.tile([(1.0, 0.0, 0.0, 0.0)], (3, 1))
    colours = np.array(PHASE_COLOURS, dtype=np.uint8)
    bars = scene.add_batched_meshes_simple(
        named(f"{root}/currents/true"),
        vertices=bar_v,
        faces=bar_f,
        batched_wxyzs=unit,
        batched_positions=bar_pos,
        batched_scales=np.tile([1.0, 1.0, 1e-3], (3, 1)),
        batched_colors=colours,
        side="double",
    )
    refs = scene.add_batched_meshes_simple(
        named(f"{root}/currents/reference"),
        vertices=bar_v * np.array([1.3, 1.3, 1.0], dtype=np.float32),
        faces=bar_f,
        batched_wxyzs=unit,
        batched_positions=bar_pos,
        batched_scales=np.tile([1.0, 1.0, 1e-3], (3, 1)),
        batched_colors=colours,
        wireframe=True,
        side="double",
    )
    return RigNodes(
        root=top,
        shaft=shaft,
        housing=housing,
        rotor=rotor,
        sensors=sensors,
        torque_arrow=arrow,
        current_bars=bars,
        reference_bars=refs,
        names=names,
    )


def force_colour(force: float, full_scale: float) -> tuple[int, int, int]:
    """Diverging colour of a sensor force: blue compression, grey zero, red tension.

    ``full_scale`` (N) maps to the saturated colour; larger forces are clipped.
    """
    if not full_scale > 0:
        raise ValueError(f"full_scale must be positive, got {full_scale}")
    s = float(np.clip(force / full_scale, -1.0, 1.0))
    grey = np.array([150.0, 150.0, 150.0])
    end = np.array([215.0, 48.0, 39.0]) if s >= 0 else np.array([49.0, 99.0, 214.0])
    c = grey + abs(s) * (end - grey)
    return (int(round(c[0])), int(round(c[1])), int(round(c[2])))


def quat_x(angle: float) -> tuple[float, float, float, float]:
    """Public alias: quaternion of a rotation by ``angle`` (rad) about the shaft axis."""
    return _quat_x(angle)
