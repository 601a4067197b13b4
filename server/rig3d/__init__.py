"""The 3D view of the test rig (figs 6.1, 6.2, A.1) in viser, replaying stored rig runs."""

from .geometry import RigGeometry, RigNodes, build_rig, force_colour
from .replay import Frame, Replay

__all__ = ["Frame", "Replay", "RigGeometry", "RigNodes", "build_rig", "force_colour"]
