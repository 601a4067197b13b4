"""The job kinds, one module each (parameter model, run function, recording hook), and
the registry: kind name -> :class:`~server.jobs.base.JobKind`.

:data:`BUILTIN` is the one list of the built-in kinds; every module's ``KIND`` is in it.
A module that fails to import fails the server's start (a renamed function in ``sim``
is an error, never a kind that silently disappears).
"""

from __future__ import annotations

from ..base import (
    JobCancelled,
    JobKind,
    JobOutput,
    Params,
    Progress,
    RecordContext,
)
from . import calibration, campaign, production, rig, selftest, sensitivity, study, tolerance

BUILTIN: tuple[JobKind, ...] = (
    selftest.KIND,
    study.KIND,
    rig.KIND,
    calibration.KIND,
    sensitivity.KIND,
    campaign.KIND,
    tolerance.KIND,
    production.KIND,
)
"""The built-in kinds, in registration order."""

KINDS: dict[str, JobKind] = {}


def register(kind: JobKind) -> JobKind:
    """Add a kind to the registry (a later registration of the same name replaces it)."""
    if not kind.name or not kind.name.replace("-", "").replace("_", "").isalnum():
        raise ValueError(f"kind name {kind.name!r} must be alphanumeric with - or _")
    KINDS[kind.name] = kind
    return kind


def get_kind(name: str) -> JobKind:
    """The registered kind ``name``; ValueError naming the known kinds otherwise."""
    try:
        return KINDS[name]
    except KeyError:
        raise ValueError(f"unknown job kind {name!r}; registered: {sorted(KINDS)}") from None


for _kind in BUILTIN:
    register(_kind)

__all__ = [
    "BUILTIN",
    "KINDS",
    "JobCancelled",
    "JobKind",
    "JobOutput",
    "Params",
    "Progress",
    "RecordContext",
    "get_kind",
    "register",
]
