"""Job changes from the job manager's thread to the event streams on the asyncio loop.

After each commit the manager publishes what it wrote (``{job_id: fields}``) to one
:class:`JobEvents` hub, and on PostgreSQL the rows other servers announce they changed.
Every ``/jobs/{id}/events`` stream subscribes to its job there, so no stream polls the
database after its first snapshot, however many clients follow a job.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

Change = tuple[int, dict[str, Any]]
"""``(version, fields)``: the manager's change counter after the commit, and the columns
of the job row it wrote with their new values."""


class JobEvents:
    """A broadcaster of job-row changes: any thread publishes, asyncio queues receive."""

    def __init__(self) -> None:
        self._loop: asyncio.AbstractEventLoop | None = None
        self._subs: dict[int, set[asyncio.Queue[Change]]] = {}
        self._lock = threading.Lock()

    def bind(self, loop: asyncio.AbstractEventLoop | None) -> None:
        """The loop the subscribers' queues live on (the server's; None to unbind)."""
        self._loop = loop

    def publish(self, job_id: int, fields: dict[str, Any], version: int) -> None:
        """Hand a committed change of job ``job_id`` to its subscribers (thread-safe)."""
        loop = self._loop
        with self._lock:
            queues = tuple(self._subs.get(job_id, ()))
        if not queues or loop is None or loop.is_closed():
            return
        change = (version, dict(fields))
        try:
            loop.call_soon_threadsafe(_deliver, queues, change)
        except RuntimeError:  # the loop closed meanwhile: nobody is listening
            pass

    def followed(self, job_id: int) -> bool:
        """Whether any stream follows the job."""
        with self._lock:
            return bool(self._subs.get(job_id))

    @contextmanager
    def subscribe(self, job_id: int) -> Iterator[asyncio.Queue[Change]]:
        """A queue of the job's changes while the ``with`` block lasts (call on the loop)."""
        q: asyncio.Queue[Change] = asyncio.Queue()
        with self._lock:
            self._subs.setdefault(job_id, set()).add(q)
        try:
            yield q
        finally:
            with self._lock:
                subs = self._subs.get(job_id)
                if subs is not None:
                    subs.discard(q)
                    if not subs:
                        del self._subs[job_id]

    def subscribers(self, job_id: int) -> int:
        """How many streams follow job ``job_id`` (for tests and health)."""
        with self._lock:
            return len(self._subs.get(job_id, ()))


def _deliver(queues: tuple[asyncio.Queue[Change], ...], change: Change) -> None:
    for q in queues:
        q.put_nowait(change)
