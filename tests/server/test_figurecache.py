"""The kept figures of stored results (``server.figurecache``): drawn once while the files
stay as they were, drawn again from the files when one changes, and bounded."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ripplelab.figures import FigureSet
from ripplelab.figures._common import figure, line
from ripplelab.figures.resolution import View
from ripplelab.server.figurecache import FigureCache, stamp
from ripplelab.server.routes.figure_view import encode


@dataclass
class Row:
    id: int
    path: str


def _files(root: Path, n: int = 2) -> list[Row]:
    rows = []
    for k in range(n):
        (root / f"a{k}.npy").write_bytes(b"x" * (100 + k))
        rows.append(Row(id=k + 1, path=f"a{k}.npy"))
    return rows


class Builds:
    """A figure set of one line of 4000 points, counting its builds."""

    def __init__(self) -> None:
        self.n = 0

    def __call__(self) -> FigureSet:
        self.n += 1
        x = np.linspace(0.0, 360.0, 4000)
        tr = line(x, np.sin(x), "y", x_label="x", x_unit="deg", y_label="y", y_unit="Nm")
        fs = FigureSet()
        fs.add("f", "fig. 0", figure([tr], title="t", x="x (deg)", y="y (Nm)"))
        return fs


def test_a_set_is_drawn_once_while_its_files_stay_and_again_when_one_changes(tmp_path):
    cache, build, files = FigureCache(tmp_path), Builds(), _files(tmp_path)
    view = View(width=448)
    first = cache.body(("job", 1), files, build, view, encode)
    assert cache.body(("job", 1), files, build, view, encode) is first  # the JSON kept
    assert build.n == 1
    # another width of the same set: the set kept, its JSON encoded for that width
    narrow = json.loads(cache.body(("job", 1), files, build, View(width=200), encode))
    assert build.n == 1 and narrow["figures"][0]["resolution"]["columns"] < 448
    # a file rewritten (same size: a flipped bit) has a new modification time
    p = tmp_path / "a0.npy"
    st = p.stat()
    p.write_bytes(b"y" * st.st_size)
    os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    cache.body(("job", 1), files, build, view, encode)
    assert build.n == 2
    # a file removed: its stamp says so, and the set is drawn again (its reader's 409)
    p.unlink()
    assert (1, None) in stamp(tmp_path, files)
    cache.figures(("job", 1), files, build)
    assert build.n == 3


def test_zoomed_and_full_views_are_encoded_each_time_and_sets_are_bounded(tmp_path):
    cache, build, files = FigureCache(tmp_path, sets=2, views=2), Builds(), _files(tmp_path)
    zoom = View(width=448, x_range=(10.0, 20.0))
    a = cache.body(("job", 1), files, build, zoom, encode)
    assert cache.body(("job", 1), files, build, zoom, encode) is not a
    full = json.loads(cache.body(("job", 1), files, build, View(width=None), encode))
    assert "decimated" not in full["figures"][0]
    assert build.n == 1
    for w in (300, 400, 500):  # three views of a set that keeps two
        cache.body(("job", 1), files, build, View(width=w), encode)
    assert len(cache._d[("job", 1)].views) == 2
    cache.figures(("job", 2), files, build)
    cache.figures(("job", 3), files, build)  # three sets of a cache that keeps two
    assert build.n == 3 and ("job", 1) not in cache._d
    cache.figures(("job", 1), files, build)
    assert build.n == 4
