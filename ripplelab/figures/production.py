"""The production-line study's figures (§8.2.2): each motor's pulsating torque before and
after its PTD calibration from a brief test run, as histograms and per motor, and the
search for the shortest test.

The builder takes the study's summary (``ProductionStudy.to_dict()``, as the job stores it)
and its per-motor arrays (``ProductionStudy.arrays()``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import plotly.graph_objects as go

from ._common import FigureSet, axis_title, count_axis, figure, histogram_bins, lean
from .stored import StoredJob

BEFORE_COLOUR = "#d62728"
AFTER_COLOUR = "#2ca02c"
LIMITS_PCT = (1.0, 0.5)
REF = "§8.2.2 (beyond the thesis)"
NEEDED = ("before_pct", "after_pct")
UNIT = "% of T_max = 5 Nm"
SEARCH_COLUMNS = (
    "R (revs)",
    "S (set-points)",
    "R × S",
    "p50 (%)",
    "worst (%)",
    "under 1 % (% of motors)",
    "meets the target",
)


def _arr(arrays: Mapping[str, Any], name: str) -> np.ndarray:
    if name not in arrays:
        raise ValueError(f"the production study's array {name!r} is missing")
    return np.asarray(arrays[name], dtype=float)


def _histogram(
    values: np.ndarray, name: str, colour: str, unit: str, **bins: Any
) -> dict[str, Any]:
    tr = {
        "type": "histogram",
        "x": lean(values),
        "name": name,
        "opacity": 0.7,
        "marker": {"color": colour},
        "hovertemplate": f"<b>{name}</b><br>pulsating torque: %{{x}} {unit}<br>"
        "motors: %{y}<extra></extra>",
    }
    if "nbins" in bins:
        tr["nbinsx"] = int(bins["nbins"])
    if "xbins" in bins:
        tr["xbins"] = bins["xbins"]
    return tr


def _limit_lines(fig: go.Figure) -> None:
    for lim, dash in zip(LIMITS_PCT, ("dash", "dot"), strict=True):
        fig.add_vline(
            x=lim,
            line_dash=dash,
            line_color="#555",
            annotation_text=f"{lim:g} %",
            annotation_position="top right",
            annotation_font_size=10,
        )


def _row(label: str, d: Mapping[str, Any] | None) -> list[Any]:
    d = d or {}
    share = [d.get(f"share_under_{lim:g}_pct") for lim in LIMITS_PCT]
    return [
        label,
        d.get("p10"),
        d.get("p50"),
        d.get("p90"),
        d.get("worst"),
        *[None if s is None else 100.0 * s for s in share],
    ]


def _true_histogram(values: np.ndarray, name: str, colour: str, stage: str, n: int) -> go.Figure:
    """The true pulsating torque of every motor, before or after its calibration."""
    xbins, largest = histogram_bins(values, 30)
    fig = figure(
        [_histogram(values, name, colour, UNIT, **({"xbins": xbins} if xbins else {}))],
        title=f"Pulsating torque of {n} motors off the line {stage} calibration from a "
        "brief test run (true torque, §8.2.2)",
        x=axis_title("RMS pulsating torque (eq. 2.45)", UNIT),
        y=axis_title("motors", "count"),
        yaxis=count_axis(axis_title("motors", "count"), largest),
        bargap=0.05,
        height=380,
    )
    _limit_lines(fig)
    return fig


def _measured_histogram(bm: np.ndarray, am: np.ndarray, n: int) -> go.Figure:
    """Before and after as the bench's sensor reads them, on shared bins."""
    hi = float(max(bm.max(), am.max(), LIMITS_PCT[0]))
    bins = {"start": 0.0, "end": hi * 1.02, "size": hi / 60}  # shared: comparable bars
    edges = np.arange(61) * bins["size"]
    largest = int(max(np.histogram(bm, edges)[0].max(), np.histogram(am, edges)[0].max()))
    fig = figure(
        [
            _histogram(bm, "before: uncalibrated", BEFORE_COLOUR, UNIT, xbins=bins),
            _histogram(am, "after: PTD-calibrated", AFTER_COLOUR, UNIT, xbins=bins),
        ],
        title=f"Before and after as the bench's torque sensor reads them (datasheet "
        f"scaling, eq. 7.23), {n} motors",
        x=axis_title("RMS pulsating measured torque (eq. 2.45)", UNIT),
        y=axis_title("motors", "count"),
        yaxis=count_axis(axis_title("motors", "count"), largest),
        barmode="overlay",
        bargap=0.05,
        height=380,
    )
    _limit_lines(fig)
    return fig


def _before_after_figure(before: np.ndarray, after: np.ndarray) -> go.Figure:
    """Each motor after against before, the diagonal dotted."""
    top = float(max(before.max(), after.max(), LIMITS_PCT[0])) * 1.05
    motors = {
        "type": "scatter",
        "mode": "markers",
        "x": lean(before),
        "y": lean(after),
        "name": "motor",
        "marker": {"color": "#1f77b4", "size": 5, "opacity": 0.7},
        "customdata": np.arange(before.size, dtype=np.int32),
        "hovertemplate": "<b>motor %{customdata}</b><br>before: %{x:.3f} %<br>"
        "after: %{y:.3f} %<extra></extra>",
    }
    diagonal = {
        "type": "scatter",
        "mode": "lines",
        "x": lean([0.0, top]),
        "y": lean([0.0, top]),
        "name": "after = before",
        "line": {"color": "#999", "dash": "dot"},
        "hovertemplate": "after = before: %{x:.3f} %<extra></extra>",
    }
    return figure(
        [motors, diagonal],
        title="Each motor's pulsating torque after calibration against before (§8.2.2)",
        x=axis_title("before: uncalibrated", UNIT),
        y=axis_title("after: PTD-calibrated", UNIT),
        height=400,
    )


def _epsilon_figure(eps: np.ndarray, n: int) -> go.Figure:
    """The system gain each motor's bench found (§7.5.1)."""
    eps_bins, largest = histogram_bins(eps, max(4, int(np.ceil(2.0 * np.sqrt(eps.size)))))
    return figure(
        [
            {
                "type": "histogram",
                "x": lean(eps),
                **({"xbins": eps_bins} if eps_bins else {}),
                "name": "epsilon",
                "marker": {"color": "#1f77b4"},
                "hovertemplate": "epsilon: %{x}<br>motors: %{y}<extra></extra>",
            }
        ],
        title=f"System gain epsilon found on each motor's bench ({n} motors, §7.5.1)",
        x=axis_title("system gain epsilon", "dimensionless"),
        y=axis_title("motors", "count"),
        yaxis=count_axis(axis_title("motors", "count"), largest),
        bargap=0.05,
        height=340,
    )


def _tables(fs: FigureSet, summary: Mapping[str, Any], n: int) -> None:
    """The percentiles and shares under the limits, and the shortest-test search."""
    s = summary.get("summary") or {}
    columns = ["pulsating torque", "p10 (%)", "p50 (%)", "p90 (%)", "worst (%)"]
    columns += [f"under {lim:g} % (% of motors)" for lim in LIMITS_PCT]
    fs.table(
        "production_distribution",
        f"Pulsating torque over {n} motors, % of T_max = 5 Nm",
        REF,
        columns,
        [
            _row("before (true)", s.get("before")),
            _row("after (true)", s.get("after")),
            _row("before (measured)", s.get("before_measured")),
            _row("after (measured)", s.get("after_measured")),
        ],
    )
    search = summary.get("search") or []
    if search:
        target = s.get("target_share", 0.95)
        fs.table(
            "production_search",
            f"Shortest test keeping {100 * target:g} % of the motors under 1 % of T_max",
            REF,
            list(SEARCH_COLUMNS),
            [_search_row(r) for r in search],
        )


def _search_row(r: Mapping[str, Any]) -> list[Any]:
    return [
        r.get("revs"),
        r.get("setpoints"),
        r.get("test_revs"),
        r.get("p50"),
        r.get("worst"),
        None if r.get("share_under_1_pct") is None else 100 * r["share_under_1_pct"],
        "yes" if r.get("meets_target") else "no",
    ]


def production_figures(summary: Mapping[str, Any], arrays: Mapping[str, Any]) -> FigureSet:
    """Histograms of the pulsating torque before and after calibration (true and as the
    bench's sensor reads it), each motor's before against after, the system gain found
    on each bench, and the tables: percentiles, shares under 1 % and 0.5 % of T_max and
    the shortest-test search (§8.2.2).

    Parameters
    ----------
    summary : mapping
        ``ProductionStudy.to_dict()``.
    arrays : mapping
        ``ProductionStudy.arrays()``: at least ``before_pct`` and ``after_pct`` (n,).

    Returns
    -------
    FigureSet
    """
    before, after = _arr(arrays, "before_pct"), _arr(arrays, "after_pct")
    if before.ndim != 1 or before.shape != after.shape or before.size == 0:
        raise ValueError(
            f"before_pct and after_pct must be two (n,) arrays of the same n >= 1, got "
            f"{before.shape} and {after.shape}"
        )
    n = before.size
    fs = FigureSet()
    for key, values, name, colour, stage in (
        ("production_before", before, "before: uncalibrated", BEFORE_COLOUR, "before"),
        ("production_after", after, "after: PTD-calibrated", AFTER_COLOUR, "after"),
    ):
        fs.add(key, REF, _true_histogram(values, name, colour, stage, n))
    if "before_meas_pct" in arrays and "after_meas_pct" in arrays:
        bm, am = _arr(arrays, "before_meas_pct"), _arr(arrays, "after_meas_pct")
        fs.add("production_measured", "§8.2.2, eq. 7.23", _measured_histogram(bm, am, n))
    fs.add("production_before_after", REF, _before_after_figure(before, after))
    if "epsilon" in arrays:
        fs.add(
            "production_epsilon", "§7.5.1, fig. 7.18", _epsilon_figure(_arr(arrays, "epsilon"), n)
        )
    _tables(fs, summary, n)
    return fs


def job_figures(job: StoredJob) -> FigureSet:
    """A ``production`` job's figures from its summary and every array it stores."""
    return production_figures(job.summary(), job.all_arrays())
