"""SQLite through SQLModel: WAL journal, a busy timeout, explicit transactions.

Only the API process writes. Reads begin a deferred transaction (WAL readers never block);
writes begin ``BEGIN IMMEDIATE`` so that a transaction that reads before it writes takes
the write lock up front and waits on the busy timeout instead of failing with
``SQLITE_BUSY`` when another writer committed in between.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from sqlalchemy import event
from sqlalchemy.engine import Engine
from sqlmodel import Session, SQLModel, create_engine

from . import models  # noqa: F401  (registers the tables on SQLModel.metadata)

_IMMEDIATE = "ripplelab_immediate"


def make_engine(db_path: Path, *, busy_timeout_ms: int = 5000) -> Engine:
    """An engine on ``db_path`` in WAL mode with the given busy timeout."""
    db_path.parent.mkdir(parents=True, exist_ok=True)
    engine = create_engine(
        f"sqlite:///{db_path}",
        connect_args={"check_same_thread": False, "timeout": busy_timeout_ms / 1000.0},
        pool_size=32,
        max_overflow=32,
    )

    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_conn, _record) -> None:
        dbapi_conn.isolation_level = None  # we emit BEGIN ourselves (see "begin" below)
        cur = dbapi_conn.cursor()
        cur.execute("PRAGMA journal_mode=WAL")
        cur.execute(f"PRAGMA busy_timeout={int(busy_timeout_ms)}")
        cur.execute("PRAGMA synchronous=NORMAL")
        cur.execute("PRAGMA foreign_keys=ON")
        cur.close()

    @event.listens_for(engine, "begin")
    def _on_begin(conn) -> None:
        immediate = conn.get_execution_options().get(_IMMEDIATE, False)
        conn.exec_driver_sql("BEGIN IMMEDIATE" if immediate else "BEGIN")

    return engine


def init_db(engine: Engine) -> None:
    """Create the tables that do not exist yet."""
    SQLModel.metadata.create_all(engine)


def read_session(engine: Engine) -> Session:
    """A session for reading (deferred transaction)."""
    return Session(engine, expire_on_commit=False)


def write_session(engine: Engine) -> Session:
    """A session whose transactions begin ``IMMEDIATE`` (holds the write lock)."""
    return Session(engine.execution_options(**{_IMMEDIATE: True}), expire_on_commit=False)


@contextmanager
def writing(engine: Engine) -> Iterator[Session]:
    """A write session committed on success, rolled back on error."""
    with write_session(engine) as session:
        try:
            yield session
            session.commit()
        except BaseException:
            session.rollback()
            raise


def pragma(engine: Engine, name: str):
    """The value of a PRAGMA (tests check WAL and the busy timeout)."""
    with engine.connect() as conn:
        return conn.exec_driver_sql(f"PRAGMA {name}").scalar()
