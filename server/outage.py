"""When the database cannot serve: the errors that say so, and the health route's probe.

An outage (PostgreSQL stopped, restarting or out of reach, a connection cut), a SQLite
file locked by another connection beyond the busy timeout, or a connection pool with no
free connection all surface as SQLAlchemy errors. :func:`unavailable` tells them from
the other database errors (a constraint, a bug) and says why in a few words; the routes
answer them with a 503 (:mod:`server.errors`) and the job monitor retries them
(:mod:`server.jobs.manager`). :func:`probe` is the health route's cheap check with a
deadline.
"""

from __future__ import annotations

import sqlite3
import threading
import weakref

from sqlalchemy import exc as sa_exc
from sqlalchemy import text
from sqlalchemy.engine import Engine

PROBE_TIMEOUT_S = 2.0
"""How long the health route waits for the database."""

RETRY_AFTER_S = 5
"""What a 503 of an unreachable database tells a client to wait, s."""
RETRY_AFTER_LOCKED_S = 1
"""... and of a SQLite database locked by another connection."""

_REASON_CHARS = 200


def _driver_errors() -> tuple[type[BaseException], ...]:
    errors: list[type[BaseException]] = [sqlite3.OperationalError]
    try:
        import psycopg

        errors += [psycopg.OperationalError]
    except ImportError:  # pragma: no cover  (psycopg is a dependency)
        pass
    return tuple(errors)


_DRIVER_ERRORS = _driver_errors()
HANDLED = (sa_exc.DBAPIError, sa_exc.TimeoutError, *_DRIVER_ERRORS)
"""The exception classes among which :func:`unavailable` finds an outage (what the
application's exception handler is registered for)."""


def unavailable(exc: BaseException) -> str | None:
    """Why the database cannot serve now, when ``exc`` says it cannot (a short reason such
    as ``"database is locked"`` or ``"connection refused"``); None for any other error.

    These are SQLAlchemy's ``OperationalError`` (the driver's: no connection, a connection
    lost, a statement cancelled by the server, SQLite's lock held beyond the busy timeout,
    a full disk), any database error whose connection was invalidated (a disconnect), the
    pool's ``TimeoutError`` (no free connection), and the drivers' own operational errors
    raised outside SQLAlchemy.
    """
    if isinstance(exc, sa_exc.TimeoutError):
        return "no database connection became free in time"
    if isinstance(exc, sa_exc.OperationalError) or (
        isinstance(exc, sa_exc.DBAPIError) and exc.connection_invalidated
    ):
        return _reason(exc.orig if exc.orig is not None else exc)
    if isinstance(exc, _DRIVER_ERRORS):
        return _reason(exc)
    return None


def _reason(err: BaseException) -> str:
    """The first line of a driver's message, without libpq's ``connection failed:`` and
    host prefix when it names the cause after it."""
    lines = [ln.strip() for ln in str(err).splitlines() if ln.strip()]
    line = lines[0] if lines else type(err).__name__
    # libpq: 'connection failed: connection to server at "h" (a), port 5432 failed: X'
    if " failed: " in line:
        line = line.rsplit(" failed: ", 1)[1] or line
    line = line.rstrip(".")
    return line if len(line) <= _REASON_CHARS else line[:_REASON_CHARS] + "..."


def is_lock(reason: str) -> bool:
    """Whether an :func:`unavailable` reason is SQLite's lock (a short wait helps)."""
    return "locked" in reason or "busy" in reason


def retry_after(reason: str) -> int:
    """The ``Retry-After`` seconds for an :func:`unavailable` reason."""
    return RETRY_AFTER_LOCKED_S if is_lock(reason) else RETRY_AFTER_S


# ----------------------------------------------------------------------------------------
# The health route's probe


class _Probe:
    """One check at a time: a check stuck on a frozen server is not started again."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.running: threading.Thread | None = None


_PROBES: weakref.WeakKeyDictionary[Engine, _Probe] = weakref.WeakKeyDictionary()
_PROBES_LOCK = threading.Lock()


def probe(engine: Engine, timeout_s: float = PROBE_TIMEOUT_S) -> str | None:
    """None when the database answers a cheap statement within ``timeout_s``; else why not.

    PostgreSQL: ``SELECT 1`` under a ``statement_timeout`` of ``timeout_s`` (a new
    connection has the engine's ``connect_timeout``). SQLite: the write lock taken and
    given back (``BEGIN IMMEDIATE``, ``ROLLBACK``) with a busy wait of at most
    ``timeout_s``: WAL readers never wait, so a read alone would say "ok" while every
    write fails. The check runs in a thread of its own and is waited for ``timeout_s``,
    so a server that accepts connections but never answers is reported too.
    """
    with _PROBES_LOCK:
        state = _PROBES.setdefault(engine, _Probe())
    result: list[str | None] = []

    def run() -> None:
        try:
            _check(engine, timeout_s)
            result.append(None)
        except Exception as e:  # noqa: BLE001  (every failure is an answer here)
            result.append(unavailable(e) or f"{type(e).__name__}: {_reason(e)}")

    with state.lock:
        if state.running is not None and state.running.is_alive():
            return "the previous check has not returned"
        thread = threading.Thread(target=run, name="db-probe", daemon=True)
        state.running = thread
        thread.start()
    thread.join(timeout_s + 0.5)
    if thread.is_alive():
        return f"no answer within {timeout_s:g} s"
    return result[0] if result else "the check ended without an answer"


def _check(engine: Engine, timeout_s: float) -> None:
    if engine.dialect.name == "postgresql":
        with engine.connect() as conn:
            ms = int(timeout_s * 1000)
            conn.execute(text(f"SET LOCAL statement_timeout = {ms}"))
            conn.execute(text("SELECT 1"))
            conn.rollback()
        return
    raw = engine.raw_connection()  # sqlite3, autocommit (server.db emits BEGIN itself)
    try:
        conn = raw.driver_connection
        busy = conn.execute("PRAGMA busy_timeout").fetchone()[0]
        conn.execute(f"PRAGMA busy_timeout = {int(min(busy, timeout_s * 1000))}")
        try:
            conn.execute("BEGIN IMMEDIATE")
            conn.execute("ROLLBACK")
        finally:
            conn.execute(f"PRAGMA busy_timeout = {int(busy)}")
    except sqlite3.Error:
        raw.invalidate()  # its settings are unknown now: the pool opens a new one
        raise
    finally:
        raw.close()
