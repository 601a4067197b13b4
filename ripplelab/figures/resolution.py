"""No more points than a chart can show: how a FigureSet is sent (:class:`View`) and the
min/max decimation of its long line traces.

A line trace longer than two points per pixel column of its plot area is cut, column by
column, to the point of the smallest and the point of the largest value (each at its own x,
in their order along the trace), and its first and last points: every peak and every dip
of the full trace is drawn, at the pixel where it is, with at most two points a pixel. The
columns split the x extent of the chart's decimated traces (or the range asked for) into
equal spans, one per pixel of the plot area's width: the chart's width less its left and
right margins, times its x axis's domain.

Only traces drawn as plain lines are cut (``scatter`` or ``scattergl``, mode ``lines``,
numeric x in increasing order, given or evenly spaced by ``x0``/``dx``); markers, bars,
surfaces and the rest are sent whole. Arrays of one value a point (``customdata``,
``text``, marker colours, error bars) follow the points kept.

A chart drawn at a width sends a *bundle* of line traces as one trace (:func:`bundle`): the
thirty set-points of figs 7.21 and 7.22 are thirty lines of one style, named in their hover
and not in the legend, and a browser draws one trace of thirty segments in a fraction of
the time it lays out thirty traces. Every point is still sent (each member cut on its own)
and the CSV (every point, no width) has a column per member.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

DEFAULT_WIDTH = 1200
"""The chart width (CSS pixels) a figure is sent for when the request names none: a chart
across a wide screen. The dashboard sends the width of its charts (``?width=``)."""
MIN_WIDTH, MAX_WIDTH = 100, 8000
"""The widths a request may name."""
MIN_COLUMNS = 50
"""The fewest pixel columns a plot area is counted as (a very narrow chart still shows
its trace's shape)."""
LINE_TYPES = ("scatter", "scattergl")
PER_POINT = ("customdata", "text", "hovertext", "ids", "meta")
"""Trace attributes that may carry one value a point."""
NESTED_PER_POINT = {
    "marker": ("color", "size", "symbol", "opacity"),
    "error_x": ("array", "arrayminus"),
    "error_y": ("array", "arrayminus"),
}


@dataclass(frozen=True, kw_only=True, slots=True)
class View:
    """How a FigureSet is sent: the query of the ``/figures`` endpoints.

    width : int or None
        The width (CSS pixels) of the charts it is drawn in: each line trace is cut to at
        most two points a pixel column of its plot area. None: every point (full
        resolution).
    keys : tuple of str or None
        Only these figures, in the set's order, and no tables. None: every figure and
        table.
    first : int or None
        Only the first ``first`` figures in full; the others as stubs (their key, title,
        thesis figure, height and whether they are wide), for a page that lays out every
        card at once and asks for a chart when it scrolls near.
    x_range : (float, float) or None
        Only the points of the cut traces between these x values, and one either side
        (a zoomed chart); cut to the width within that range.
    """

    width: int | None = DEFAULT_WIDTH
    keys: tuple[str, ...] | None = None
    first: int | None = None
    x_range: tuple[float, float] | None = None


FULL = View(width=None)
"""Every point of every figure, and the tables."""


# ----------------------------------------------------------------------------------------
# The decimation


def minmax_indices(x: np.ndarray, y: np.ndarray, columns: int, lo: float, hi: float) -> np.ndarray:
    """The indices kept of a trace whose ``x`` increases: in each of ``columns`` equal spans
    of ``[lo, hi]`` the point of the smallest and the point of the largest ``y`` (the first
    such point where several tie; where the column holds a gap, its first NaN, so that the
    line breaks there too), and the trace's first and last points, in increasing order.

    Points outside ``[lo, hi]`` count in the first or the last column.
    """
    n = y.size
    if n == 0:
        return np.zeros(0, dtype=np.intp)
    span = (hi - lo) or 1.0
    col = np.clip(np.floor((x - lo) * (columns / span)), 0, columns - 1).astype(np.int64)
    starts = np.flatnonzero(np.r_[True, col[1:] != col[:-1]])  # x increases: columns in runs
    nan = np.isnan(y)
    keep = np.zeros(n, dtype=bool)
    keep[_extremes(np.where(nan, np.inf, y), starts)] = True
    keep[_extremes(-np.where(nan, -np.inf, y), starts)] = True
    if nan.any():
        gaps = np.flatnonzero(nan)
        keep[gaps[np.r_[True, col[gaps[1:]] != col[gaps[:-1]]]]] = True
    keep[0] = keep[-1] = True
    return np.flatnonzero(keep)


def _extremes(v: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """The index of the first smallest value of each run of ``v`` (runs begin at
    ``starts``)."""
    run = np.repeat(np.arange(starts.size), np.diff(np.r_[starts, v.size]))
    hits = np.flatnonzero(v == np.minimum.reduceat(v, starts)[run])
    return hits[np.r_[True, run[hits[1:]] != run[hits[:-1]]]]


def plot_columns(layout: Mapping[str, Any], width: int, xaxis: str = "x") -> int:
    """The pixel columns of the plot area of ``xaxis`` in a chart ``width`` pixels wide:
    the width less the left and right margins, times the axis's domain."""
    margin = layout.get("margin") or {}
    left = _number(margin.get("l"), 80.0)
    right = _number(margin.get("r"), 80.0)
    ax = layout.get("xaxis" + xaxis[1:]) or {}
    d0, d1 = (ax.get("domain") or (0.0, 1.0))[:2]
    return max(MIN_COLUMNS, int((width - left - right) * (float(d1) - float(d0))))


def _number(v: Any, default: float) -> float:
    return float(v) if isinstance(v, int | float) else default


# ----------------------------------------------------------------------------------------
# Traces


def _line_xy(tr: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray] | None:
    """A plain line trace's x and y as arrays (x from ``x0``/``dx`` when evenly spaced), or
    None for a trace that is not cut (markers, bars, fills, 2-D data, x not increasing...)."""
    if tr.get("fill") not in (None, "none"):
        return None
    xy = _plain_xy(tr)
    if xy is None or xy[1].size < 3:
        return None
    x, y = xy
    x = x.astype(float)
    if not np.all(np.isfinite(x)) or np.any(np.diff(x) < 0):
        return None
    return x, y.astype(float) if y.dtype.kind != "f" else y


def _plain_xy(tr: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray] | None:
    """A ``lines`` trace's numeric x and y, of one dimension and any length (x from
    ``x0``/``dx`` when evenly spaced), or None."""
    if tr.get("type", "scatter") not in LINE_TYPES or tr.get("mode", "lines") != "lines":
        return None
    y = tr.get("y")
    if y is None or isinstance(y, str):
        return None
    y = np.asarray(y)
    x = tr.get("x")
    if x is None:
        x = _number(tr.get("x0"), 0.0) + _number(tr.get("dx"), 1.0) * np.arange(y.size)
    x = np.asarray(x)
    if y.ndim != 1 or x.shape != y.shape or y.dtype.kind not in "fiu" or x.dtype.kind not in "fiu":
        return None
    return x, y


def _take(v: Any, idx: np.ndarray, n: int) -> Any:
    """``v`` at the points ``idx`` when it holds one value a point of ``n``; else as it is."""
    if isinstance(v, np.ndarray) and v.ndim >= 1 and v.shape[0] == n:
        return v[idx]
    if isinstance(v, list | tuple) and len(v) == n:
        return [v[i] for i in idx]
    return v


def _cut(tr: Mapping[str, Any], x: np.ndarray, idx: np.ndarray) -> dict[str, Any]:
    """The trace at the points ``idx``: x given explicitly, per-point arrays with them."""
    n = x.size
    out = {k: v for k, v in tr.items() if k not in ("x0", "dx")}
    y = np.asarray(tr["y"])
    out["y"] = y[idx]
    xs = tr.get("x")
    out["x"] = np.asarray(xs)[idx] if xs is not None else x[idx].astype(np.float32)
    for k in PER_POINT:
        if k in out:
            out[k] = _take(out[k], idx, n)
    for k, subs in NESTED_PER_POINT.items():
        if isinstance(out.get(k), Mapping):
            out[k] = {s: (_take(v, idx, n) if s in subs else v) for s, v in out[k].items()}
    return out


@dataclass(frozen=True, slots=True)
class Resolution:
    """What a chart was cut to: its plot area's pixel columns, the most points a trace had
    and the most it was sent with, and whether a trace was decimated (not only cut to an
    x range)."""

    columns: int
    full_points: int
    points: int
    decimated: bool

    def to_dict(self) -> dict[str, int]:
        return {"columns": self.columns, "full_points": self.full_points, "points": self.points}


def decimate(
    data: Sequence[Mapping[str, Any]],
    layout: Mapping[str, Any],
    *,
    width: int | None,
    x_range: tuple[float, float] | None = None,
) -> tuple[list[Mapping[str, Any]], Resolution | None]:
    """A chart's traces cut to ``width`` (:func:`minmax_indices` on every plain line trace
    longer than two points a column; within ``x_range`` when given), and what they were
    cut to (None when no trace was)."""
    if width is None and x_range is None:
        return list(data), None
    lines = {k: xy for k, tr in enumerate(data) if (xy := _line_xy(tr)) is not None}
    extent: dict[str, list[float]] = {}
    for k, (x, _) in lines.items():
        ax = str(data[k].get("xaxis", "x"))
        lo, hi = extent.get(ax, (np.inf, -np.inf))
        extent[ax] = [min(lo, float(x[0])), max(hi, float(x[-1]))]
    out: list[Mapping[str, Any]] = list(data)
    full = sent = columns_used = 0
    decimated = False
    for k, (x, y) in lines.items():
        ax = str(data[k].get("xaxis", "x"))
        columns = plot_columns(layout, width or MAX_WIDTH, ax)
        if width is None:
            columns = max(columns, x.size)
        lo, hi = x_range if x_range is not None else extent[ax]
        sel = np.arange(x.size)
        if x_range is not None:  # the points in the range and one either side
            a = max(int(np.searchsorted(x, lo, side="left")) - 1, 0)
            b = min(int(np.searchsorted(x, hi, side="right")) + 1, x.size)
            sel = sel[a:b]
        if sel.size > 2 * columns + 2:
            sel = sel[minmax_indices(x[sel], y[sel], columns, lo, hi)]
            decimated = True
        elif sel.size == x.size:
            continue  # short enough: sent whole
        out[k] = _cut(data[k], x, sel)
        full, sent = max(full, x.size), max(sent, sel.size)
        columns_used = max(columns_used, columns)
    if not full:
        return out, None
    return out, Resolution(columns_used, full, sent, decimated)


# ----------------------------------------------------------------------------------------
# Bundles


BUNDLE = "bundle"
"""The key, in a line trace's ``meta``, of the bundle it belongs to: ``{"bundle": name,
"hovertemplate": template}``, the template showing each point's member (``%{text}``)."""


def _bundle_of(tr: Mapping[str, Any]) -> tuple | None:
    """The bundle a trace is drawn in, with its type and axes (the members of one bundle
    share them), or None."""
    meta = tr.get("meta")
    name = meta.get(BUNDLE) if isinstance(meta, Mapping) else None
    if name is None:
        return None
    return (name, tr.get("type", "scatter"), tr.get("xaxis", "x"), tr.get("yaxis", "y"))


def bundle(data: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """The traces, each run of consecutive plain line traces of one bundle (their ``meta``
    names it: :data:`BUNDLE`; one type and the same axes) joined into one trace: the
    members one after another, a gap (NaN) between two, each point's member named in
    ``text`` (for the bundle's hover template), the style of the first member. A bundle
    with a member that is not a plain numeric line is left as it is."""
    out: list[Mapping[str, Any]] = []
    k = 0
    while k < len(data):
        name = _bundle_of(data[k])
        end = k + 1
        while name is not None and end < len(data) and _bundle_of(data[end]) == name:
            end += 1
        group = data[k:end]
        joined = _join(group) if len(group) > 1 else None
        if joined is None:
            out.extend(group)
        else:
            out.append(joined)
        k = end
    return out


def _join(group: Sequence[Mapping[str, Any]]) -> dict[str, Any] | None:
    parts = [_plain_xy(tr) for tr in group]  # a zoom may leave a member 1 or 2 points
    if any(p is None for p in parts):
        return None
    gap = np.array([np.nan], dtype=np.float32)
    xs: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    text: list[str] = []
    for k, (tr, (x, y)) in enumerate(zip(group, parts, strict=True)):
        if k:
            xs.append(gap)
            ys.append(gap)
            text.append("")
        xs.append(x.astype(np.float32))
        ys.append(y.astype(np.float32))
        text.extend([str(tr.get("name", ""))] * y.size)
    first = group[0]
    meta = first["meta"]
    out = {
        k: v
        for k, v in first.items()
        if k not in ("x", "y", "x0", "dx", "name", "meta", "hovertemplate", *PER_POINT)
    }
    out.update(
        x=np.concatenate(xs),
        y=np.concatenate(ys),
        text=text,
        name=str(meta[BUNDLE]),  # per-point arrays other than x, y, text are not kept
        connectgaps=False,
    )
    if meta.get("hovertemplate"):
        out["hovertemplate"] = meta["hovertemplate"]
    return out
