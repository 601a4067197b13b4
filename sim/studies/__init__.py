"""Studies that reproduce the thesis's tables and figures as plain data."""

from .cdu_cogging import cogging_rms_for_current_increase
from .chapter4 import STUDIES
from .result import StudyResult

__all__ = ["STUDIES", "StudyResult", "cogging_rms_for_current_increase", "run_study"]


def run_study(name: str) -> StudyResult:
    """Run a study by its registry name (``table-4.2``, ``fig-4.5``, ...)."""
    if name not in STUDIES:
        raise ValueError(f"study: unknown study {name!r}; choose one of {sorted(STUDIES)}")
    return STUDIES[name]()
