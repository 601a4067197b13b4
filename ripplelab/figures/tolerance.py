"""Tolerance page: distributions over rigs drawn within the part tolerances (§7.4.1).

``tolerance_figures(summary, arrays)`` takes what a ``tolerance`` job stores:
``ToleranceStudy.to_dict()`` and the arrays ``uncalibrated_pct``, ``calibrated_pct`` (n,
n_cfg) %, ``epsilon``, ``beta_common_A``, ``beta_differential_A`` (n,).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import plotly.graph_objects as go

from ._common import FigureSet, axis_title, count_axis, figure, histogram_bins, lean
from .campaign import BAND_COLOURS, BAND_LABELS, campaign_array
from .stored import StoredJob

HISTOGRAMS = (
    # stored array, what it is, unit, thesis reference
    ("epsilon", "system gain epsilon", "dimensionless", "§7.5.1, fig. 7.18"),
    ("beta_common_A", "common current offset", "A", "§7.4.1"),
    ("beta_differential_A", "differential current offset", "A", "§7.4.1"),
)
PERCENTILE_ROWS = (
    ("epsilon", "system gain epsilon"),
    # the summary's percentiles are of the magnitude (sim.campaign.tolerance.summary);
    # the histogram beside them shows the signed values
    ("beta_common_A", "|common current offset| (A)"),
    ("beta_differential_A", "differential current offset (A)"),
)


def _bins(v: np.ndarray) -> tuple[dict[str, Any], int]:
    """Explicit histogram bins over the values' range, about 2 sqrt(n) of them (plotly's
    automatic bins put a handful of draws into one or two bins spanning far more), as the
    trace's ``xbins`` entry (none for values without spread), and their largest count."""
    v = np.asarray(v, dtype=float)
    n = int(np.count_nonzero(np.isfinite(v)))
    bins, largest = histogram_bins(v, max(4, int(np.ceil(2.0 * np.sqrt(max(n, 1))))))
    return ({"xbins": bins} if bins else {}), largest


def _box(c: str, k: int, stage: str, data: np.ndarray, colour: str) -> dict[str, Any]:
    """One configuration's draws at one stage, as a box with every point."""
    return {
        "type": "box",
        "x": [c] * data.shape[0],
        "y": lean(data[:, k]),
        "name": f"{stage}",
        "legendgroup": stage,
        "showlegend": k == 0,
        "marker": {"color": colour},
        "boxpoints": "all",
        "jitter": 0.4,
        "offsetgroup": stage,
        "hovertemplate": f"<b>{c} {stage}</b><br>pulsating torque: %{{y:.3f}} % of "
        "T_max<extra></extra>",
    }


def _thesis_bands() -> dict[str, tuple[float, float]]:
    """The thesis's bands of fig. 7.23 (``sim.campaign.setup.THESIS``)."""
    thesis = {
        "sin_pct": (8.0, 9.0),
        "uncalibrated_prcw_pct": (3.0, 4.0),
        "calibrated_prcw_pct": (0.7, 1.3),
    }
    try:
        from ripplelab.sim.campaign.setup import THESIS

        thesis = {k: tuple(THESIS[k]) for k in thesis}
    except (ImportError, KeyError):  # pragma: no cover
        pass
    return thesis


def _ripple_figure(cfgs: list[str], unc: np.ndarray, cal: np.ndarray) -> go.Figure:
    """The ripple per configuration over the draws, both stages, the thesis's bands."""
    n = unc.shape[0]
    traces = []
    for k, c in enumerate(cfgs):
        for stage, data, colour in (
            ("uncalibrated", unc, "#d62728"),
            ("calibrated", cal, "#2ca02c"),
        ):
            traces.append(_box(c, k, stage, data, colour))
    fig = figure(
        traces,
        title=f"Pulsating torque over {n} rigs drawn within the part tolerances, with the "
        "thesis's bands (§7.4.1, fig. 7.23)",
        x=axis_title("configuration", "* = star constraint"),
        y=axis_title("mean RMS pulsating torque over the grid", "% of T_max = 5 Nm"),
        boxmode="group",
        height=460,
    )
    for key, (lo, hi) in _thesis_bands().items():
        fig.add_hrect(
            y0=lo,
            y1=hi,
            fillcolor=BAND_COLOURS[key],
            line_width=0,
            layer="below",
            annotation_text=BAND_LABELS[key],
            annotation_position="top left",
            annotation_font_size=10,
        )
    return fig


def _histogram(v: np.ndarray, what: str, unit: str, ref: str, n: int) -> go.Figure:
    """The distribution of one drawn quantity over the rigs."""
    bins, largest = _bins(v)
    return figure(
        [
            {
                "type": "histogram",
                "x": lean(v),
                **bins,
                "name": what,
                "marker": {"color": "#1f77b4"},
                "hovertemplate": f"{what}: %{{x}} {unit}<br>rigs: %{{y}}<extra></extra>",
            }
        ],
        title=f"Distribution of the {what} over {n} drawn rigs ({ref})",
        x=axis_title(what, unit),
        y=axis_title("rigs", "count"),
        yaxis=count_axis(axis_title("rigs", "count"), largest),
        bargap=0.05,
        height=340,
    )


def _percentile_rows(s: Mapping[str, Any]) -> list[list[Any]]:
    rows = []
    for stage in ("uncalibrated_pct", "calibrated_pct"):
        for c, p in (s.get(stage) or {}).items():
            rows.append([f"{stage[:-4]} {c} (%)", p.get("p10"), p.get("p50"), p.get("p90")])
    for k, label in PERCENTILE_ROWS:
        p = s.get(k) or {}
        if p:
            rows.append([label, p.get("p10"), p.get("p50"), p.get("p90")])
    return rows


def _shares(summary: Mapping[str, Any], arrays: Mapping[str, Any]) -> dict[str, Any]:
    """The summary's shares inside the thesis's bands, and the share below the calibrated
    band (below it is better than the thesis, not a miss: say how many)."""
    shares = dict((summary.get("summary") or {}).get("share_in_thesis_band") or {})
    if "calibrated_prcw_in_band" in shares and "calibrated_pct" in arrays:
        from ripplelab.sim.campaign.setup import THESIS

        prcw = [k for k, c in enumerate(summary.get("configurations") or []) if c != "SIN"]
        cal = np.asarray(arrays["calibrated_pct"], dtype=float)
        if prcw and cal.ndim == 2 and cal.shape[1] > max(prcw):
            v = cal[:, prcw].mean(axis=1)
            shares["calibrated_prcw_below_band"] = float(
                np.mean(v < THESIS["calibrated_prcw_pct"][0])
            )
    return shares


def tolerance_figures(summary: Mapping[str, Any], arrays: Mapping[str, Any]) -> FigureSet:
    """Distributions over the drawn rigs: the ripple per configuration uncalibrated and
    calibrated with the thesis's bands (fig. 7.23's bands, §7.4.1), epsilon (§7.5.1) and
    the current offsets."""
    cfgs = [str(c) for c in summary.get("configurations") or []]
    unc, cal = campaign_array(arrays, "uncalibrated_pct"), campaign_array(arrays, "calibrated_pct")
    if unc.ndim != 2 or unc.shape != cal.shape or unc.shape[1] != len(cfgs):
        raise ValueError(
            f"uncalibrated_pct and calibrated_pct must be (draws, {len(cfgs)}), got "
            f"{unc.shape} and {cal.shape}"
        )
    fs = FigureSet()
    n = unc.shape[0]
    fs.add("tolerance_ripple", "§7.4.1, fig. 7.23", _ripple_figure(cfgs, unc, cal))
    for name, what, unit, ref in HISTOGRAMS:
        if name in arrays:
            v = campaign_array(arrays, name)
            fs.add(f"tolerance_{name}", ref, _histogram(v, what, unit, ref, n))
    fs.table(
        "tolerance_percentiles",
        f"Percentiles over {n} rigs",
        "§7.4.1",
        ["quantity", "p10", "p50", "p90"],
        _percentile_rows(summary.get("summary") or {}),
    )
    fs.table(
        "tolerance_shares",
        "Share of the drawn rigs inside the thesis's bands",
        "fig. 7.23, §7.6.1",
        ["band", "share of rigs (%)"],
        [
            [_share_label(k), None if v is None else 100.0 * v]
            for k, v in _shares(summary, arrays).items()
        ],
    )
    return fs


def _share_label(key: str) -> str:
    """A tolerance study's share (``share_in_thesis_band`` key) in words, with its band."""
    from ripplelab.sim.campaign.setup import THESIS

    def band(name: str) -> str:
        lo, hi = THESIS[name]
        return f"{lo:g}–{hi:g} %"

    lo_unc = THESIS["uncalibrated_prcw_pct"][0]
    words = {
        "sin_in_band": f"uncalibrated SIN inside {band('sin_pct')}",
        "uncalibrated_prcw_in_band": (
            f"uncalibrated PRCW mean inside {band('uncalibrated_prcw_pct')}"
        ),
        "uncalibrated_prcw_at_least_low_edge": f"uncalibrated PRCW mean at or above {lo_unc:g} %",
        "calibrated_prcw_in_band": f"calibrated PRCW mean inside {band('calibrated_prcw_pct')}",
        "calibrated_prcw_below_band": (
            f"calibrated PRCW mean below {THESIS['calibrated_prcw_pct'][0]:g} % "
            "(better than the band)"
        ),
    }
    return words.get(key, key)


def job_figures(job: StoredJob) -> FigureSet:
    """A ``tolerance`` job's figures from its summary and every array it stores."""
    return tolerance_figures(job.summary(), job.all_arrays())
