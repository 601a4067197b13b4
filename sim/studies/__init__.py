"""Studies that reproduce the thesis's tables and figures as plain data."""

from .chapter4 import STUDIES
from .result import StudyResult

__all__ = ["STUDIES", "StudyResult", "run_study"]


def run_study(name: str) -> StudyResult:
    """Run a study by its registry name (``table-4.2``, ``fig-4.5``, ...)."""
    if name not in STUDIES:
        raise ValueError(f"study: unknown study {name!r}; choose one of {sorted(STUDIES)}")
    return STUDIES[name]()
