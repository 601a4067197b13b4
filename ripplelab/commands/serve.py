"""``ripplelab serve``: the experiment server (FastAPI + uvicorn, SQLite or PostgreSQL, a job
pool)."""

from __future__ import annotations

import argparse
import ipaddress
import os
import sys


class _HelpWithConfig(argparse.Action):
    """``--help`` that lists the configuration (imported only when asked for)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, **kw):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, **kw)

    def __call__(self, parser, namespace, values, option_string=None):
        from ripplelab.server.config import config_help

        parser.epilog = config_help()
        parser.print_help()
        parser.exit()


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "serve",
        help="run the experiment server (API, job pool, database)",
        description="Start the experiment server on embedded defaults: uvicorn on "
        "127.0.0.1:8000, SQLite and artifacts in ./ripplelab-data (PostgreSQL with "
        "RIPPLELAB_DATABASE_URL), a local process pool for jobs. Every setting also comes "
        "from the environment or a .env file.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        add_help=False,
    )
    p.add_argument("-h", "--help", action=_HelpWithConfig, help="show this help and exit")
    p.add_argument("--host", default=None, help="bind address (RIPPLELAB_HOST)")
    p.add_argument("--port", type=int, default=None, help="HTTP port (RIPPLELAB_PORT)")
    p.add_argument("--data", default=None, help="data directory (RIPPLELAB_DATA)")
    p.add_argument("--workers", type=int, default=None, help="job pool size (RIPPLELAB_WORKERS)")
    p.add_argument(
        "--dask-local",
        type=int,
        default=None,
        metavar="N",
        help="run the jobs on a Dask LocalCluster of N worker processes (RIPPLELAB_DASK_LOCAL)",
    )
    p.set_defaults(handler=serve)


def is_loopback(host: str) -> bool:
    """Whether ``host`` (an address or ``localhost``) reaches this machine only.

    ``0.0.0.0``, ``::``, a LAN address and any other name count as reachable from elsewhere.
    """
    name = host.strip().strip("[]")
    if name.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


def token_warning(host: str, token: str | None) -> str | None:
    """The warning ``serve`` prints when it listens beyond loopback with no API token."""
    if is_loopback(host) or token:
        return None
    return (
        f"ripplelab serve: warning: listening on {host} without RIPPLELAB_TOKEN: anyone who "
        "reaches this address can submit and cancel jobs and upload files; set RIPPLELAB_TOKEN"
    )


def serve(args: argparse.Namespace) -> int:
    import uvicorn
    from pydantic import ValidationError

    from ripplelab.server.config import Settings
    from ripplelab.server.main import create_app

    overrides = {
        k: v
        for k, v in (
            ("host", args.host),
            ("port", args.port),
            ("data_dir", args.data),
            ("workers", args.workers),
            ("dask_local", args.dask_local),
        )
        if v is not None
    }
    try:
        settings = Settings(**overrides)
    except ValidationError as e:
        raise ValueError(str(e)) from None
    warning = token_warning(settings.host, settings.token)
    if warning:
        print(warning, file=sys.stderr, flush=True)
    app = create_app(settings)
    print(
        f"ripplelab serve: http://{settings.host}:{settings.port}/docs  "
        f"(data in {os.path.abspath(settings.data_dir)})",
        flush=True,
    )
    uvicorn.run(app, host=settings.host, port=settings.port, log_level=settings.log_level)
    return 0
