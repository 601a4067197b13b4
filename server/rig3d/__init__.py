"""The 3D view of the test rig (figs 6.1, 6.2, A.1) in viser, replaying stored rig runs."""

from .geometry import RigGeometry
from .replay import Frame, Replay
from .scene import RigNodes, build_rig, force_colour

__all__ = ["Frame", "Replay", "RigGeometry", "RigNodes", "build_rig", "force_colour"]
