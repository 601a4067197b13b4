"""``ripplelab serve``: the experiment server (FastAPI + uvicorn, SQLite or PostgreSQL, a job
pool)."""

from __future__ import annotations

import argparse
import ipaddress
import os
import sys

from ._files import os_reason
from ._settings import load_settings

ORDER = 100
"""Place in the list of ``ripplelab --help`` (``ripplelab.cli``)."""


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


def urls(host: str, port: int) -> tuple[str, str]:
    """The addresses of the dashboard and of the API docs of a server on ``host:port``."""
    name = f"[{host}]" if ":" in host and not host.startswith("[") else host  # IPv6
    base = f"http://{name}:{port}"
    return f"{base}/", f"{base}/docs"


def _data_dir(path, option: str) -> str:
    """The data directory, created if need be, as an absolute path; refused naming
    ``option`` when it cannot be created or written (before the server starts, whose own
    start-up failures uvicorn reports)."""
    data = os.path.abspath(path)
    if os.path.exists(data) and not os.path.isdir(data):
        raise ValueError(f"{option} {data}: not a directory (give the data directory)")
    try:
        os.makedirs(data, exist_ok=True)
    except OSError as e:
        raise ValueError(
            f"{option} {data}: cannot create the data directory: {os_reason(e)}"
        ) from None
    if not os.access(data, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {data}: the data directory is not writable")
    return data


def serve(args: argparse.Namespace) -> int:
    import uvicorn

    from ripplelab.server.main import create_app

    settings = load_settings(
        host=("--host", args.host),
        port=("--port", args.port),
        data_dir=("--data", args.data),
        workers=("--workers", args.workers),
        dask_local=("--dask-local", args.dask_local),
    )
    warning = token_warning(settings.host, settings.token)
    if warning:
        print(warning, file=sys.stderr, flush=True)
    data = _data_dir(settings.data_dir, "--data" if args.data is not None else "RIPPLELAB_DATA")
    app = create_app(settings)
    dashboard, docs = urls(settings.host, settings.port)
    print(
        f"ripplelab serve: dashboard {dashboard}  (API docs {docs}; data in {data})",
        flush=True,
    )
    uvicorn.run(app, host=settings.host, port=settings.port, log_level=settings.log_level)
    return 0
