"""The cogging estimate of each set-point (figs 7.21, 7.22): what a campaign and a
calibration both draw from their ``cogging_runs`` (n_runs, n_enc) Nm (§5.2.2)."""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go

from ._common import FigureSet, axis_title, figure, line

_ANGLE = {"x_label": "mechanical angle", "x_unit": "deg"}


def _runs_figure(theta, runs, labels, estimate) -> go.Figure:
    """Fig. 7.21: every set-point's cogging, the calibration's estimate dashed."""
    traces = [
        line(theta, runs[k], labels[k], **_ANGLE, y_label="cogging", y_unit="Nm")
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
        title="Cogging torque determined at each set-point (fig. 7.21)",
        x=axis_title("mechanical angle", "deg"),
        y=axis_title("cogging torque", "Nm"),
    )


def _error_figure(theta, runs, labels) -> go.Figure:
    """Fig. 7.22: each set-point's deviation from their mean, % of the mean's peak."""
    mean = runs.mean(axis=0)
    peak = float(np.max(np.abs(mean))) or 1.0
    return figure(
        [
            line(
                theta,
                100.0 * (runs[k] - mean) / peak,
                labels[k],
                **_ANGLE,
                y_label="error",
                y_unit="% of peak",
            )
            for k in range(runs.shape[0])
        ],
        title="Each set-point's cogging against their mean, % of the mean's peak "
        f"({peak:.3g} Nm) (fig. 7.22)",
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
    fs.add("cogging_runs", "fig. 7.21", _runs_figure(theta, runs, labels, estimate))
    fs.add("cogging_error", "fig. 7.22", _error_figure(theta, runs, labels))
    return fs
