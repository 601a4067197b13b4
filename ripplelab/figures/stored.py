"""A succeeded job's stored results, as each kind's figures module reads them.

Every kind with figures has, in its figures module, ``job_figures(job: StoredJob) ->
FigureSet`` (and, where the Compare view overlays more than its metrics, ``compare_item(job)
-> dict``, the item :func:`ripplelab.figures.compare.compare_figures` takes). They read the
job through this protocol only; the server's artifact store implements it
(``ripplelab.server.stored``), a test's fake does too. A builder never sees a request, a row
or a file path.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any, Protocol

import numpy as np


class StoredJob(Protocol):
    """What a figures module may ask of a stored job.

    Attributes
    ----------
    id : int
        The job's id (for the titles: ``job 7, TDM at 3 Nm, 1 Hz``).
    params : dict
        The parameters the job ran with.
    """

    id: int
    params: dict[str, Any]

    def summary(self) -> dict[str, Any]:
        """The job's ``summary.json``; ValueError if it is missing or cannot be read."""
        ...

    def arrays(
        self, names: Iterable[str], *, required: Iterable[str] = ()
    ) -> dict[str, np.ndarray]:
        """The stored arrays ``names`` by name, in that order, those not stored left out;
        ValueError if one of ``required`` is not stored or an array cannot be read."""
        ...

    def all_arrays(self, *, skip: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
        """Every stored array whose name does not start with one of ``skip``."""
        ...

    def metrics(self) -> dict[str, float | None]:
        """The job's scalar metrics by key."""
        ...

    def pole_pairs(self) -> int:
        """The pole pairs of the motor the job ran on; ValueError if it cannot be told."""
        ...


__all__ = ["StoredJob"]
