"""``ripplelab`` command line.

Each subcommand lives in its own module under ``ripplelab.commands`` and exposes
``register(subparsers)``; heavy imports (numba, FastAPI) happen inside the handlers so
that ``ripplelab --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys

COMMAND_MODULES = (
    "ripplelab.commands.waveform",
    "ripplelab.commands.motor",
    "ripplelab.commands.study",
    "ripplelab.commands.rig",
    "ripplelab.commands.campaign",
    "ripplelab.commands.calibrate",
    "ripplelab.commands.export",
    "ripplelab.commands.sensitivity",
    "ripplelab.commands.production",
    "ripplelab.commands.serve",
    "ripplelab.commands.db",
)


def version() -> str:
    """The installed ripplelab's version."""
    try:
        from importlib.metadata import PackageNotFoundError
        from importlib.metadata import version as dist_version

        return dist_version("ripplelab")
    except PackageNotFoundError:  # pragma: no cover - run from a source tree
        from ripplelab.server import __version__

        return __version__


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ripplelab",
        description="Smooth-torque control of PMAC motors (Heins 2008): reference current "
        "waveforms, chapter 4 studies, the simulated rig, PTD calibration and the "
        "experiment server. Run 'ripplelab COMMAND --help' for a command's options.",
    )
    parser.add_argument("--version", action="version", version=f"ripplelab {version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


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
    except ValueError as e:
        print(f"ripplelab {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
