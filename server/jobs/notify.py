"""Change notification: the version counter of job rows and the event streams' feed.

Every committed change of a job row by this server is counted (:attr:`Changes.version`,
the page cache's key) and published to :class:`~server.jobs.events.JobEvents`. On
PostgreSQL several servers share the rows: each announces its commits with ``NOTIFY`` on
:data:`NOTIFY_CHANNEL` (the payload names the server and the changed jobs) and follows
the others' with ``LISTEN``, so its version and event streams see their changes too.
"""

from __future__ import annotations

import logging
import threading

from sqlalchemy import text
from sqlalchemy.engine import Engine

from ..db import PG_CONNECT_ARGS, read_session
from ..outage import unavailable
from . import store
from .events import JobEvents

log = logging.getLogger("ripplelab.jobs")

NOTIFY_CHANNEL = "ripplelab_jobs"
"""PostgreSQL channel on which servers announce committed changes of job rows."""


class Changes:
    """The change counter of job rows and their announcement to the other servers."""

    def __init__(self, *, engine: Engine, server_id: str, shared: bool, events: JobEvents) -> None:
        self.engine = engine
        self.server_id = server_id
        self.shared = shared
        """Whether other servers use the same database (``NOTIFY``/``LISTEN``)."""
        self.events = events
        self._version = 0
        self._lock = threading.Lock()
        self._listener: threading.Thread | None = None

    @property
    def version(self) -> int:
        """Bumped after every committed change of job rows by this server, and on
        PostgreSQL after every change another server announces (``NOTIFY``), so a page of
        jobs read at one version stays valid until the next."""
        return self._version

    def touch(self, changes: dict[int, dict] | None = None) -> None:
        """Count a committed change and publish what was written, ``{job_id: fields}``."""
        version = self.bump()
        for job_id, fields in (changes or {}).items():
            self.events.publish(job_id, fields, version)
        if self.shared:
            self._notify(sorted(changes or ()))

    def bump(self) -> int:
        with self._lock:
            self._version += 1
            return self._version

    def _notify(self, job_ids: list[int]) -> None:
        """Tell the other servers on the database that job rows changed:
        ``"<server id> <job id>,<job id>…"`` (ids left out past PostgreSQL's 8000 bytes)."""
        ids = ",".join(map(str, job_ids))
        payload = f"{self.server_id} {ids if len(ids) < 7000 else ''}"
        try:
            with self.engine.connect() as conn:
                conn.execute(
                    text("SELECT pg_notify(:channel, :payload)"),
                    {"channel": NOTIFY_CHANNEL, "payload": payload},
                )
                conn.commit()
        except Exception:  # a lost notification costs the others a stale page, not data
            log.warning("could not notify the other servers", exc_info=True)

    # ------------------------------------------------------------------ the others' changes

    def start_listening(self, stop: threading.Event) -> None:
        """Follow the other servers' announcements in a thread, until ``stop`` is set."""
        self._listener = threading.Thread(
            target=self._listen, args=(stop,), name="job-listen", daemon=True
        )
        self._listener.start()

    def join(self, timeout: float) -> None:
        if self._listener is not None:
            self._listener.join(timeout=timeout)

    def _listen(self, stop: threading.Event) -> None:
        """Count the other servers' announced changes of job rows (``LISTEN``)."""
        import psycopg

        url = self.engine.url.set(drivername="postgresql")
        dsn = url.render_as_string(hide_password=False)
        failing = False
        while not stop.is_set():
            try:
                with psycopg.connect(dsn, autocommit=True, **PG_CONNECT_ARGS) as conn:
                    conn.execute(f"LISTEN {NOTIFY_CHANNEL}")
                    failing = False
                    self.bump()  # changes may have been missed while not listening
                    while not stop.is_set():
                        for note in conn.notifies(timeout=0.5):
                            sender, _, ids = note.payload.partition(" ")
                            if sender != self.server_id:
                                self._relay([int(i) for i in ids.split(",") if i.isdigit()])
            except Exception as e:
                if stop.is_set():
                    return
                reason = unavailable(e)
                if not failing or reason is None:  # an outage once, not every second
                    log.warning(
                        "listening for other servers' changes failed: %s; retrying every 1 s",
                        reason or repr(e),
                        exc_info=reason is None,
                    )
                failing = True
                stop.wait(1.0)

    def _relay(self, job_ids: list[int]) -> None:
        """Count another server's change and publish the rows of the changed jobs that an
        event stream of this server follows."""
        version = self.bump()
        followed = [i for i in job_ids if self.events.followed(i)]
        if not followed:
            return
        with read_session(self.engine) as session:
            jobs = store.jobs_by_id(session=session, job_ids=followed)
        for job in jobs:
            self.events.publish(job.id, store.row_fields(job), version)
