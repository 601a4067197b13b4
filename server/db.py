"""The store through SQLModel: a SQLite file (default) or PostgreSQL, schema by Alembic.

SQLite (``RIPPLELAB_DATABASE_URL`` unset): the file ``ripplelab.sqlite`` in the data
directory, in WAL mode with a busy timeout. Reads begin a deferred transaction (WAL
readers never block); writes begin ``BEGIN IMMEDIATE`` so that a transaction that reads
before it writes takes the write lock up front and waits on the busy timeout instead of
failing with ``SQLITE_BUSY`` when another writer committed in between.

PostgreSQL (``RIPPLELAB_DATABASE_URL=postgresql+psycopg://…``): a connection pool at READ
COMMITTED in UTC. Several servers may share one database; jobs are claimed with row
locks (``SELECT … FOR UPDATE SKIP LOCKED``) and an owner column
(:mod:`server.jobs.manager`).

The schema is Alembic's (``server/migrations``): :func:`upgrade` brings any database to
the newest revision, and stamps a database of ripplelab 0.1.0 (tables, no
``alembic_version``) at its first revision before it does.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from sqlalchemy import event, inspect, text
from sqlalchemy.engine import Engine, make_url
from sqlmodel import Session, create_engine

from . import models  # noqa: F401  (registers the tables on SQLModel.metadata)

_IMMEDIATE = "ripplelab_immediate"
MIGRATIONS = Path(__file__).with_name("migrations")
FIRST_REVISION = "0001"
"""The schema of ripplelab 0.1.0, whose databases have no ``alembic_version`` table."""
_MIGRATION_LOCK = 0x52_49_50_50  # pg_advisory_xact_lock key: one migrating server at a time
PG_CONNECT_ARGS = {
    "options": "-c timezone=UTC",
    "connect_timeout": 5,  # s: a server out of reach fails a new connection, not hangs it
    "keepalives": 1,  # and a connection to a peer gone silent fails within about 30 s
    "keepalives_idle": 10,
    "keepalives_interval": 5,
    "keepalives_count": 3,
    "tcp_user_timeout": 30_000,  # ms
}
"""libpq's connection settings of the server's PostgreSQL connections."""


def sqlite_url(db_path: Path) -> str:
    """The SQLAlchemy URL of a SQLite file."""
    return f"sqlite:///{db_path}"


def make_engine(target: Path | str, *, busy_timeout_ms: int = 5000) -> Engine:
    """An engine on ``target``: a SQLite file (a path) or a database URL.

    A SQLite file is opened in WAL mode with the given busy timeout; a PostgreSQL URL
    (``postgresql+psycopg://user:pass@host:5432/db``) gets a pool that checks its
    connections before use (a connection the database dropped, in a restart, is replaced
    at its next use), a connect timeout, TCP keepalives, and sessions in UTC.
    """
    url = sqlite_url(target) if isinstance(target, Path) else target
    if make_url(url).get_backend_name() != "sqlite":
        return create_engine(
            url,
            pool_size=16,
            max_overflow=32,
            pool_pre_ping=True,
            connect_args=PG_CONNECT_ARGS,
        )
    db_path = Path(make_url(url).database or "")
    db_path.parent.mkdir(parents=True, exist_ok=True)
    engine = create_engine(
        url,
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


def is_postgres(engine: Engine) -> bool:
    """Whether the engine is on PostgreSQL (else SQLite)."""
    return engine.dialect.name == "postgresql"


def _alembic_config(connection=None):
    from alembic.config import Config

    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    cfg.attributes["connection"] = connection
    return cfg


def head_revision() -> str:
    """The newest revision of the migrations shipped with this code."""
    from alembic.script import ScriptDirectory

    return ScriptDirectory.from_config(_alembic_config()).get_current_head()


def current_revision(engine: Engine) -> str | None:
    """The database's revision: None for an empty database, :data:`FIRST_REVISION` for a
    database of ripplelab 0.1.0 (tables without ``alembic_version``)."""
    from alembic.runtime.migration import MigrationContext

    with engine.connect() as conn:
        rev = MigrationContext.configure(conn).get_current_revision()
        if rev is None and inspect(conn).has_table("job"):
            return FIRST_REVISION
        return rev


def upgrade(engine: Engine, revision: str = "head") -> tuple[str | None, str]:
    """Migrate the database to ``revision`` (default: the newest); returns (from, to).

    An empty database gets every migration; a database of ripplelab 0.1.0 (its tables,
    no ``alembic_version``) is stamped at :data:`FIRST_REVISION` and upgraded from there,
    rows untouched. On PostgreSQL an advisory lock makes servers that start together
    migrate one after the other.
    """
    from alembic import command
    from alembic.runtime.migration import MigrationContext

    with engine.begin() as conn:
        if is_postgres(engine):
            conn.execute(text("SELECT pg_advisory_xact_lock(:k)"), {"k": _MIGRATION_LOCK})
        before = MigrationContext.configure(conn).get_current_revision()
        cfg = _alembic_config(conn)
        if before is None and inspect(conn).has_table("job"):
            command.stamp(cfg, FIRST_REVISION)
            before = FIRST_REVISION
        command.upgrade(cfg, revision)
        after = MigrationContext.configure(conn).get_current_revision()
    return before, after


def wait_reachable(engine: Engine, timeout_s: float = 60.0) -> None:
    """Wait until the database accepts connections (a PostgreSQL started beside the server,
    as compose does, takes a few seconds); raise the last error after ``timeout_s``."""
    import time

    from sqlalchemy.exc import OperationalError

    deadline = time.monotonic() + timeout_s
    while True:
        try:
            with engine.connect() as conn:
                conn.execute(text("SELECT 1"))
            return
        except OperationalError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.5)


def init_db(engine: Engine) -> None:
    """Bring the schema to the newest revision (:func:`upgrade`)."""
    upgrade(engine)


def read_session(engine: Engine) -> Session:
    """A session for reading (deferred transaction)."""
    return Session(engine, expire_on_commit=False)


def write_session(engine: Engine) -> Session:
    """A session whose transactions begin ``IMMEDIATE`` on SQLite (holds the write lock);
    on PostgreSQL an ordinary transaction (row locks and constraints serialise writers)."""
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
    """The value of a SQLite PRAGMA (tests check WAL and the busy timeout)."""
    with engine.connect() as conn:
        return conn.exec_driver_sql(f"PRAGMA {name}").scalar()


def journal_mode(engine: Engine) -> str:
    """SQLite's journal mode (``wal``); on PostgreSQL its write-ahead log: ``wal``."""
    if is_postgres(engine):
        return "wal"
    return str(pragma(engine, "journal_mode"))
