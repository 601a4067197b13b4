"""A succeeded job's stored results as the figure builders read them.

:class:`StoredJobFiles` is the server's :class:`ripplelab.figures.stored.StoredJob`: the
job's row, its artifacts by file name and its metric rows, read from the artifact store
on demand, each file verified against its row (size and sha256: it is read whole). What
cannot be read is a :class:`StoredResultError` naming the job and the artifact, a damaged
or missing file a :class:`~ripplelab.server.artifacts.DamagedArtifact` naming the
artifact and what is wrong; the figures route answers either as a 409.
"""

from __future__ import annotations

from functools import cached_property
from typing import Any

import numpy as np

from . import artifacts, crud
from .models import Job
from .models import Motor as MotorRow
from .schemas import MotorFromHarmonics, MotorFromPreset, spec_dict


class StoredResultError(ValueError):
    """A stored result that is missing or cannot be read; the message names it."""


class StoredJobFiles:
    """The stored results of one succeeded job (see the module docstring).

    Parameters
    ----------
    job : Job
        The job's row.
    files : dict
        Its artifact rows by file name (``"tau_meas.npy"``, ``"summary.json"``).
    session, settings, motors
        The request's database session, the server's settings and motor store.
    """

    def __init__(self, job: Job, files: dict[str, Any], *, session, settings, motors) -> None:
        self.job = job
        self.id = int(job.id)
        self.params: dict[str, Any] = dict(job.params or {})
        self.files = files
        self._session, self._root, self._motors = session, settings.artifacts_dir, motors

    def arrays(self, names, *, required=()) -> dict[str, np.ndarray]:
        """The stored arrays ``names`` that exist; those in ``required`` must."""
        out: dict[str, np.ndarray] = {}
        for n in names:
            a = self.files.get(f"{n}.npy")
            if a is None:
                if n in required:
                    raise StoredResultError(f"job {self.id} has no stored array {n!r}")
                continue
            try:
                out[n] = artifacts.verified_array(self._root, a)
            except (OSError, ValueError):  # verified, yet not an array numpy reads
                raise StoredResultError(
                    f"job {self.id}: the stored array {n!r} cannot be read"
                ) from None
        return out

    def all_arrays(self, *, skip: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
        """Every stored array but those whose names start with one of ``skip``."""
        names = [n[:-4] for n in self.files if n.endswith(".npy") and not n.startswith(skip)]
        return self.arrays(names)

    def summary(self) -> dict[str, Any]:
        """The job's ``summary.json``."""
        return self._summary

    @cached_property
    def _summary(self) -> dict[str, Any]:
        a = self.files.get("summary.json")
        if a is None:
            raise StoredResultError(f"job {self.id} has no stored summary")
        try:
            return artifacts.verified_json(self._root, a)
        except (OSError, ValueError):  # verified, yet not JSON
            raise StoredResultError(f"job {self.id}: the stored summary cannot be read") from None

    def metrics(self) -> dict[str, float | None]:
        """The job's scalar metrics by key."""
        return crud.job_metrics(session=self._session, job_id=self.id)

    def pole_pairs(self) -> int:
        """The pole pairs of the job's motor: a stored one (``motor_id``) or its inline
        description (``motor``, default the cdu preset, as the rig kind takes it)."""
        if self.params.get("motor_id") is not None:
            row = self._session.get(MotorRow, self.params["motor_id"])
            if row is not None:
                return int(row.pole_pairs)
        d = self.params.get("motor") or {"preset": "cdu"}
        try:
            model = MotorFromPreset if "preset" in d else MotorFromHarmonics
            spec = model.model_validate(d)
            m = self._motors.build_cached(spec_dict(spec), spec.model_dump_json())
        except (ValueError, TypeError) as e:
            raise StoredResultError(f"the job's motor cannot be rebuilt: {e}") from None
        return int(m.P)
