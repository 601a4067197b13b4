"""What every figure builder shares: the FigureSet container, traces with units and hover
values, lean arrays, and the offline HTML export of the CLI.

A builder is a pure function of results (the documents and arrays the API returns) and
gives a :class:`FigureSet`: plotly Figures, each keyed and naming its thesis figure, and
tables (thesis tables with the thesis's numbers beside). ``FigureSet.to_dict()`` is the
JSON of ``/api/v1/figures``; :func:`.html.write_html` writes the same figures as one
self-contained HTML file (the plotly bundle inlined, no network).

Arrays in traces are numpy arrays, so plotly encodes them as typed arrays
(``{"dtype": "f4", "bdata": "<base64>", "shape": ...}``, decoded by plotly.js); floats are
stored as float32 (seven significant digits), which keeps the payload lean.
"""

from __future__ import annotations

import base64
import functools
import html
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import plotly.graph_objects as go

from .resolution import BUNDLE, Resolution, View, bundle, decimate

PHASES = ("a", "b", "c")
PHASE_COLOURS = ("#1f77b4", "#d62728", "#2ca02c")
METHOD_COLOURS = {
    "SIN": "#7f7f7f",
    "MCM": "#9467bd",
    "FDM": "#1f77b4",
    "TDM": "#d62728",
    "PLM": "#2ca02c",
    "FDM*": "#17becf",
    "TDM*": "#ff7f0e",
    "PLM*": "#8c564b",
}


def lean(a: Any) -> np.ndarray:
    """A float array as float32 (integers stay integers): the payload of a trace."""
    a = np.asarray(a)
    if a.dtype.kind in "iub":
        return np.ascontiguousarray(a)
    return np.ascontiguousarray(a, dtype=np.float32)


def values(v: Any) -> np.ndarray:
    """A trace's data as a numpy array, whichever way plotly holds it (a tuple, an array,
    or a typed-array spec ``{"dtype", "bdata", "shape"}``)."""
    if isinstance(v, dict) and "bdata" in v:
        a = np.frombuffer(base64.b64decode(v["bdata"]), dtype=np.dtype(v["dtype"]))
        shape = v.get("shape")
        if shape is not None:
            if isinstance(shape, str):
                shape = [int(s) for s in shape.split(",")]
            a = a.reshape(shape)
        return a
    return np.asarray(v)


def angle_deg(n: int, scale: float = 1.0) -> np.ndarray:
    """Angles of ``n`` equally spaced states over ``scale`` x 360 degrees."""
    return np.arange(n) * (360.0 * scale / n)


def hover(name: str, x: str, x_unit: str, y: str, y_unit: str, fmt: str = ".4g") -> str:
    """A hover template showing both coordinates with their units."""
    xu = f" {x_unit}" if x_unit else ""
    yu = f" {y_unit}" if y_unit else ""
    return (
        f"<b>{html.escape(name)}</b><br>{x}: %{{x:{fmt}}}{xu}<br>{y}: %{{y:{fmt}}}{yu}"
        "<extra></extra>"
    )


def line(
    x: Any,
    y: Any,
    name: str,
    *,
    x_label: str,
    x_unit: str,
    y_label: str,
    y_unit: str,
    colour: str | None = None,
    dash: str | None = None,
    mode: str = "lines",
    bundle: str | None = None,
    **kw: Any,
) -> dict[str, Any]:
    """A named line trace (a plotly ``scatter`` dict) with its units in the hover.
    ``bundle``: the name of the bundle it is drawn in, one trace with the other lines of
    that name beside it (:func:`.resolution.bundle`), its name then in the hover."""
    style: dict[str, Any] = {}
    if colour:
        style["color"] = colour
    if dash:
        style["dash"] = dash
    tr: dict[str, Any] = {
        "type": "scatter",
        "x": lean(x),
        "y": lean(y),
        "name": name,
        "mode": mode,
        "hovertemplate": hover(name, x_label, x_unit, y_label, y_unit),
        **kw,
    }
    if style:
        tr["line"] = style
    if bundle is not None:
        tr["meta"] = {
            BUNDLE: bundle,
            "hovertemplate": hover("%{text}", x_label, x_unit, y_label, y_unit),
        }
    return tr


def bars(
    x: Any, y: Any, name: str, *, x_label: str, x_unit: str, y_label: str, y_unit: str, **kw
) -> dict[str, Any]:
    """A named bar trace (a plotly ``bar`` dict) with its units in the hover."""
    return {
        "type": "bar",
        "x": lean(x),
        "y": lean(y),
        "name": name,
        "hovertemplate": hover(name, x_label, x_unit, y_label, y_unit),
        **kw,
    }


def axis_title(label: str, unit: str) -> str:
    """``"label (unit)"``: every axis carries its unit."""
    return f"{label} ({unit})"


LOG_DECADES = 5.0
"""A log-scale amplitude axis spans this many decades below the largest value: the
numerical noise of a spectrum (1e-18 of an exactly sinusoidal table) is not drawn."""


def log_axis(*arrays: Any, decades: float = LOG_DECADES) -> dict[str, Any]:
    """A log y axis from ``decades`` below the largest positive value of ``arrays`` to a
    little above it (plotly's log ranges are in decades)."""
    peak = max((float(np.nanmax(np.abs(a))) for a in arrays if np.size(a)), default=0.0)
    # powers of ten throughout (plotly's default mixes 0.001 with SI prefixes like 100µ)
    if not np.isfinite(peak) or peak <= 0.0:
        return {"type": "log", "exponentformat": "power"}
    top = np.log10(peak) + 0.15
    return {
        "type": "log",
        "range": [float(top - 0.15 - decades), float(top)],
        "exponentformat": "power",
    }


def orders_axis(orders: Any, amplitude: Any, *, floor: float = 10**-LOG_DECADES) -> dict:
    """An x axis over the harmonic orders that carry something: up to two orders past the
    highest whose amplitude reaches ``floor`` of the largest (the rest would be an empty
    stretch of the chart)."""
    o = np.asarray(orders, dtype=float)
    a = np.abs(np.asarray(amplitude, dtype=float))
    a = a.reshape(a.shape[0], -1).max(axis=1) if a.ndim > 1 else a
    if not o.size or not np.any(a > 0):
        return {}
    last = float(o[np.nonzero(a >= floor * a.max())[0][-1]])
    step = float(np.min(np.diff(o))) if o.size > 1 else 1.0
    return {"range": [float(o[0]) - step, last + 2 * step]}


def _merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in extra.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


EMPTY_TEMPLATE = {"data": {"scatter": [{"type": "scatter"}]}}
"""No plotly.py template, in the form plotly's validation gives an empty one."""
VALIDATE = False
"""Whether :func:`figure` validates by default (the tests turn it on to check that the
JSON is the same either way)."""


def figure(
    traces: Iterable[Any],
    *,
    title: str,
    x: str,
    y: str,
    height: int = 420,
    validate: bool | None = None,
    **layout: Any,
) -> go.Figure:
    """A figure with its title and the two axis titles (each with its unit).

    ``layout`` entries are merged into the defaults (nested keys update). Plotly's property
    validation costs tens of milliseconds a figure (most of a stored job's figures'
    time), so it is skipped unless ``validate``: the figures are the same document either
    way (the tests validate every builder's JSON and check that it is), a colour scale
    named in a trace given as plotly's validation gives it. ``validate=None``:
    :data:`VALIDATE`.
    """
    if validate is None:
        validate = VALIDATE
    base = {
        # no plotly.py template: applying the default one costs ~60 ms a figure and adds
        # 7 kB of JSON; plotly.js's own defaults and the styles below are used instead
        "template": EMPTY_TEMPLATE,
        "title": {"text": title},
        "xaxis": {"title": {"text": x}, "gridcolor": "#e5e5e5", "zeroline": False},
        "yaxis": {"title": {"text": y}, "gridcolor": "#e5e5e5", "zeroline": False},
        "height": height,
        "margin": {"l": 70, "r": 20, "t": 60, "b": 60},
        "legend": {"orientation": "h", "y": -0.2},
        "hovermode": "closest",
        "plot_bgcolor": "white",
    }
    data = list(traces)
    if not validate:
        data = [_named_scales(t) for t in data]
    return go.Figure(data=data, layout=_merge(base, layout), _validate=validate)


def _named_scales(trace: Any) -> Any:
    """A trace dict with a named colour scale (``"Viridis"``) given as its list of stops,
    as plotly's validation gives it."""
    if not isinstance(trace, dict) or not isinstance(trace.get("colorscale"), str):
        return trace
    return {**trace, "colorscale": _scale(trace["colorscale"], str(trace.get("type", "")))}


@functools.cache
def _scale(name: str, trace_type: str) -> tuple[tuple[float, str], ...]:
    from _plotly_utils.basevalidators import ColorscaleValidator

    stops = ColorscaleValidator("colorscale", trace_type).validate_coerce(name)
    return tuple((float(v), str(c)) for v, c in stops)


def histogram_bins(v: np.ndarray, n_bins: int) -> tuple[dict[str, float] | None, int]:
    """Explicit bins of ``n_bins`` over the values' range (plotly's ``xbins``) and the
    largest count in them; ``(None, count)`` when the values have no spread."""
    v = np.asarray(v, dtype=float)
    v = v[np.isfinite(v)]
    if v.size < 2 or np.ptp(v) == 0.0:
        return None, int(v.size)
    size = float(np.ptp(v)) / n_bins
    start, end = float(v.min()), float(v.max()) + 0.5 * size
    counts, _ = np.histogram(v, bins=n_bins + 1, range=(start, start + (n_bins + 1) * size))
    return {"start": start, "end": end, "size": size}, int(counts.max())


def count_axis(title: str, largest: int) -> dict[str, Any]:
    """A y axis of counts (motors, rigs): whole-number ticks from 0 whatever the largest
    count (plotly's automatic ticks go to 0.2 steps for a few counts)."""
    step = 1
    for s in (1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000):
        step = s
        if largest / s <= 6:
            break
    return {"title": {"text": title}, "tick0": 0, "dtick": step, "rangemode": "tozero"}


_TYPED = {"f": np.float32, "i": np.int32, "u": np.uint32, "b": np.uint8}


def typed_array(a: np.ndarray) -> dict[str, Any]:
    """plotly's typed-array spec of an array (little-endian float32 / int32 / uint32)."""
    a = np.ascontiguousarray(
        a, dtype=np.dtype(_TYPED.get(a.dtype.kind, np.float32)).newbyteorder("<")
    )
    spec: dict[str, Any] = {
        "dtype": a.dtype.str.lstrip("<|"),
        "bdata": base64.b64encode(a.tobytes()).decode("ascii"),
    }
    if a.ndim > 1:
        spec["shape"] = ",".join(str(d) for d in a.shape)
    return spec


def _encode(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind in "fiub":
            return typed_array(obj)
        return [_encode(v) for v in obj.tolist()]
    if isinstance(obj, dict):
        return {k: _encode(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_encode(v) for v in obj]
    if isinstance(obj, np.generic):
        return _encode(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _parts(fig: go.Figure) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    data, layout = getattr(fig, "_data", None), getattr(fig, "_layout", None)
    if data is None or layout is None:  # pragma: no cover - another plotly's internals
        doc = fig.to_plotly_json()
        return doc["data"], doc["layout"]
    return data, layout


def figure_dict(fig: go.Figure, view: View | None = None) -> dict[str, Any]:
    """The figure as JSON (``{"data", "layout"}``), arrays as plotly typed arrays; its
    line traces cut to ``view``'s width and x range (:mod:`.resolution`; every point
    without a view).

    The same document as ``json.loads(fig.to_json())``, made without plotly's generic
    encoder (which re-inspects every element and costs tens of milliseconds a figure).
    """
    return _figure_json(fig, view)[0]


def _figure_json(
    fig: go.Figure, view: View | None
) -> tuple[dict[str, Any], Resolution | None, bool]:
    """The figure's JSON, what its traces were cut to, and whether a bundle of its lines
    was sent as one trace."""
    data, layout = _parts(fig)
    res = None
    bundled = False
    if view is not None:
        data, res = decimate(data, layout, width=view.width, x_range=view.x_range)
        if view.width is not None:  # drawn at a width: a bundle as one trace
            n = len(data)
            data = bundle(data)
            bundled = len(data) < n
    return {"data": [_encode(t) for t in data], "layout": _encode(layout)}, res, bundled


def cell(v: Any) -> Any:
    """A table cell as JSON: numpy to Python, NaN and infinities to None."""
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, list | tuple):
        return [cell(x) for x in v]
    return v


class Chart:
    """One chart of a FigureSet.

    key : str
    thesis : str
        The thesis figure it corresponds to.
    figure : plotly Figure, or a function that builds it
        A function is called when the figure is first needed (a request that asks only
        for other charts of the set never builds it); ``title`` and ``height`` then give
        its stub without building it.
    wide : bool
        Drawn across the page's width (a 3D surface), not in a column.
    alt : (str, str) or None
        ``(key, label)``: another chart of the set that draws the same data another way (a
        map's 3D surface), which a page draws in this chart's card when asked (its button
        says ``label``) and does not lay out as a card of its own.
    """

    __slots__ = ("_figure", "_height", "_title", "alt", "key", "thesis", "wide")

    def __init__(
        self,
        *,
        key: str,
        thesis: str,
        figure: go.Figure | Callable[[], go.Figure],
        wide: bool = False,
        alt: tuple[str, str] | None = None,
        title: str | None = None,
        height: int | None = None,
    ) -> None:
        self.key, self.thesis, self.wide, self.alt = key, thesis, wide, alt
        self._figure, self._title, self._height = figure, title, height

    @property
    def figure(self) -> go.Figure:
        if not isinstance(self._figure, go.Figure):
            self._figure = self._figure()
        return self._figure

    @property
    def title(self) -> str:
        if self._title is not None and not isinstance(self._figure, go.Figure):
            return self._title
        return self.figure.layout.title.text or self.key

    @property
    def height(self) -> int | None:
        if self._height is not None and not isinstance(self._figure, go.Figure):
            return self._height
        return self.figure.layout.height

    def renamed(self, key: str, alt: tuple[str, str] | None) -> Chart:
        """The same chart under another key (built or not)."""
        return Chart(
            key=key,
            thesis=self.thesis,
            figure=self._figure,
            wide=self.wide,
            alt=alt,
            title=self._title,
            height=self._height,
        )

    def to_dict(self, view: View | None = None) -> dict[str, Any]:
        """The chart as JSON; its line traces cut to ``view`` (every point without one).
        A chart whose traces were cut says so: ``decimated`` (true) and ``resolution``
        (its plot area's pixel columns, the points of its longest trace and the most
        points a trace was sent with); one cut to an x range gives it (``x_range``); one
        whose lines were sent as one trace (a bundle) says ``bundled`` (true): its CSV is
        made of the full figure, a column per line."""
        fig, res, bundled = _figure_json(self.figure, view)
        out: dict[str, Any] = {
            "key": self.key,
            "title": self.title,
            "thesis": self.thesis,
            "figure": fig,
        }
        if self.wide:
            out["wide"] = True
        if self.alt is not None:
            out["alt"] = {"key": self.alt[0], "label": self.alt[1]}
        if res is not None:
            out["decimated"] = res.decimated
            out["resolution"] = res.to_dict()
        if bundled:
            out["bundled"] = True
        if view is not None and view.x_range is not None:
            out["x_range"] = list(view.x_range)
        return out

    def stub(self) -> dict[str, Any]:
        """The chart without its figure: what a page needs to lay out its card (key,
        title, thesis figure, height, width) before it asks for the figure."""
        out: dict[str, Any] = {
            "key": self.key,
            "title": self.title,
            "thesis": self.thesis,
            "stub": True,
            "height": self.height,
        }
        if self.wide:
            out["wide"] = True
        if self.alt is not None:
            out["alt"] = {"key": self.alt[0], "label": self.alt[1]}
        return out


@dataclass(slots=True)
class Table:
    """A table of a FigureSet (a thesis table, with the thesis's numbers beside)."""

    key: str
    title: str
    thesis: str
    columns: list[str]
    rows: list[list[Any]]

    def to_dict(self) -> dict[str, Any]:
        return {
            "key": self.key,
            "title": self.title,
            "thesis": self.thesis,
            "columns": list(self.columns),
            "rows": [[cell(v) for v in r] for r in self.rows],
        }


@dataclass(slots=True)
class FigureSet:
    """Figures and tables of one view (the response of every ``/figures`` endpoint)."""

    figures: list[Chart] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)

    def add(
        self,
        key: str,
        thesis: str,
        fig: go.Figure,
        *,
        wide: bool = False,
        alt: tuple[str, str] | None = None,
    ) -> None:
        self.figures.append(Chart(key=key, thesis=thesis, figure=fig, wide=wide, alt=alt))

    def add_lazy(
        self,
        key: str,
        thesis: str,
        build: Callable[[], go.Figure],
        *,
        title: str,
        height: int,
        wide: bool = False,
        alt: tuple[str, str] | None = None,
    ) -> None:
        """A chart built when first needed: ``build()`` must give a figure of this
        ``title`` and ``height`` (a set of many charts, of which a page asks for one or
        two at a time, builds only those)."""
        self.figures.append(
            Chart(
                key=key, thesis=thesis, figure=build, wide=wide, alt=alt, title=title, height=height
            )
        )

    def table(
        self, key: str, title: str, thesis: str, columns: Sequence[str], rows: Sequence[Any]
    ) -> None:
        self.tables.append(
            Table(key=key, title=title, thesis=thesis, columns=list(columns), rows=list(rows))
        )

    def extend(self, other: FigureSet, prefix: str = "") -> FigureSet:
        for c in other.figures:
            alt = None if c.alt is None else (prefix + c.alt[0], c.alt[1])
            self.figures.append(c.renamed(prefix + c.key, alt))
        for t in other.tables:
            self.tables.append(
                Table(
                    key=prefix + t.key,
                    title=t.title,
                    thesis=t.thesis,
                    columns=t.columns,
                    rows=t.rows,
                )
            )
        return self

    def chart(self, key: str) -> Chart:
        for c in self.figures:
            if c.key == key:
                return c
        raise KeyError(f"no figure {key!r}; figures: {[c.key for c in self.figures]}")

    def get_table(self, key: str) -> Table:
        for t in self.tables:
            if t.key == key:
                return t
        raise KeyError(f"no table {key!r}; tables: {[t.key for t in self.tables]}")

    def to_dict(self, view: View | None = None) -> dict[str, Any]:
        """The set as JSON: every figure and table at full resolution, or as ``view``
        asks (:class:`~.resolution.View`: cut to a width, only some figures, the first in
        full and the rest as stubs, an x range). KeyError for a key it does not hold."""
        if view is None:
            return {
                "figures": [c.to_dict() for c in self.figures],
                "tables": [t.to_dict() for t in self.tables],
            }
        figures = self.figures
        if view.keys is not None:
            for k in view.keys:
                self.chart(k)  # KeyError naming the figures it holds
            figures = [c for c in figures if c.key in view.keys]
        first = len(figures) if view.first is None else view.first
        return {
            "figures": [c.to_dict(view) if k < first else c.stub() for k, c in enumerate(figures)],
            "tables": [] if view.keys is not None else [t.to_dict() for t in self.tables],
        }
