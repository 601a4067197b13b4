"""The cogging estimate of each set-point (figs 7.21, 7.22): what a campaign and a
calibration both draw from their ``cogging_runs`` (n_runs, n_enc) Nm (§5.2.2)."""

from __future__ import annotations

import functools

import numpy as np
import plotly.graph_objects as go

from ._common import FigureSet, axis_title, figure, line

_ANGLE = {"x_label": "mechanical angle", "x_unit": "deg"}
RUNS_TITLE = "Cogging torque determined at each set-point (fig. 7.21)"


SET_POINTS = "#1f77b4"
"""The colour of every set-point's line: one style for the thirty (their band is the
figure; each is named in its hover), the estimate black and dashed over them."""
_RUN = {
    "showlegend": False,
    "legendgroup": "set-points",
    "bundle": "set-points",
    "colour": SET_POINTS,
}
"""A set-point's line: named in its hover, not in the legend (thirty entries would fill
the card's width with rows no one reads against thirty lines), drawn with the others in
one trace (a bundle: ``ripplelab.figures.resolution``)."""


def _runs_figure(theta, runs, labels, estimate) -> go.Figure:
    """Fig. 7.21: every set-point's cogging, the calibration's estimate dashed."""
    traces = [
        line(theta, runs[k], labels[k], **_ANGLE, y_label="cogging", y_unit="Nm", **_RUN)
        for k in range(runs.shape[0])
    ]
    if estimate is not None:
        traces.append(
            line(
                theta,
                estimate,
                "cogging estimate (calibration)",
                **_ANGLE,
                y_label="cogging",
                y_unit="Nm",
                colour="#000",
                dash="dash",
            )
        )
    return figure(
        traces,
        title=RUNS_TITLE,
        x=axis_title("mechanical angle", "deg"),
        y=axis_title("cogging torque", "Nm"),
        showlegend=estimate is not None,  # the estimate's entry alone
    )


def _peak(runs: np.ndarray) -> float:
    """The peak of the set-points' mean cogging (Nm; 1 when it is flat)."""
    return float(np.max(np.abs(runs.mean(axis=0)))) or 1.0


def _error_title(peak: float) -> str:
    return (
        "Each set-point's cogging against their mean, % of the mean's peak "
        f"({peak:.3g} Nm) (fig. 7.22)"
    )


def _error_figure(theta, runs, labels) -> go.Figure:
    """Fig. 7.22: each set-point's deviation from their mean, % of the mean's peak."""
    mean = runs.mean(axis=0)
    peak = _peak(runs)
    return figure(
        [
            line(
                theta,
                100.0 * (runs[k] - mean) / peak,
                labels[k],
                **_ANGLE,
                y_label="error",
                y_unit="% of peak",
                **_RUN,
            )
            for k in range(runs.shape[0])
        ],
        title=_error_title(peak),
        x=axis_title("mechanical angle", "deg"),
        y=axis_title("deviation from the mean cogging", "% of its peak"),
    )


def cogging_runs_figures(
    runs: np.ndarray, *, labels: list[str] | None = None, estimate: np.ndarray | None = None
) -> FigureSet:
    """The cogging estimate of each set-point (fig. 7.21) and each one's deviation from
    their mean in % of the mean's peak (fig. 7.22, the measure of
    ``Decoupling.cogging_spread_pct``)."""
    runs = np.atleast_2d(np.asarray(runs, dtype=float))
    n_runs, n = runs.shape
    labels = (
        labels
        if labels and len(labels) == n_runs
        else [f"set-point {k + 1}" for k in range(n_runs)]
    )
    theta = np.arange(n) * (360.0 / n)
    fs = FigureSet()
    # built when asked for (a page asks for one chart at a time): 30 set-points of 4096
    # states are most of a calibration's figures
    fs.add_lazy(
        "cogging_runs",
        "fig. 7.21",
        functools.partial(_runs_figure, theta, runs, labels, estimate),
        title=RUNS_TITLE,
        height=420,
    )
    fs.add_lazy(
        "cogging_error",
        "fig. 7.22",
        functools.partial(_error_figure, theta, runs, labels),
        title=_error_title(_peak(runs)),
        height=420,
    )
    return fs
