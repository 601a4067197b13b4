"""Jobs: the kind registry, the worker entry point and the manager that runs them."""

from .kinds import KINDS, JobKind, JobOutput, Progress, get_kind, register

__all__ = ["KINDS", "JobKind", "JobOutput", "Progress", "get_kind", "register"]
