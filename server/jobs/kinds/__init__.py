"""The job kinds, one module each (parameter model, run function, recording hook), and
the registry: kind name -> :class:`~ripplelab.server.jobs.base.JobKind`.

:data:`BUILTIN` is the one list of the built-in kinds; every module's ``KIND`` is in it.
A module that fails to import fails the server's start (a renamed function in ``sim``
is an error, never a kind that silently disappears).
"""

from __future__ import annotations

from ..base import (
    JobCancelled,
    JobKind,
    JobOutput,
    Page,
    Params,
    Progress,
    RecordContext,
)
from . import (
    calibration,
    campaign,
    online,
    peers,
    production,
    rig,
    selftest,
    sensitivity,
    study,
    tolerance,
)

BUILTIN: tuple[JobKind, ...] = (
    selftest.KIND,
    study.KIND,
    rig.KIND,
    campaign.KIND,
    tolerance.KIND,
    calibration.KIND,
    sensitivity.KIND,
    production.KIND,
    peers.KIND,
    online.KIND,
)
"""The built-in kinds, in registration order (their pages appear in the navigation in
this order)."""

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


def result_pages() -> list[Page]:
    """The pages that show the registered kinds' results, each once, in registration order."""
    pages: dict[str, Page] = {}
    for k in KINDS.values():
        if k.page is not None:
            pages.setdefault(k.page.name, k.page)
    return list(pages.values())


def kinds_on_page(page: str) -> list[str]:
    """The kinds whose results the page ``page`` shows, in registration order."""
    return [k.name for k in KINDS.values() if k.page is not None and k.page.name == page]


def kinds_replaying(what: str) -> list[str]:
    """The kinds whose jobs the 3D rig replays as ``what`` (``"run"`` or ``"runs"``)."""
    return [k.name for k in KINDS.values() if k.replay == what]


for _kind in BUILTIN:
    register(_kind)

__all__ = [
    "BUILTIN",
    "KINDS",
    "JobCancelled",
    "JobKind",
    "JobOutput",
    "Page",
    "Params",
    "Progress",
    "RecordContext",
    "get_kind",
    "kinds_on_page",
    "kinds_replaying",
    "register",
    "result_pages",
]
