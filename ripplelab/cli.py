"""``ripplelab`` command line.

Each subcommand is a module of ``ripplelab.commands`` that exposes ``register(subparsers)``;
the modules are found there (:func:`command_modules`), so a new command is its module alone.
A module whose name starts with an underscore is a helper, not a command. ``ripplelab
--help`` lists the commands by their module's ``ORDER`` (an int; a module without one comes
after those with one), then by name. Heavy imports (numpy, numba, FastAPI) happen inside
the handlers so that ``ripplelab --help`` stays fast.

A command that fails prints one line on stderr, ``ripplelab COMMAND: error: ...``, naming
what to change, and exits with status 2 when the request cannot be done as given (a
ValueError: a value, a file's content, a path), 1 when the system refused (an OSError) or
ripplelab itself failed. ``ripplelab --debug COMMAND ...`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

NO_ORDER = 1_000_000
"""The place of a command module without ``ORDER``: after those with one."""


class Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line: what is wrong and where the
    options are described (the subcommands' parsers are of this class too)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def version() -> str:
    """The installed ripplelab's version."""
    try:
        from importlib.metadata import PackageNotFoundError
        from importlib.metadata import version as dist_version

        return dist_version("ripplelab")
    except PackageNotFoundError:  # pragma: no cover - run from a source tree
        from ripplelab import __version__

        return __version__


def command_modules() -> list[str]:
    """The command modules of ``ripplelab.commands`` in the order ``--help`` lists them:
    by their ``ORDER``, then by name; helpers (``_name``) are left out."""
    import ripplelab.commands as package

    names = [
        f"{package.__name__}.{m.name}"
        for m in pkgutil.iter_modules(package.__path__)
        if not m.name.startswith("_")
    ]

    def key(name: str) -> tuple[int, str]:
        return (int(getattr(importlib.import_module(name), "ORDER", NO_ORDER)), name)

    return sorted(names, key=key)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="ripplelab",
        description="Smooth-torque control of PMAC motors (Heins 2008): reference current "
        "waveforms, chapter 4 studies, the simulated rig, PTD calibration and the "
        "experiment server. Run 'ripplelab COMMAND --help' for a command's options.",
    )
    parser.add_argument("--version", action="version", version=f"ripplelab {version()}")
    parser.add_argument(
        "--debug",
        action="store_true",
        help="when a command fails, show the Python traceback instead of the one-line error",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in command_modules():
        importlib.import_module(name).register(sub)
    return parser


def failure(e: Exception, command: str) -> tuple[int, str]:
    """The exit status and the one-line message of a command's exception."""
    if isinstance(e, ValueError):
        status, message = 2, str(e)
    elif isinstance(e, OSError):
        where = f"{e.filename}: " if e.filename else ""
        status, message = 1, f"{where}{e.strerror or e}"
    else:
        status = 1
        message = (
            f"{type(e).__name__}: {e} (a fault of ripplelab, not of the request: "
            f"'ripplelab --debug {command} ...' shows the traceback to report)"
        )
    return status, " ".join(message.split())


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:  # `ripplelab` alone: the help
        parser.print_help()
        return 0
    try:
        return int(args.handler(args) or 0)
    except BrokenPipeError:  # e.g. piped into `head`
        return 0
    except KeyboardInterrupt:
        if args.debug:
            raise
        print(f"ripplelab {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as e:
        if args.debug:
            raise
        status, message = failure(e, args.command)
        print(f"ripplelab {args.command}: error: {message}", file=sys.stderr)
        return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
