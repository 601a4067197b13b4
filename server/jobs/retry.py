"""The job monitor's pace while the database cannot serve: a backoff, and the job ends it
still has to write.

While the database is unavailable (:func:`server.outage.unavailable`) the monitor tries
its writes again after :data:`FIRST_WAIT_S`, doubling to :data:`MAX_WAIT_S`, instead of
every poll; the first try after the database is back succeeds at once and the pace
returns to normal. A job whose end (its result, or failed/cancelled) could not be
written is kept as an :class:`Unwritten` until it is written or
``RIPPLELAB_RECORD_RETRY_S`` has passed since it ended.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

log = logging.getLogger("ripplelab.jobs")

FIRST_WAIT_S = 0.25
"""The wait after the first failed try, s."""
MAX_WAIT_S = 5.0
"""The longest wait between tries, s."""


class Backoff:
    """When the monitor may try the database again."""

    def __init__(self, *, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self._wait = 0.0
        self._next = 0.0
        self._since: float | None = None
        self.failures = 0
        """How many tries failed, ever (a caller compares it across a tick)."""

    @property
    def down(self) -> bool:
        """Whether the last try failed."""
        return self._since is not None

    def ready(self) -> bool:
        """Whether a try is due (always, unless the last one failed)."""
        return self._clock() >= self._next

    def failed(self, reason: str) -> None:
        """A try failed because the database is unavailable (``reason``)."""
        now = self._clock()
        self.failures += 1
        self._wait = FIRST_WAIT_S if self._wait == 0 else min(2 * self._wait, MAX_WAIT_S)
        self._next = now + self._wait
        if self._since is None:
            self._since = now
            log.warning(
                "the database is unavailable (%s): job progress and results are written "
                "when it is back",
                reason,
            )

    def succeeded(self) -> None:
        """A try went through: back to the normal pace."""
        if self._since is not None:
            log.warning("the database is back after %.1f s", self._clock() - self._since)
        self._since = None
        self._wait = 0.0
        self._next = 0.0


@dataclass(slots=True)
class Unwritten:
    """The end of a job that the database did not take yet."""

    write: Callable[[], None]
    """Writes the job's end and forgets the job; raises while the database is out."""
    since: float
    """When the job ended (``time.monotonic``)."""
