"""Campaign page: the chapter 7 comparison on the rig (§7.4–7.6).

``campaign_figures(summary, arrays)`` takes what a ``campaign`` job stores:
``summary.json`` (``sim.campaign.CampaignResult.to_dict()``) and the arrays of
``CampaignResult.arrays()`` — ``speeds_hz``, ``torques``, ``ripple_pct`` (2, n_cfg, n_f,
n_t) % of T_max, ``rms_current`` (2, n_cfg, n_f, n_t) A, ``orders``, ``harmonics`` (2,
n_cfg, 21) Nm, ``cogging_runs`` (n_ops, n_enc) Nm, ... Stage 0 is uncalibrated, 1
PTD-calibrated. The current use is :mod:`.campaign_currents`'s, the cogging per set-point
:mod:`.cogging`'s; the tolerance study (rigs drawn around the campaign) :mod:`.tolerance`'s.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from typing import Any

import numpy as np
import plotly.graph_objects as go

from ._common import FigureSet, axis_title, bars, cell, figure, lean
from .calibration_arrays import CALIBRATION_ARRAYS
from .campaign_currents import current_increase_figures, currents_figures
from .cogging import cogging_runs_figures
from .stored import StoredJob

STAGES = ("uncalibrated", "calibrated")
SURFACE_FIGURES = {
    # (stage, configuration) -> the thesis's mesh of it (fig. 7.24, 7.25, appendix C.2)
    ("uncalibrated", "SIN"): "fig. 7.24",
    ("uncalibrated", "FDM"): "fig. C.2",
    ("uncalibrated", "FDM*"): "fig. C.3",
    ("uncalibrated", "TDM"): "fig. C.4",
    ("uncalibrated", "TDM*"): "fig. C.5",
    ("calibrated", "SIN"): "fig. C.6",
    ("calibrated", "FDM"): "fig. C.7",
    ("calibrated", "FDM*"): "fig. C.8",
    ("calibrated", "TDM"): "fig. 7.25",
    ("calibrated", "TDM*"): "fig. C.9",
}
HARMONIC_FIGURES = {"FDM": "fig. C.10", "TDM": "fig. C.11"}
BAND_COLOURS = {
    "sin_pct": "rgba(127,127,127,0.18)",
    "uncalibrated_prcw_pct": "rgba(214,39,40,0.15)",
    "calibrated_prcw_pct": "rgba(44,160,44,0.18)",
}
BAND_LABELS = {
    "sin_pct": "thesis SIN 8–9 %",
    "uncalibrated_prcw_pct": "thesis uncalibrated PRCW 3–4 %",
    "calibrated_prcw_pct": "thesis calibrated PRCW ≈1 %",
}
NEEDED = ("speeds_hz", "torques", "ripple_pct")
REPLAY_PREFIX = "replay_"
"""A campaign's runs kept for the 3D replay (``server.jobs.kinds.campaign``): not figures."""

BAND_ROWS = {
    "sin_pct": "uncalibrated SIN, mean pulsating torque (%)",
    "uncalibrated_prcw_pct": "uncalibrated PRCW methods, mean (%)",
    "calibrated_prcw_pct": "calibrated PRCW methods, mean (%)",
    "tdm_lowest_or_tied": "calibrated TDM lowest or tied (within 0.02 %)",
    "controller_error_pct": "current-controller error, calibrated TDM (%, fig. 8.1)",
    "epsilon": "system gain epsilon (§7.5.1)",
}
"""Rows of the campaign's comparison with the thesis (``CampaignResult.bands`` keys)."""

TABLE_7_1_ROWS = {
    "induced_alpha": "induced alpha",
    "calculated_alpha": "calculated alpha",
    "alpha_error_pct": "alpha error (%)",
    "alpha_ripple_pct": "ripple from the alpha error (%)",
    "induced_beta": "induced beta (A)",
    "calculated_beta": "calculated beta (A)",
    "beta_error_pct": "beta error (%)",
    "beta_ripple_pct": "ripple from the beta error (%)",
}
"""Rows of Table 7.1 (``induced_error_check`` keys)."""


FIG_7_23_STAGES = (
    # stage, colour, marker, x shift off the configuration's tick
    ("uncalibrated", "#d62728", "circle-open", -0.12),
    ("calibrated", "#2ca02c", "x", 0.12),
)
SCENE = {
    # across the page's width (wide): near enough to fill it, far enough that no axis
    # title is clipped; z flattened so its title clears the torque axis's labels
    "camera": {"eye": {"x": 1.45, "y": -1.6, "z": 0.85}},
    "domain": {"x": [0.0, 0.9], "y": [0.0, 1.0]},
    "aspectmode": "manual",
    "aspectratio": {"x": 1.0, "y": 1.0, "z": 0.7},
    "xaxis": {"title": {"text": axis_title("torque set-point", "Nm")}},
    "yaxis": {"title": {"text": axis_title("speed", "Hz")}},
    "zaxis": {"title": {"text": axis_title("RMS pulsating torque", "% of T_max")}},
}
"""The 3D scene of a speed × torque mesh (figs 7.24, 7.25, C.2–C.9)."""


def _thesis_text(v: Any) -> Any:
    """A thesis band ``[lo, hi]`` as ``"lo–hi"``; anything else as it is."""
    if isinstance(v, list | tuple) and len(v) == 2 and all(isinstance(x, int | float) for x in v):
        return f"{v[0]:g}–{v[1]:g}"
    return v


def campaign_array(arrays: Mapping[str, Any], name: str) -> np.ndarray:
    """A stored array as floats; ValueError naming it if it is missing."""
    if name not in arrays:
        raise ValueError(f"the campaign's array {name!r} is missing")
    return np.asarray(arrays[name], dtype=float)


def _stage_trace(
    stats: Mapping[str, Any], cfgs: list[str], stage: str, colour: str, symbol: str, shift: float
) -> dict[str, Any]:
    """Fig. 7.23's markers of one stage: mean ± std over the set-points per configuration,
    the range in the hover."""
    st = stats.get(stage) or {}
    mean = [st.get(c, {}).get("mean") for c in cfgs]
    std = [st.get(c, {}).get("std") for c in cfgs]
    lo = [st.get(c, {}).get("min") for c in cfgs]
    hi = [st.get(c, {}).get("max") for c in cfgs]
    return {
        "type": "scatter",
        "x": lean(np.arange(len(cfgs)) + shift),
        "y": lean(np.array(mean, dtype=float)),
        "mode": "markers",
        "name": f"{stage} (mean ± std over the set-points)",
        "marker": {"color": colour, "symbol": symbol, "size": 11, "line": {"width": 2}},
        "error_y": {"type": "data", "array": lean(np.array(std, dtype=float))},
        "customdata": [[cell(a), cell(b)] for a, b in zip(lo, hi, strict=True)],
        "text": cfgs,
        "hovertemplate": f"<b>%{{text}} {stage}</b><br>mean: %{{y:.3f}} % of T_max"
        "<br>std: %{error_y.array:.3f} %<br>min: %{customdata[0]:.3f} %"
        "<br>max: %{customdata[1]:.3f} %<extra></extra>",
    }


def _band_span(key: str, cfgs: list[str]) -> tuple[float, float] | None:
    """Where a thesis band is drawn along the configurations: SIN's over SIN, the PRCW
    methods' over theirs (None when the campaign has none of them)."""
    if key == "sin_pct":
        if "SIN" not in cfgs:
            return None
        k = cfgs.index("SIN")
        return k - 0.4, k + 0.4
    prcw = [i for i, c in enumerate(cfgs) if c != "SIN"]
    if not prcw:
        return None
    return min(prcw) - 0.4, max(prcw) + 0.4


def _draw_bands(fig: go.Figure, thesis: Mapping[str, Any], cfgs: list[str]) -> None:
    """The thesis's bands of fig. 7.23 behind the markers, each labelled."""
    for key in ("sin_pct", "uncalibrated_prcw_pct", "calibrated_prcw_pct"):
        band = thesis.get(key)
        if not isinstance(band, list | tuple) or len(band) != 2:
            continue
        span = _band_span(key, cfgs)
        if span is None:
            continue
        x0, x1 = span
        fig.add_shape(
            type="rect",
            x0=x0,
            x1=x1,
            y0=band[0],
            y1=band[1],
            xref="x",
            yref="y",
            fillcolor=BAND_COLOURS[key],
            line={"width": 0},
            layer="below",
        )
        fig.add_annotation(
            x=x1,
            y=band[1],
            xref="x",
            yref="y",
            text=BAND_LABELS[key],
            showarrow=False,
            xanchor="right",
            yanchor="bottom",
            font={"size": 10},
        )


def _summary_figure(summary: Mapping[str, Any], cfgs: list[str]) -> go.Figure:
    """Fig. 7.23: mean and spread over the set-points per configuration, both stages,
    the thesis's bands drawn behind."""
    stats = summary.get("stats") or {}
    fig = figure(
        [_stage_trace(stats, cfgs, *stage) for stage in FIG_7_23_STAGES],
        title="Pulsating torque of the PRCW configurations, uncalibrated and PTD-calibrated, "
        "with the thesis's bands (fig. 7.23)",
        x=axis_title("configuration", "* = star constraint"),
        y=axis_title("RMS pulsating torque", "% of T_max = 5 Nm"),
        xaxis={"tickmode": "array", "tickvals": list(range(len(cfgs))), "ticktext": cfgs},
        height=460,
    )
    _draw_bands(fig, summary.get("thesis") or {}, cfgs)
    fig.update_xaxes(range=[-0.6, len(cfgs) - 0.4])
    return fig


def _summary_tables(fs: FigureSet, summary: Mapping[str, Any]) -> None:
    """Fig. 7.23's numbers per configuration, and the campaign against the thesis."""
    rows = []
    for r in summary.get("table") or []:
        rows.append(
            [r.get("configuration")]
            + [r.get(f"{s}_{q}") for s in STAGES for q in ("mean_pct", "std_pct", "true_mean_pct")]
        )
    fs.table(
        "summary",
        "Pulsating torque per configuration, % RMS of T_max (fig. 7.23)",
        "fig. 7.23",
        ["configuration"]
        + [f"{s} {q}" for s in STAGES for q in ("mean (%)", "std (%)", "true torque mean (%)")],
        rows,
    )
    band_rows = []
    for k, b in (summary.get("bands") or {}).items():
        if not isinstance(b, dict):
            continue
        where = b.get("side")
        if where is None and b.get("lowest") is not None:
            where = f"lowest: {b['lowest']}"
        band_rows.append(
            [BAND_ROWS.get(k, k), b.get("value"), _thesis_text(b.get("thesis")), where]
        )
    fs.table(
        "bands",
        "The campaign against the thesis (fig. 7.23, §7.6.1, §7.5.1, fig. 8.1)",
        "fig. 7.23, §7.6.1",
        ["quantity", "ripplelab", "thesis", "where"],
        band_rows,
    )


SURFACE_HEIGHT = 520


def _surface_title(c: str, stage: str, ref: str) -> str:
    return f"RMS pulsating torque over the operating range: {c}, {stage} ({ref})"


def _harmonics_title(c: str, ref: str) -> str:
    return f"Measured torque harmonics, {c}, mean over the set-points ({ref})"


def _hover(c: str, stage: str) -> str:
    return (
        f"<b>{c} {stage}</b><br>torque set-point: %{{x:.3g}} Nm"
        "<br>speed: %{y:.3g} Hz<br>pulsating torque: %{z:.3f} % of T_max<extra></extra>"
    )


def _map_figure(
    z: np.ndarray, c: str, stage: str, ref: str, speeds: np.ndarray, torques: np.ndarray
) -> go.Figure:
    """One configuration's pulsating torque over the speed × torque grid at one stage, as
    a map: a cell a set-point, coloured and labelled by its value (the 3D surface of the
    same grid is :func:`_surface_figure`)."""
    cells = {
        "type": "heatmap",
        "x": lean(torques),
        "y": lean(speeds),
        "z": lean(z),
        "name": f"{c} {stage}",
        "colorscale": "Viridis",
        "colorbar": {"title": {"text": "% of T_max"}, "thickness": 12, "len": 0.9},
        "texttemplate": "%{z:.2f}",
        "hovertemplate": _hover(c, stage),
    }
    tick = {"tickmode": "array", "showgrid": False}
    return figure(
        [cells],
        title=_surface_title(c, stage, ref),
        x=axis_title("torque set-point", "Nm"),
        y=axis_title("speed", "Hz"),
        height=SURFACE_HEIGHT,
        xaxis={**tick, "tickvals": [float(f"{t:.6g}") for t in torques]},
        yaxis={**tick, "tickvals": [float(f"{f:.6g}") for f in speeds]},
    )


def _surface_figure(
    z: np.ndarray, c: str, stage: str, ref: str, speeds: np.ndarray, torques: np.ndarray
) -> go.Figure:
    """One configuration's pulsating torque over the speed × torque grid at one stage, as
    the thesis draws it: a 3D surface (WebGL)."""
    surface = {
        "type": "surface",
        "x": lean(torques),
        "y": lean(speeds),
        "z": lean(z),
        "name": f"{c} {stage}",
        "colorscale": "Viridis",
        "colorbar": {"title": {"text": "% of T_max"}, "thickness": 12, "len": 0.75},
        "hovertemplate": _hover(c, stage),
    }
    return figure(
        [surface],
        title=_surface_title(c, stage, ref) + ", in 3D",
        x=axis_title("torque set-point", "Nm"),
        y=axis_title("speed", "Hz"),
        height=SURFACE_HEIGHT,
        margin={"l": 10, "r": 10, "t": 60, "b": 10},
        scene=SCENE,
    )


def _harmonics_figure(orders: np.ndarray, harm: np.ndarray, k: int, c: str, ref: str) -> go.Figure:
    """One configuration's measured torque harmonics, both stages (figs C.10, C.11)."""
    return figure(
        [
            bars(
                orders[1:],
                harm[s, k, 1:],
                stage,
                x_label="harmonic",
                x_unit="electrical order",
                y_label="amplitude",
                y_unit="Nm",
                marker_color=col,
            )
            for s, (stage, col) in enumerate(zip(STAGES, ("#d62728", "#2ca02c"), strict=True))
        ],
        title=_harmonics_title(c, ref),
        x=axis_title("harmonic", "electrical order"),
        y=axis_title("peak amplitude", "Nm"),
        barmode="group",
    )


def _table_7_1(fs: FigureSet, summary: Mapping[str, Any]) -> None:
    """Table 7.1: the induced current errors and those the calibration found, with the
    thesis's rows beside (only where the campaign induced errors)."""
    induced = summary.get("induced")
    t71 = (summary.get("thesis") or {}).get("table_7_1") or {}
    if not isinstance(induced, dict):
        return
    rows = []
    for key, label in TABLE_7_1_ROWS.items():
        if key in induced:
            rows.append(["ripplelab", label, *list(induced[key])])
        if key in t71:
            rows.append(["thesis", label, *list(t71[key])])
    if rows:
        fs.table(
            "table_7_1",
            "Induced and calculated current errors, error %, resulting ripple % (Table 7.1)",
            "Table 7.1",
            ["source", "quantity", "phase a", "phase b", "phase c"],
            rows,
        )


def _grid(
    summary: Mapping[str, Any], arrays: Mapping[str, Any]
) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
    """The configurations, speeds, torques and ripple (checked against each other)."""
    cfgs = [str(c) for c in summary.get("configurations") or []]
    speeds, torques, ripple = (campaign_array(arrays, k) for k in NEEDED)
    if ripple.shape != (2, len(cfgs), speeds.size, torques.size):
        raise ValueError(
            f"ripple_pct has shape {ripple.shape}, expected (2, {len(cfgs)}, {speeds.size}, "
            f"{torques.size}) for the summary's configurations"
        )
    return cfgs, speeds, torques, ripple


def _cogging(arrays: Mapping[str, Any], speeds: np.ndarray, torques: np.ndarray) -> FigureSet:
    """The cogging per set-point (figs 7.21, 7.22) where the campaign stores it."""
    if "cogging_runs" not in arrays:
        return FigureSet()
    estimate = None
    if "cogging_calibrated" in arrays:
        estimate = campaign_array(arrays, "cogging_calibrated")
    return cogging_runs_figures(
        campaign_array(arrays, "cogging_runs"),
        labels=[f"{t:g} Nm, {f:g} Hz" for f in speeds for t in torques],
        estimate=estimate,
    )


def campaign_figures(summary: Mapping[str, Any], arrays: Mapping[str, Any]) -> FigureSet:
    """Fig. 7.23 with the thesis's bands, the speed × torque maps with their 3D meshes
    (figs 7.24, 7.25, C.2–C.9), the torque harmonics (figs C.10, C.11), the current use
    (fig. 7.27, Table 7.2), the cogging estimate per set-point (figs 7.21, 7.22) and Table
    7.1."""
    cfgs, speeds, torques, ripple = _grid(summary, arrays)
    fs = FigureSet()
    fs.add("summary", "fig. 7.23", _summary_figure(summary, cfgs))
    _summary_tables(fs, summary)
    # the charts of a chooser, of which a page shows one at a time, are built when asked for
    for s, stage in enumerate(STAGES):
        for k, c in enumerate(cfgs):
            ref = SURFACE_FIGURES.get((stage, c), "appendix C.2")
            z, key, title = ripple[s, k], f"{stage}_{c}", _surface_title(c, stage, ref)
            # a map drawn at once, its 3D surface in the same card when asked for (WebGL:
            # seconds to draw in a software renderer); both across the page (a 3D scene
            # needs the room)
            fs.add_lazy(
                f"surface_{key}",
                ref,
                functools.partial(_map_figure, z, c, stage, ref, speeds, torques),
                title=title,
                height=SURFACE_HEIGHT,
                wide=True,
                alt=(f"surface3d_{key}", "3D view"),
            )
            fs.add_lazy(
                f"surface3d_{key}",
                ref,
                functools.partial(_surface_figure, z, c, stage, ref, speeds, torques),
                title=title + ", in 3D",
                height=SURFACE_HEIGHT,
                wide=True,
            )
    if "harmonics" in arrays and "orders" in arrays:
        orders, harm = np.asarray(arrays["orders"]), campaign_array(arrays, "harmonics")
        for k, c in enumerate(cfgs):
            ref = HARMONIC_FIGURES.get(c, "appendix C.3")
            build = functools.partial(_harmonics_figure, orders, harm, k, c, ref)
            fs.add_lazy(f"harmonics_{c}", ref, build, title=_harmonics_title(c, ref), height=420)
    if "currents_phase_a" in arrays:
        fs.extend(currents_figures(campaign_array(arrays, "currents_phase_a"), cfgs, torques))
    fs.extend(current_increase_figures(summary, cfgs, torques))
    fs.extend(_cogging(arrays, speeds, torques))
    _table_7_1(fs, summary)
    return fs


def job_figures(job: StoredJob) -> FigureSet:
    """A ``campaign`` job's figures: its summary and arrays, without the runs kept for the
    3D replay and the calibration's arrays (drawn on the Calibration page)."""
    return campaign_figures(
        job.summary(), job.all_arrays(skip=(REPLAY_PREFIX, *CALIBRATION_ARRAYS))
    )


def compare_item(job: StoredJob) -> dict[str, Any]:
    """A campaign in the Compare view (:mod:`.compare`'s item): fig. 7.23's means, the
    cogging estimate where stored, alpha, beta and epsilon."""
    item: dict[str, Any] = {
        "label": f"job {job.id} (campaign)",
        "kind": "campaign",
        "metrics": job.metrics(),
    }
    cogging = job.arrays(("tau_cog",))
    summary = job.summary()
    if "tau_cog" in cogging:
        item["cogging"] = cogging["tau_cog"]
    if summary:
        item["means"] = {
            "configurations": list(summary.get("configurations") or []),
            "stats": summary.get("stats") or {},
        }
    item["alpha"] = summary.get("alpha")
    item["beta"] = summary.get("beta")
    item["epsilon"] = summary.get("epsilon")
    return item
