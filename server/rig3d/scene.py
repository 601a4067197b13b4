"""The CDU test rig as a viser scene: ``build_rig`` and the handles playback moves.

The parts and their places come from :class:`~.geometry.RigGeometry` (figs 6.1, 6.2,
A.1). Frames: the shaft axis is the scene's x axis, z is up. The rotating parts hang under
``<root>/shaft`` (one rotation about x turns them all); the housing, with the stator,
bearings and sensors, hangs under ``<root>/housing``, which tilts about x by the
housing's (exaggerated) deflection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .geometry import RigGeometry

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
    s = _Builder(scene, root)
    top = scene.add_frame(s.named(root), show_axes=False, position=offset)
    scene.add_box(
        s.named(f"{root}/base"),
        color=BASE,
        dimensions=(g.base_length, g.base_width, g.base_thickness),
        position=(0.0, 0.0, -g.base_thickness / 2),
    )
    housing = _add_housing(s, g)
    _add_stator(s, g)
    sensors = _add_sensors(s, g)
    shaft, rotor = _add_shaft(s, g)
    _add_shaft_disks(s, g)
    _add_fixed_parts(s, g)
    arrow = _add_torque_arrow(s, g)
    bars, refs = _add_current_bars(s, g)
    return RigNodes(
        root=top,
        shaft=shaft,
        housing=housing,
        rotor=rotor,
        sensors=sensors,
        torque_arrow=arrow,
        current_bars=bars,
        reference_bars=refs,
        names=s.names,
    )


@dataclass(slots=True)
class _Builder:
    """The scene a rig is added to, its root node's name and the names added so far."""

    scene: Any
    root: str
    names: list[str] = field(default_factory=list)

    def named(self, name: str) -> str:
        """``name`` (a full node path), recorded in :attr:`names`."""
        self.names.append(name)
        return name

    def node(self, path: str) -> str:
        """The full name of the node ``path`` under the rig's root, recorded."""
        return self.named(f"{self.root}/{path}")


def _add_housing(s: _Builder, g: RigGeometry) -> Any:
    """The housing frame on the shaft axis (its deflection turns about the axis), its
    body, the foot on the sensors and the two bearings; returns the frame."""
    housing = s.scene.add_frame(s.node("housing"), show_axes=False, position=(0.0, 0.0, g.axis_z))
    s.scene.add_box(
        s.node("housing/body"),
        color=HOUSING,
        dimensions=(g.housing_length, g.housing_width, g.housing_height),
        opacity=0.55,
    )
    s.scene.add_box(
        s.node("housing/foot"),
        color=HOUSING,
        dimensions=(g.sensor_spacing + 0.05, g.arm + 0.05, 0.012),
        position=(0.0, 0.0, -g.housing_height / 2 - 0.006 + 0.012),
    )
    for i, x in enumerate(
        (-g.housing_length / 2 + g.bearing_width / 2, g.housing_length / 2 - g.bearing_width / 2),
        start=1,
    ):
        s.scene.add_cylinder(
            s.node(f"housing/bearing_{i}"),
            radius=g.bearing_od / 2,
            height=g.bearing_width,
            color=STEEL,
            wxyz=_Z_TO_X,
            position=(x, 0.0, 0.0),
        )
    return housing


def _add_stator(s: _Builder, g: RigGeometry) -> None:
    """The stator in the housing: yoke ring and the teeth carrying copper coils (one
    batch)."""
    x_yoke = g.x_stator - g.stator_length * 0.2
    s.scene.add_cylinder(
        s.node("housing/stator"),
        radius=g.stator_od / 2,
        height=g.stator_length * 0.6,
        color=STEEL,
        wxyz=_Z_TO_X,
        position=(x_yoke, 0.0, 0.0),
    )
    tooth_v, tooth_f = _box_mesh(
        g.stator_length * 0.4,
        (g.stator_od - g.stator_id) / 2,
        math.pi * g.stator_id / g.n_slots * 0.8,
    )
    pos, wxyz = _ring_poses(g.n_slots, g.ring_radius, g.x_stator + g.stator_length * 0.3)
    s.scene.add_batched_meshes_simple(
        s.node("housing/stator/coils"),
        vertices=tooth_v,
        faces=tooth_f,
        batched_wxyzs=wxyz,
        batched_positions=pos - np.array([x_yoke, 0, 0]),
        batched_colors=COPPER,
    )


def _add_sensors(s: _Builder, g: RigGeometry) -> list[Any]:
    """The four force sensors under the housing; returns their handles."""
    return [
        s.scene.add_cylinder(
            s.node(f"housing/sensor_{i}"),
            radius=g.sensor_d / 2,
            height=g.sensor_h,
            color=(128, 128, 128),
            position=tuple(p),
        )
        for i, p in enumerate(g.sensor_positions(), start=1)
    ]


def _add_shaft(s: _Builder, g: RigGeometry) -> tuple[Any, Any]:
    """The rotating group on the shaft axis: axle, rotor disk and its magnets on the face
    towards the stator (axial flux), alternating N and S; returns the group and the
    rotor."""
    shaft = s.scene.add_frame(s.node("shaft"), show_axes=False, position=(0.0, 0.0, g.axis_z))
    s.scene.add_cylinder(
        s.node("shaft/axle"),
        radius=g.shaft_d / 2,
        height=g.shaft_length,
        color=STEEL,
        wxyz=_Z_TO_X,
        position=(0.0, 0.0, 0.0),
    )
    rotor = s.scene.add_cylinder(
        s.node("shaft/rotor"),
        radius=g.rotor_od / 2,
        height=g.rotor_thickness,
        color=STEEL,
        wxyz=_Z_TO_X,
        position=(g.x_rotor, 0.0, 0.0),
    )
    mag_v, mag_f = _box_mesh(
        g.magnet_thickness,
        (g.rotor_od - g.stator_id) / 2 * 0.9,
        math.pi * g.rotor_od / g.n_magnets * 0.6,
    )
    pos, wxyz = _ring_poses(
        g.n_magnets, g.ring_radius, g.x_rotor - g.rotor_thickness / 2 - g.magnet_thickness / 2
    )
    colours = np.array(
        [MAGNET_N if k % 2 == 0 else MAGNET_S for k in range(g.n_magnets)], dtype=np.uint8
    )
    s.scene.add_batched_meshes_simple(
        s.node("shaft/magnets"),
        vertices=mag_v,
        faces=mag_f,
        batched_wxyzs=wxyz,
        batched_positions=pos,
        batched_colors=colours,
    )
    return shaft, rotor


def _add_shaft_disks(s: _Builder, g: RigGeometry) -> None:
    """The brake disk and the encoder's code disk on the shaft, with a white index mark
    that shows position zero."""
    s.scene.add_cylinder(
        s.node("shaft/brake_disk"),
        radius=g.brake_radius,
        height=g.brake_thickness,
        color=ALUMINIUM,
        wxyz=_Z_TO_X,
        position=(g.x_brake, 0.0, 0.0),
    )
    s.scene.add_cylinder(
        s.node("shaft/encoder_disk"),
        radius=g.encoder_od / 2 * 0.9,
        height=0.002,
        color=(220, 200, 120),
        wxyz=_Z_TO_X,
        position=(g.x_encoder - g.encoder_width / 2 - 0.002, 0.0, 0.0),
    )
    s.scene.add_box(
        s.node("shaft/index_mark"),
        color=(255, 255, 255),
        dimensions=(0.004, 0.004, g.encoder_od * 0.4),
        position=(g.x_encoder - g.encoder_width / 2 - 0.004, 0.0, g.encoder_od * 0.22),
    )


def _add_fixed_parts(s: _Builder, g: RigGeometry) -> None:
    """Static parts off the housing: the encoder's body and the brake's two magnet rings
    facing each other across the disk."""
    zc = g.axis_z
    s.scene.add_cylinder(
        s.node("encoder"),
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
    s.scene.add_batched_meshes_simple(
        s.node("brake_magnets"),
        vertices=bm_v,
        faces=bm_f,
        batched_wxyzs=np.concatenate([q_a, q_b]),
        batched_positions=np.concatenate([p_a, p_b]) + np.array([0.0, 0.0, zc]),
        batched_colors=np.array([MAGNET_N] * n_bm + [MAGNET_S] * n_bm, dtype=np.uint8),
    )


def _add_torque_arrow(s: _Builder, g: RigGeometry) -> Any:
    """The torque arrow along the shaft axis above the housing (playback sets its
    length from the torque)."""
    return s.scene.add_arrows(
        s.node("torque_arrow"),
        points=np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]], dtype=np.float32),
        colors=(240, 180, 40),
        shaft_radius=0.006,
        head_radius=0.014,
        head_length=0.025,
        position=(0.0, 0.0, g.axis_z + g.housing_height / 2 + 0.06),
    )


def _add_current_bars(s: _Builder, g: RigGeometry) -> tuple[Any, Any]:
    """The phase current bars beside the base: solid for the true current, wireframe for
    the reference. Unit-height boxes standing on z = 0, one batch each; playback sets
    their z scale (negative for a negative current), one message per batch and frame."""
    bar_v, bar_f = _box_mesh(0.02, 0.02, 1.0)
    bar_v[:, 2] += 0.5
    xs = g.base_length / 2 - 0.03 - 0.035 * (2 - np.arange(3))
    common = {
        "faces": bar_f,
        "batched_wxyzs": np.tile([(1.0, 0.0, 0.0, 0.0)], (3, 1)),
        "batched_positions": np.stack(
            [xs, np.full(3, -g.base_width / 2 - 0.04), np.full(3, BAR_Z)], 1
        ),
        "batched_scales": np.tile([1.0, 1.0, 1e-3], (3, 1)),
        "batched_colors": np.array(PHASE_COLOURS, dtype=np.uint8),
        "side": "double",
    }
    bars = s.scene.add_batched_meshes_simple(s.node("currents/true"), vertices=bar_v, **common)
    refs = s.scene.add_batched_meshes_simple(
        s.node("currents/reference"),
        vertices=bar_v * np.array([1.3, 1.3, 1.0], dtype=np.float32),
        wireframe=True,
        **common,
    )
    return bars, refs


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
