"""Jobs: the kinds (one module each, :mod:`server.jobs.kinds`), the worker entry point and
the manager that runs them."""

from .base import JobKind, JobOutput, Progress
from .kinds import KINDS, get_kind, register

__all__ = ["KINDS", "JobKind", "JobOutput", "Progress", "get_kind", "register"]
