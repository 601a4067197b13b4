"""The files the commands read and write: a failure is one line naming the option."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager


def os_reason(e: OSError) -> str:
    """What the system said of a failed file operation (``No such file or directory``)."""
    return e.strerror or str(e)


def load_motor(path: str, option: str = "--motor"):
    """The motor of a motor JSON file (``ripplelab.sim.spec.load_motor``); a file that
    cannot be read is a ValueError naming ``option``."""
    from ripplelab.sim.spec import load_motor as load

    try:
        return load(path)
    except UnicodeDecodeError:
        raise ValueError(f"{option} {path}: not UTF-8 text, expected a motor JSON file") from None
    except OSError as e:
        raise ValueError(f"{option} {path}: cannot read it: {os_reason(e)}") from None


@contextmanager
def writing(option: str, path) -> Iterator[None]:
    """Turn an OSError of the block into ``OPTION: cannot write PATH: reason``."""
    try:
        yield
    except OSError as e:
        raise ValueError(f"{option}: cannot write {path}: {os_reason(e)}") from None
