"""The figures of stored results, kept built while the files they are drawn from stay as
they were.

A succeeded job's artifacts and a calibration's rows never change once written, so the
FigureSet drawn from them (its charts built as they are asked for) is kept in memory by
the result's key and by what a ``stat`` says of each of its files (size, modification
time, inode): a request reads the rows, stats the files, and draws from the kept set when
nothing changed. A file that was rewritten, truncated or removed changes its stamp, and
the set is drawn again from the files, each verified as it is read (a damaged one is then
the reader's 409: ``server.artifacts``). The JSON sent for each view of a set (its width,
the keys asked for, the first charts in full) is kept beside it, so that a page shown
again costs its rows and stats. The motor store keeps stored motors' tables the same way
(``server.motors``).
"""

from __future__ import annotations

import os
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable, Iterable
from pathlib import Path
from typing import Any

from ripplelab.figures import FigureSet
from ripplelab.figures.resolution import View

from . import artifacts

SETS = 12
"""Figure sets kept (the most recently used). A default campaign's, with every one of its
charts built and two views of it sent, holds 12 MB; its calibration's 9.6 MB
(``benchmarks/dashboard.py``)."""
VIEWS = 16
"""Serialised views kept for each set (a width and the keys a page asks for)."""


def stamp(root: Path, files: Iterable[Any]) -> tuple:
    """What ``stat`` says of each artifact file (size, modification time, inode; None for
    one that cannot be stat'ed), by artifact id."""
    out = []
    for a in files:
        try:
            st = os.stat(artifacts.resolve(root, a.path, must_exist=False))
            out.append((a.id, st.st_size, st.st_mtime_ns, st.st_ino))
        except OSError:
            out.append((a.id, None))
    return tuple(sorted(out, key=lambda t: t[0]))


class _Entry:
    __slots__ = ("figures", "stamp", "views")

    def __init__(self, figures: FigureSet, stamp: tuple) -> None:
        self.figures, self.stamp = figures, stamp
        self.views: OrderedDict[View, bytes] = OrderedDict()


class FigureCache:
    """Built FigureSets by result key and file stamp (the module docstring)."""

    def __init__(self, root: Path, *, sets: int = SETS, views: int = VIEWS) -> None:
        self.root = Path(root)
        self.sets, self.views = sets, views
        self._d: OrderedDict[Hashable, _Entry] = OrderedDict()
        self._lock = threading.Lock()

    def _entry(self, key: Hashable, files: Iterable[Any], build: Callable[[], FigureSet]):
        st = stamp(self.root, files)
        with self._lock:
            e = self._d.get(key)
            if e is not None and e.stamp == st:
                self._d.move_to_end(key)
                return e
        e = _Entry(build(), st)  # outside the lock: a build reads and verifies files
        with self._lock:
            self._d[key] = e
            self._d.move_to_end(key)
            while len(self._d) > self.sets:
                self._d.popitem(last=False)
        return e

    def figures(self, key: Hashable, files: Iterable[Any], build: Callable[[], FigureSet]):
        """The FigureSet of result ``key`` drawn from ``files`` (artifact rows):
        ``build()``'s, kept while the files' stamps stay the same."""
        return self._entry(key, files, build).figures

    def body(
        self,
        key: Hashable,
        files: Iterable[Any],
        build: Callable[[], FigureSet],
        view: View,
        encode: Callable[[FigureSet, View], bytes],
    ) -> bytes:
        """The JSON of ``view`` of the set (:meth:`figures`): ``encode(set, view)``'s,
        kept with the set. A zoomed range (one of many a chart is dragged through) and
        every point (a CSV) are encoded each time."""
        e = self._entry(key, files, build)
        if view.x_range is not None or view.width is None:
            return encode(e.figures, view)
        with self._lock:
            body = e.views.get(view)
            if body is not None:
                e.views.move_to_end(view)
                return body
        body = encode(e.figures, view)
        with self._lock:
            e.views[view] = body
            while len(e.views) > self.views:
                e.views.popitem(last=False)
        return body
