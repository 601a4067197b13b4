"""Where the independent pieces of a sweep run: the dispatch hook of ``sim``.

A sweep of ripplelab is made of pieces that do not depend on each other: the operating
points of a :func:`~sim.rig.run_many` call (one rig run each, each with its own seed), the
draws of a tolerance study (one rig each). They are handed to the *mapper* of the current
context, which runs ``fn`` on every item and returns the results in the items' order:

- :class:`LocalMapper` (the default) runs them in this process, as one compiled call
  where the caller batches them (``run_many``), or one after another;
- :class:`ProcessMapper` spreads them over a pool of local processes (one core each);
- a distributed mapper (``server.jobs.dask.DaskMapper``) sends each piece as one task to a
  cluster. ``sim`` knows no cluster: a mapper is any object with the :class:`Mapper`
  protocol, installed for a block with :func:`use_mapper`.

Results do not depend on the mapper: each piece carries everything it needs (its seed
included), so a sweep split into tasks equals the sweep run in one process bit for bit.
"""

from __future__ import annotations

import contextvars
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, Protocol, runtime_checkable

Done = Callable[[int, int], None]
"""``on_done(finished, total)``: called after each finished piece."""


@runtime_checkable
class Mapper(Protocol):
    """Runs independent pieces of a sweep.

    ``distributed`` says whether the pieces are sent away one by one (then a caller that
    would batch them in one compiled call splits them instead).
    """

    distributed: bool

    def map(
        self, fn: Callable[[Any], Any], items: Sequence[Any], *, on_done: Done | None = None
    ) -> list[Any]:
        """``[fn(x) for x in items]``, in the items' order; ``on_done`` after each piece."""
        ...


class LocalMapper:
    """Runs every piece here, one after another (the default mapper)."""

    distributed = False

    def map(
        self, fn: Callable[[Any], Any], items: Sequence[Any], *, on_done: Done | None = None
    ) -> list[Any]:
        out = []
        for x in items:
            out.append(fn(x))
            if on_done is not None:
                on_done(len(out), len(items))
        return out


class ProcessMapper:
    """Runs the pieces on a pool of ``workers`` local processes (spawned, so each one
    compiles or loads the rig kernel once and keeps it for all its pieces).

    The pieces must be picklable module-level functions and arguments. Inside a piece
    the mapper is :data:`LOCAL` again (no pool in a pool).
    """

    distributed = True

    def __init__(self, workers: int) -> None:
        if isinstance(workers, bool) or int(workers) != workers or workers < 1:
            raise ValueError(f"workers must be a positive integer, got {workers!r}")
        self.workers = int(workers)

    def map(
        self, fn: Callable[[Any], Any], items: Sequence[Any], *, on_done: Done | None = None
    ) -> list[Any]:
        import multiprocessing
        from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

        items = list(items)
        out: list[Any] = [None] * len(items)
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(min(self.workers, max(1, len(items))), mp_context=ctx) as ex:
            pending = {ex.submit(fn, x): k for k, x in enumerate(items)}
            finished = 0
            try:
                while pending:
                    done, _ = wait(pending, return_when=FIRST_COMPLETED)
                    for f in done:
                        out[pending.pop(f)] = f.result()
                        finished += 1
                        if on_done is not None:
                            on_done(finished, len(items))
            except BaseException:
                for f in pending:
                    f.cancel()
                raise
        return out


LOCAL = LocalMapper()

_current: contextvars.ContextVar[Mapper] = contextvars.ContextVar("ripplelab_mapper", default=LOCAL)


def current_mapper() -> Mapper:
    """The mapper of this context (:data:`LOCAL` unless :func:`use_mapper` set one)."""
    return _current.get()


@contextmanager
def use_mapper(mapper: Mapper) -> Iterator[Mapper]:
    """Run the pieces of the sweeps inside the ``with`` block on ``mapper``."""
    if not isinstance(mapper, Mapper):
        raise TypeError(f"mapper must have distributed and map(), got {type(mapper).__name__}")
    token = _current.set(mapper)
    try:
        yield mapper
    finally:
        _current.reset(token)
