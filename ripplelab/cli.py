"""``ripplelab`` command line.

Each subcommand lives in its own module under ``ripplelab.commands`` and exposes
``register(subparsers)``; heavy imports (numba, FastAPI) happen inside the handlers so
that ``ripplelab --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys

COMMAND_MODULES = (
    "ripplelab.commands.waveform",
    "ripplelab.commands.study",
    "ripplelab.commands.rig",
    "ripplelab.commands.campaign",
    "ripplelab.commands.calibrate",
    "ripplelab.commands.export",
    "ripplelab.commands.sensitivity",
    "ripplelab.commands.serve",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ripplelab",
        description="Smooth-torque control of PMAC motors (Heins 2008): reference current "
        "waveforms, chapter 4 studies, the simulated rig and the experiment server.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        if importlib.util.find_spec(name) is None:
            continue  # that part of the product has not landed yet
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except BrokenPipeError:  # e.g. piped into `head`
        return 0
    except ValueError as e:
        print(f"ripplelab {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
