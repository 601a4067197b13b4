"""No more points than a chart can show (``ripplelab.figures.resolution``): a decimated
trace keeps the smallest and the largest point of every pixel column, at their own x, so
that every peak and dip of the full trace is drawn where it is; only plain line traces are
cut; a FigureSet is sent as a View asks (stubs, chosen keys, an x range); and skipping
plotly's validation leaves every builder's JSON as it was."""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from test_figures_builders import _campaign, _rig_arrays, _w
from test_figures_kit import check_figure_set

from ripplelab.figures import FigureSet, _common, values
from ripplelab.figures._common import figure, line
from ripplelab.figures.campaign import campaign_figures
from ripplelab.figures.cogging import cogging_runs_figures
from ripplelab.figures.explorer import waveform_figures
from ripplelab.figures.motor import motor_figures
from ripplelab.figures.resolution import View, decimate, minmax_indices, plot_columns
from ripplelab.figures.run import run_figures
from ripplelab.sim.motor import cdu_motor


def _columns(x: np.ndarray, columns: int, lo: float, hi: float) -> np.ndarray:
    return np.clip(np.floor((x - lo) * columns / (hi - lo)), 0, columns - 1).astype(int)


@pytest.mark.parametrize("spacing", ["even", "uneven"])
def test_each_pixel_column_keeps_its_smallest_and_largest_point(spacing):
    rng = np.random.default_rng(3)
    n, columns = 20_000, 300
    x = np.arange(n) / n if spacing == "even" else np.sort(rng.uniform(0, 1, n)) ** 2
    y = np.cumsum(rng.normal(size=n))  # a rough signal, peaks and dips everywhere
    y[5000] += 80.0  # a one-sample spike
    y[12000] -= 80.0  # a one-sample dip
    lo, hi = float(x[0]), float(x[-1])
    idx = minmax_indices(x, y, columns, lo, hi)
    assert np.all(np.diff(idx) > 0) and idx[0] == 0 and idx[-1] == n - 1
    assert 5000 in idx and 12000 in idx
    col, kept = _columns(x, columns, lo, hi), _columns(x[idx], columns, lo, hi)
    for c in np.unique(col):
        ys = y[idx][kept == c]
        assert ys.min() == y[col == c].min() and ys.max() == y[col == c].max(), c
        assert ys.size <= 2 + (c in (col[0], col[-1])), c  # the ends: first, last points
    assert idx.size <= 2 * columns + 2


def test_a_gap_stays_a_gap_and_a_flat_column_is_one_point():
    x = np.arange(1000.0)
    y = np.ones(1000)
    y[400:430] = np.nan
    idx = minmax_indices(x, y, 50, 0.0, 999.0)
    assert np.isnan(y[idx]).sum() >= 1  # the line breaks where the trace does
    assert idx.size <= 50 + 2 + 2  # flat: the first point of each column


def test_plot_columns_are_the_plot_areas_pixels():
    layout = {"margin": {"l": 70, "r": 20}, "xaxis2": {"domain": [0.5, 1.0]}}
    assert plot_columns(layout, 448) == 358
    assert plot_columns(layout, 448, "x2") == 179
    assert plot_columns(layout, 60) == 50  # never fewer than a readable shape


def _fig(n=8192):
    x = np.arange(n) / 4096
    y = np.sin(2 * np.pi * 7 * x) + 0.01 * np.random.default_rng(0).normal(size=n)
    spec = {"x_label": "position", "x_unit": "rev", "y_label": "torque", "y_unit": "Nm"}
    traces = [
        line(x, y, "torque", **spec),
        line(x, y, "markers", **spec, mode="markers"),
        {"type": "bar", "x": np.arange(20), "y": np.arange(20.0), "name": "bars"},
        {**line(x, 2 * y, "evenly spaced", **spec, customdata=np.arange(n)), "x0": 0.0},
    ]
    del traces[3]["x"]
    traces[3]["dx"] = 1 / 4096
    return figure(traces, title="t (§6.5)", x="position (rev)", y="torque (Nm)")


def test_line_traces_are_cut_to_the_width_and_the_rest_sent_whole():
    fig = _fig()
    data, layout = fig._data, fig._layout
    out, res = decimate(data, layout, width=448)
    columns = 448 - 70 - 20
    assert res.columns == columns and res.full_points == 8192 and res.points <= 2 * columns + 2
    cut = out[0]
    assert 0 < values(cut["y"]).size <= 2 * columns + 2
    # each kept point is a point of the full trace, at its own x
    full_x, full_y = np.asarray(data[0]["x"]), np.asarray(data[0]["y"])
    pos = np.searchsorted(full_x, values(cut["x"]))
    assert_array_equal(full_y[pos], values(cut["y"]))
    assert out[1] is data[1] and out[2] is data[2]  # markers and bars: every point
    even = out[3]  # x0/dx: the kept points' x given explicitly, customdata follows them
    assert "x0" not in even and "dx" not in even
    assert_allclose(values(even["x"]), values(even["customdata"]) / 4096, rtol=1e-6)
    assert_allclose(values(even["y"]), 2 * full_y[np.asarray(even["customdata"])], rtol=1e-6)


def test_a_zoomed_range_is_every_point_between_and_one_either_side():
    fig = _fig()
    out, res = decimate(fig._data, fig._layout, width=448, x_range=(0.5, 0.6))
    x = values(out[0]["x"])
    full_x = np.asarray(fig._data[0]["x"])
    inside = full_x[(full_x >= 0.5) & (full_x <= 0.6)]
    assert inside.size < 2 * 358  # narrow enough: every point of it
    assert_allclose(x[1:-1], inside, rtol=1e-7)
    assert x[0] < 0.5 < 0.6 < x[-1]
    assert res.points == x.size and res.full_points == 8192


def test_a_set_is_sent_as_the_view_asks():
    fs = FigureSet()
    fs.add("first", "§6.5", _fig())
    fs.add("second", "§6.5", _fig(100))
    fs.table("t", "a table", "§6.5", ["a"], [[1]])
    d = fs.to_dict(View(width=448, first=1))
    first = d["figures"][0]
    assert first["decimated"] is True
    res = first["resolution"]
    assert res["columns"] == 358 and res["full_points"] == 8192
    assert res["points"] == values(first["figure"]["data"][0]["y"]).size <= 2 * 358 + 2
    stub = d["figures"][1]
    assert stub["stub"] and "figure" not in stub and stub["height"] == 420
    assert d["tables"][0]["key"] == "t"
    d = fs.to_dict(View(width=448, keys=("second",)))
    assert [f["key"] for f in d["figures"]] == ["second"] and d["tables"] == []
    assert "decimated" not in d["figures"][0]  # 100 points: sent whole
    with pytest.raises(KeyError, match="third"):
        fs.to_dict(View(keys=("third",)))
    full = fs.to_dict()
    assert values(full["figures"][0]["figure"]["data"][0]["y"]).size == 8192


def test_validating_changes_no_builders_json(monkeypatch):
    """Plotly's validation is skipped when the figures are built (it is most of a stored
    job's figures' time); with it the JSON of every builder is the same document."""
    m = cdu_motor(n_enc=512)
    summary, arrays = _campaign()
    builders = [
        lambda: motor_figures(m.P, m.K, m.tau_cog, name="cdu"),
        lambda: waveform_figures([_w(m, "tdm"), _w(m, "sin")], pole_pairs=m.P, validate=None),
        lambda: run_figures(_rig_arrays(), {"pulsating_pct": 1.0}, pole_pairs=4),
        lambda: campaign_figures(summary, arrays),
        lambda: cogging_runs_figures(arrays["cogging_runs"]),
    ]
    for build in builders:
        fast = check_figure_set(build())
        monkeypatch.setattr(_common, "VALIDATE", True)
        slow = check_figure_set(build())
        monkeypatch.setattr(_common, "VALIDATE", False)
        assert fast == slow
    assert isinstance(go.Figure(fast["figures"][0]["figure"]), go.Figure)


def test_a_bundle_of_set_points_is_one_trace_of_every_members_points():
    """Fig. 7.21 at a width: the thirty set-points sent as one trace, each member cut on its
    own (each pixel column's smallest and largest point kept) and separated from the next
    by a gap, every point named by its set-point; every point (the CSV's) a trace a
    set-point, as the builder made them."""
    rng = np.random.default_rng(5)
    n_runs, n = 30, 4096
    theta = np.arange(n) * (360.0 / n)
    runs = 0.3 * np.sin(np.deg2rad(theta) * 24)[None, :] + rng.normal(0, 0.02, (n_runs, n))
    labels = [f"{t} Nm, {f} Hz" for f in (0.5, 1, 2, 4, 8) for t in range(1, 7)]
    fs = cogging_runs_figures(runs, labels=labels, estimate=runs.mean(axis=0))
    width = 448
    sent = fs.to_dict(View(width=width, keys=("cogging_runs",)))["figures"][0]
    data = sent["figure"]["data"]
    assert [t["name"] for t in data] == ["set-points", "cogging estimate (calibration)"]
    b = data[0]
    x, y, text = values(b["x"]), values(b["y"]), np.asarray(b["text"], dtype=object)
    gaps = np.flatnonzero(np.isnan(y))
    assert gaps.size == n_runs - 1 and np.all(np.isnan(x[gaps])) and set(text[gaps]) == {""}
    assert "%{text}" in b["hovertemplate"] and b["connectgaps"] is False
    columns = plot_columns(sent["figure"]["layout"], width)
    for k, label in enumerate(labels):
        at = text == label
        xs, ys = x[at], y[at]
        assert np.all(np.diff(xs) > 0) and ys.size <= 2 * columns + 2
        col, kept = _columns(theta, columns, 0.0, theta[-1]), _columns(xs, columns, 0.0, theta[-1])
        full = runs[k].astype(np.float32)
        for c in np.unique(col):
            assert ys[kept == c].min() == full[col == c].min()
            assert ys[kept == c].max() == full[col == c].max()
    every = fs.to_dict(View(width=None, keys=("cogging_runs",)))["figures"][0]["figure"]["data"]
    assert [t["name"] for t in every[:-1]] == labels
    for k, tr in enumerate(every[:-1]):
        assert_array_equal(values(tr["y"]), runs[k].astype(np.float32))


def test_a_bundle_says_so_when_short_and_stays_one_trace_when_zoomed_between_two_samples():
    """A bundle of lines too short to be cut is still sent as one trace at a width, and its
    chart says so (``bundled``: the page's CSV then asks for every point, a column per
    set-point); zoomed to a range that leaves each set-point two or three points, the
    chart keeps its two traces (the page replaces a zoomed chart's data whole)."""
    runs = np.random.default_rng(1).normal(0, 0.1, (30, 64))
    fs = cogging_runs_figures(runs, estimate=runs.mean(axis=0))
    short = fs.to_dict(View(width=448, keys=("cogging_runs",)))["figures"][0]
    assert short["bundled"] is True and "decimated" not in short
    assert [t["name"] for t in short["figure"]["data"]][0] == "set-points"
    full = fs.to_dict(View(width=None, keys=("cogging_runs",)))["figures"][0]
    assert "bundled" not in full and len(full["figure"]["data"]) == 31
    step = 360.0 / 64
    zoomed = fs.to_dict(View(width=448, keys=("cogging_runs",), x_range=(10.1 * step, 10.9 * step)))
    data = zoomed["figures"][0]["figure"]["data"]
    assert len(data) == 2 and values(data[0]["y"]).size == 30 * 2 + 29  # a gap between two
