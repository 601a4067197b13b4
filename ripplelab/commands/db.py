"""``ripplelab db``: the store's schema (Alembic migrations, SQLite or PostgreSQL)."""

from __future__ import annotations

import argparse

from ._files import os_reason
from ._settings import load_settings

ORDER = 110
"""Place in the list of ``ripplelab --help`` (``ripplelab.cli``)."""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "db",
        help="migrate the server's database (upgrade, current)",
        description="The server's database: RIPPLELAB_DATABASE_URL (PostgreSQL), or else the "
        "SQLite file in the data directory (RIPPLELAB_DATA or --data). `ripplelab serve` "
        "applies the migrations itself at start; `db upgrade` applies them beforehand. A "
        "database of ripplelab 0.1.0 (no alembic_version table) is upgraded in place.",
    )
    p.add_argument("--data", default=None, help="data directory (RIPPLELAB_DATA)")
    p.add_argument("--database-url", default=None, help="database URL (RIPPLELAB_DATABASE_URL)")
    sub = p.add_subparsers(dest="db_command", metavar="ACTION", required=True)
    up = sub.add_parser("upgrade", help="apply the migrations up to the newest (or REVISION)")
    up.add_argument("revision", nargs="?", default="head", help="target revision (head)")
    up.set_defaults(handler=upgrade)
    cur = sub.add_parser("current", help="print the database's revision and the newest one")
    cur.set_defaults(handler=current)


def _engine(args: argparse.Namespace):
    """The database's engine and where it is (its URL or SQLite file); refused with one
    line when the settings, the URL or the data directory are not usable."""
    from sqlalchemy.exc import SQLAlchemyError

    from ripplelab.server.db import make_engine

    settings = load_settings(
        data_dir=("--data", args.data), database_url=("--database-url", args.database_url)
    )
    where = settings.database_url or str(settings.db_path)
    try:
        engine = make_engine(settings.database, busy_timeout_ms=settings.busy_timeout_ms)
    except SQLAlchemyError as e:
        option = "--database-url" if args.database_url is not None else "RIPPLELAB_DATABASE_URL"
        raise ValueError(f"{option} {_redacted(where)}: {e}") from None
    except OSError as e:
        option = "--data" if args.data is not None else "RIPPLELAB_DATA"
        raise ValueError(f"{option}: cannot create {where}: {os_reason(e)}") from None
    return engine, where


def _redacted(where: str) -> str:
    from sqlalchemy.engine import make_url

    try:
        return make_url(where).render_as_string(hide_password=True)
    except Exception:
        return where


def upgrade(args: argparse.Namespace) -> int:
    from sqlalchemy.exc import SQLAlchemyError

    from ripplelab.server.db import upgrade as do_upgrade

    engine, where = _engine(args)
    try:
        before, after = do_upgrade(engine, args.revision)
    except SQLAlchemyError as e:
        raise ValueError(f"{_redacted(where)}: {e.__class__.__name__}: {e.orig or e}") from None
    finally:
        engine.dispose()
    if before == after:
        print(f"{_redacted(where)}: at revision {after} (nothing to do)")
    else:
        print(f"{_redacted(where)}: upgraded from {before or 'an empty database'} to {after}")
    return 0


def current(args: argparse.Namespace) -> int:
    from sqlalchemy.exc import SQLAlchemyError

    from ripplelab.server.db import current_revision, head_revision

    engine, where = _engine(args)
    try:
        rev = current_revision(engine)
    except SQLAlchemyError as e:
        raise ValueError(f"{_redacted(where)}: {e.__class__.__name__}: {e.orig or e}") from None
    finally:
        engine.dispose()
    print(f"{_redacted(where)}: revision {rev or 'none (empty)'}; newest {head_revision()}")
    return 0
