"""Bounded per-process caches of pure functions, keyed by their inputs' content.

A tolerance study runs the same open-circuit test, the same uncalibrated tables and the
same injection program on every drawn rig; a production line the same test program on
every motor. Their results are pure functions of immutable inputs (frozen dataclasses,
read-only tables), so each process computes them once and hands the same numbers back.
The key is the inputs' pickled bytes: arrays and floats compare bit for bit (``-0.0`` is
not ``0.0``), so a hit returns exactly what the computation would have. Each cache keeps
its ``maxsize`` most recently used results and may be used from several threads.
"""

from __future__ import annotations

import pickle
import threading
from collections import OrderedDict
from collections.abc import Callable
from typing import Generic, TypeVar

T = TypeVar("T")

_ALL: list[Memo] = []


def content_key(*parts) -> bytes:
    """The pickled bytes of ``parts``: equal for inputs equal bit for bit."""
    return pickle.dumps(parts, protocol=pickle.HIGHEST_PROTOCOL)


class Memo(Generic[T]):
    """A least-recently-used cache of at most ``maxsize`` results.

    Parameters
    ----------
    name : str
        What it holds (for :func:`stats`).
    maxsize : int
        Results kept.
    """

    def __init__(self, name: str, maxsize: int) -> None:
        if int(maxsize) < 1:
            raise ValueError(f"Memo {name!r}: maxsize must be at least 1, got {maxsize!r}")
        self.name = name
        self.maxsize = int(maxsize)
        self.hits = 0
        self.misses = 0
        self._store: OrderedDict[bytes, T] = OrderedDict()
        self._lock = threading.Lock()
        _ALL.append(self)

    def get(self, key: bytes, compute: Callable[[], T]) -> T:
        """The result stored under ``key``, else ``compute()`` stored and returned (an
        exception is raised as it is and nothing is stored)."""
        store = self._store
        with self._lock:
            if key in store:
                store.move_to_end(key)
                self.hits += 1
                return store[key]
            self.misses += 1
        value = compute()  # outside the lock: another thread may compute it too
        with self._lock:
            store[key] = value
            while len(store) > self.maxsize:
                store.popitem(last=False)
        return value

    def clear(self) -> None:
        """Forget every result (and the counts)."""
        with self._lock:
            self._store.clear()
            self.hits = self.misses = 0

    def __len__(self) -> int:
        return len(self._store)


def clear_all() -> None:
    """Forget the results of every cache in this process."""
    for m in _ALL:
        m.clear()


def stats() -> dict[str, dict[str, int]]:
    """Hits, misses and size of every cache in this process."""
    return {m.name: {"hits": m.hits, "misses": m.misses, "size": len(m)} for m in _ALL}
