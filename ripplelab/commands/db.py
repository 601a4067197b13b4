"""``ripplelab db``: the store's schema (Alembic migrations, SQLite or PostgreSQL) and a
check of its artifact files."""

from __future__ import annotations

import argparse
import json

from ._files import os_reason
from ._settings import load_settings

ORDER = 110
"""Place in the list of ``ripplelab --help`` (``ripplelab.cli``)."""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "db",
        help="migrate the server's database (upgrade, current) or check its files (check)",
        description="The server's database: RIPPLELAB_DATABASE_URL (PostgreSQL), or else the "
        "SQLite file in the data directory (RIPPLELAB_DATA or --data). `ripplelab serve` "
        "applies the migrations itself at start; `db upgrade` applies them beforehand. A "
        "database of ripplelab 0.1.0 (no alembic_version table) is upgraded in place. "
        "`db check` verifies every artifact file against its row.",
    )
    p.add_argument("--data", default=None, help="data directory (RIPPLELAB_DATA)")
    p.add_argument("--database-url", default=None, help="database URL (RIPPLELAB_DATABASE_URL)")
    sub = p.add_subparsers(dest="db_command", metavar="ACTION", required=True)
    up = sub.add_parser("upgrade", help="apply the migrations up to the newest (or REVISION)")
    up.add_argument("revision", nargs="?", default="head", help="target revision (head)")
    up.set_defaults(handler=upgrade)
    cur = sub.add_parser("current", help="print the database's revision and the newest one")
    cur.set_defaults(handler=current)
    chk = sub.add_parser(
        "check",
        help="verify every artifact file (present, size, sha256); exit 1 if any is damaged",
        description="Read every artifact row and its file in the data directory's store: a "
        "file that is missing, of another size or of another sha256 than its row recorded "
        "is damaged (exit status 1; 0 when none is). Files of the store that no row names, "
        "and temporary files of an interrupted write, are listed as notes.",
    )
    chk.add_argument("--json", action="store_true", help="print the report as JSON")
    chk.set_defaults(handler=check)


def _settings(args: argparse.Namespace):
    return load_settings(
        data_dir=("--data", args.data), database_url=("--database-url", args.database_url)
    )


def _engine(args: argparse.Namespace, settings=None):
    """The database's engine and where it is (its URL or SQLite file); refused with one
    line when the settings, the URL or the data directory are not usable."""
    from sqlalchemy.exc import SQLAlchemyError

    from ripplelab.server.db import make_engine

    settings = settings or _settings(args)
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


def check(args: argparse.Namespace) -> int:
    """Verify the artifact store against the database (``artifacts.check_store``)."""
    from sqlalchemy.exc import SQLAlchemyError
    from sqlmodel import select

    from ripplelab.server import artifacts
    from ripplelab.server.db import read_session
    from ripplelab.server.models import Artifact

    settings = _settings(args)
    if settings.database_url is None and not settings.db_path.is_file():
        option = "--data" if args.data is not None else "RIPPLELAB_DATA"
        raise ValueError(f"{option}: no database at {settings.db_path} (nothing to check)")
    engine, where = _engine(args, settings)
    root = settings.artifacts_dir
    try:
        with read_session(engine) as session:
            rows = session.exec(select(Artifact).order_by(Artifact.id)).all()
    except SQLAlchemyError as e:
        raise ValueError(
            f"{_redacted(where)}: cannot read the artifact rows ({e.__class__.__name__}); "
            "is it a ripplelab database ('ripplelab db upgrade' makes one)?"
        ) from None
    finally:
        engine.dispose()
    found = artifacts.check_store(root, rows)
    report = {
        "database": _redacted(where),
        "store": str(root),
        "checked": found.checked,
        "bytes": found.bytes,
        "ok": found.ok,
        "damaged": found.damaged,
        "unreferenced": found.unreferenced,
        "partial": found.partial,
    }
    print(json.dumps(report, indent=1) if args.json else _report_text(report))
    return 0 if found.ok else 1


def _report_text(r: dict) -> str:
    from ripplelab.server.artifacts import megabytes

    n = len(r["damaged"])
    lines = [
        f"{r['database']}, store {r['store']}: {r['checked']} artifacts checked "
        f"({megabytes(r['bytes'])} verified), {n or 'none'} damaged"
    ]
    for d in r["damaged"]:
        owner = f" of {d['owner']}" if d["owner"] else ""
        lines.append(
            f"damaged: artifact {d['id']} ({d['name']}){owner} {d['problem']} [{d['path']}]"
        )
    for path in r["unreferenced"]:
        lines.append(f"note: {path}: no artifact row names this file")
    for path in r["partial"]:
        lines.append(
            f"note: {path}: a temporary file of an interrupted write (the server removes it "
            "at its next start)"
        )
    return "\n".join(lines)
