"""The ends of jobs that the database did not take yet: a result to record, a failure or
a cancel to write, kept while the database is unavailable and written when it is back.

:class:`PendingEnds` belongs to the job manager's monitor thread (one writer, no lock):
:meth:`~PendingEnds.settle` writes an end or keeps it, :meth:`~PendingEnds.retry` tries
the kept ones again at the backoff's pace (:mod:`.retry`), and
:meth:`~PendingEnds.overdue` hands back those kept longer than the bound, for the
manager to requeue.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from ..outage import unavailable
from .retry import Backoff, Unwritten


class PendingEnds:
    """Job ends to write, by job id (see the module docstring)."""

    def __init__(self, backoff: Backoff, stopping: threading.Event) -> None:
        self._kept: dict[int, Unwritten] = {}
        self._backoff = backoff
        self._stop = stopping

    def __bool__(self) -> bool:
        return bool(self._kept)

    def ids(self) -> list[int]:
        """The jobs whose end is kept, in id order."""
        return sorted(self._kept)

    def settle(self, job_id: int, write: Callable[[], None]) -> None:
        """Write a job's end with ``write`` (which forgets the job); while the database
        is unavailable keep it to try again (:meth:`retry`). Any other error is raised."""
        kept = self._kept.get(job_id)
        since = kept.since if kept is not None else time.monotonic()
        if not self._stop.is_set() and self._backoff.ready():
            try:
                write()
            except Exception as e:
                reason = unavailable(e)
                if reason is None:
                    self._kept.pop(job_id, None)
                    raise
                self._backoff.failed(reason)
            else:
                self._kept.pop(job_id, None)
                self._backoff.succeeded()
                return
        self._kept[job_id] = Unwritten(write=write, since=since)

    def retry(self) -> bool:
        """Try again to write the ends the database did not take, oldest first."""
        for job_id, kept in list(self._kept.items()):
            if not self._backoff.ready():
                break
            self.settle(job_id, kept.write)
        return False  # settle keeps the backoff itself

    def overdue(self, bound_s: float) -> list[int]:
        """Drop and return the jobs whose end was kept longer than ``bound_s`` after it."""
        now = time.monotonic()
        late = [j for j, kept in self._kept.items() if now - kept.since > bound_s]
        for job_id in late:
            del self._kept[job_id]
        return late
