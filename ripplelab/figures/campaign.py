"""Campaign page: the chapter 7 comparison on the rig (§7.4–7.6) and the tolerance study.

``campaign_figures(summary, arrays)`` takes what a ``campaign`` job stores:
``summary.json`` (``sim.campaign.CampaignResult.to_dict()``) and the arrays of
``CampaignResult.arrays()`` — ``speeds_hz``, ``torques``, ``ripple_pct`` (2, n_cfg, n_f,
n_t) % of T_max, ``rms_current`` (2, n_cfg, n_f, n_t) A, ``orders``, ``harmonics`` (2,
n_cfg, 21) Nm, ``cogging_runs`` (n_ops, n_enc) Nm, ... Stage 0 is uncalibrated, 1
PTD-calibrated.

``tolerance_figures(summary, arrays)`` takes what a ``tolerance`` job stores:
``ToleranceStudy.to_dict()`` and the arrays ``uncalibrated_pct``, ``calibrated_pct`` (n,
n_cfg) %, ``epsilon``, ``beta_common_A``, ``beta_differential_A`` (n,).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ._common import (
    METHOD_COLOURS,
    FigureSet,
    axis_title,
    bars,
    cell,
    count_axis,
    figure,
    histogram_bins,
    lean,
    line,
)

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


def _thesis_text(v: Any) -> Any:
    """A thesis band ``[lo, hi]`` as ``"lo–hi"``; anything else as it is."""
    if isinstance(v, list | tuple) and len(v) == 2 and all(isinstance(x, int | float) for x in v):
        return f"{v[0]:g}–{v[1]:g}"
    return v


def _arr(arrays: Mapping[str, Any], name: str) -> np.ndarray:
    if name not in arrays:
        raise ValueError(f"the campaign's array {name!r} is missing")
    return np.asarray(arrays[name], dtype=float)


def _summary_figure(summary: Mapping[str, Any], cfgs: list[str]) -> Any:
    """Fig. 7.23: mean and spread over the set-points per configuration, both stages,
    the thesis's bands drawn behind."""
    stats = summary.get("stats") or {}
    thesis = summary.get("thesis") or {}
    traces = []
    for stage, colour, symbol, shift in (
        ("uncalibrated", "#d62728", "circle-open", -0.12),
        ("calibrated", "#2ca02c", "x", 0.12),
    ):
        st = stats.get(stage) or {}
        mean = [st.get(c, {}).get("mean") for c in cfgs]
        std = [st.get(c, {}).get("std") for c in cfgs]
        lo = [st.get(c, {}).get("min") for c in cfgs]
        hi = [st.get(c, {}).get("max") for c in cfgs]
        x = np.arange(len(cfgs)) + shift
        traces.append(
            {
                "type": "scatter",
                "x": lean(x),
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
        )
    fig = figure(
        traces,
        title="Pulsating torque of the PRCW configurations, uncalibrated and PTD-calibrated, "
        "with the thesis's bands (fig. 7.23)",
        x=axis_title("configuration", "* = star constraint"),
        y=axis_title("RMS pulsating torque", "% of T_max = 5 Nm"),
        xaxis={"tickmode": "array", "tickvals": list(range(len(cfgs))), "ticktext": cfgs},
        height=460,
    )
    n = len(cfgs)
    for key in ("sin_pct", "uncalibrated_prcw_pct", "calibrated_prcw_pct"):
        band = thesis.get(key)
        if not isinstance(band, list | tuple) or len(band) != 2:
            continue
        if key == "sin_pct":
            if "SIN" not in cfgs:
                continue
            k = cfgs.index("SIN")
            x0, x1 = k - 0.4, k + 0.4
        else:
            prcw = [i for i, c in enumerate(cfgs) if c != "SIN"]
            if not prcw:
                continue
            x0, x1 = min(prcw) - 0.4, max(prcw) + 0.4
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
    fig.update_xaxes(range=[-0.6, n - 0.4])
    return fig


def campaign_figures(summary: Mapping[str, Any], arrays: Mapping[str, Any]) -> FigureSet:
    """Fig. 7.23 with the thesis's bands, the speed × torque meshes (figs 7.24, 7.25,
    C.2–C.9), the torque harmonics (figs C.10, C.11), the current use (fig. 7.27, Table
    7.2), the cogging estimate per set-point (figs 7.21, 7.22) and Table 7.1."""
    cfgs = [str(c) for c in summary.get("configurations") or []]
    speeds, torques, ripple = (_arr(arrays, k) for k in NEEDED)
    if ripple.shape != (2, len(cfgs), speeds.size, torques.size):
        raise ValueError(
            f"ripple_pct has shape {ripple.shape}, expected (2, {len(cfgs)}, {speeds.size}, "
            f"{torques.size}) for the summary's configurations"
        )
    fs = FigureSet()
    fs.add("summary", "fig. 7.23", _summary_figure(summary, cfgs))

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
    bands = summary.get("bands") or {}
    band_rows = []
    for k, b in bands.items():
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

    for s, stage in enumerate(STAGES):
        for k, c in enumerate(cfgs):
            ref = SURFACE_FIGURES.get((stage, c), "appendix C.2")
            z = ripple[s, k]
            fig = figure(
                [
                    {
                        "type": "surface",
                        "x": lean(torques),
                        "y": lean(speeds),
                        "z": lean(z),
                        "name": f"{c} {stage}",
                        "colorscale": "Viridis",
                        "colorbar": {
                            "title": {"text": "% of T_max"},
                            "thickness": 12,
                            "len": 0.75,
                        },
                        "hovertemplate": f"<b>{c} {stage}</b><br>torque set-point: %{{x:.3g}} Nm"
                        "<br>speed: %{y:.3g} Hz<br>pulsating torque: %{z:.3f} % of T_max"
                        "<extra></extra>",
                    }
                ],
                title=f"RMS pulsating torque over the operating range: {c}, {stage} ({ref})",
                x=axis_title("torque set-point", "Nm"),
                y=axis_title("speed", "Hz"),
                height=520,
                margin={"l": 10, "r": 10, "t": 60, "b": 10},
                scene={
                    # across the page's width (wide): near enough to fill it, far enough
                    # that no axis title is clipped; z flattened so its title clears
                    # the torque axis's labels
                    "camera": {"eye": {"x": 1.45, "y": -1.6, "z": 0.85}},
                    "domain": {"x": [0.0, 0.9], "y": [0.0, 1.0]},
                    "aspectmode": "manual",
                    "aspectratio": {"x": 1.0, "y": 1.0, "z": 0.7},
                    "xaxis": {"title": {"text": axis_title("torque set-point", "Nm")}},
                    "yaxis": {"title": {"text": axis_title("speed", "Hz")}},
                    "zaxis": {"title": {"text": axis_title("RMS pulsating torque", "% of T_max")}},
                },
            )
            fs.add(f"surface_{stage}_{c}", ref, fig, wide=True)  # a 3D scene needs the room

    if "harmonics" in arrays and "orders" in arrays:
        orders = np.asarray(arrays["orders"])
        harm = _arr(arrays, "harmonics")
        for k, c in enumerate(cfgs):
            ref = HARMONIC_FIGURES.get(c, "appendix C.3")
            fs.add(
                f"harmonics_{c}",
                ref,
                figure(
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
                        for s, (stage, col) in enumerate(
                            zip(STAGES, ("#d62728", "#2ca02c"), strict=True)
                        )
                    ],
                    title=f"Measured torque harmonics, {c}, mean over the set-points ({ref})",
                    x=axis_title("harmonic", "electrical order"),
                    y=axis_title("peak amplitude", "Nm"),
                    barmode="group",
                ),
            )

    if "currents_phase_a" in arrays:
        fs.extend(currents_figures(_arr(arrays, "currents_phase_a"), cfgs, torques))

    inc = summary.get("current_increase_pct") or {}
    if inc:
        thesis_inc = (summary.get("thesis") or {}).get("current_increase_pct") or {}
        traces = []
        for stage, dash in (("uncalibrated", "dash"), ("calibrated", "solid")):
            for c in cfgs:
                if c == "SIN" or c not in (inc.get(stage) or {}):
                    continue
                traces.append(
                    line(
                        torques,
                        inc[stage][c]["by_torque"],
                        f"{c} {stage}",
                        x_label="torque set-point",
                        x_unit="Nm",
                        y_label="increase",
                        y_unit="% over SIN",
                        colour=METHOD_COLOURS.get(c),
                        dash=dash,
                        mode="lines+markers",
                    )
                )
        fs.add(
            "current_increase",
            "fig. 7.27",
            figure(
                traces,
                title="RMS current increase over SIN against the set-point, mean over the "
                "speeds (fig. 7.27)",
                x=axis_title("torque set-point", "Nm"),
                y=axis_title("RMS current increase over SIN", "%"),
            ),
        )
        fs.table(
            "table_7_2",
            "Average total RMS current increase over SIN over the operating range, % (Table 7.2)",
            "Table 7.2",
            ["configuration", "uncalibrated (%)", "calibrated (%)", "thesis (%)"],
            [
                [
                    c,
                    (inc.get("uncalibrated") or {}).get(c, {}).get("mean"),
                    (inc.get("calibrated") or {}).get(c, {}).get("mean"),
                    thesis_inc.get(c),
                ]
                for c in cfgs
                if c != "SIN"
            ],
        )

    if "cogging_runs" in arrays:
        fs.extend(
            cogging_runs_figures(
                _arr(arrays, "cogging_runs"),
                labels=[f"{t:g} Nm, {f:g} Hz" for f in speeds for t in torques],
                estimate=_arr(arrays, "cogging_calibrated")
                if "cogging_calibrated" in arrays
                else None,
            )
        )

    induced = summary.get("induced")
    t71 = (summary.get("thesis") or {}).get("table_7_1") or {}
    if isinstance(induced, dict):
        rows = []
        for key in (
            "induced_alpha",
            "calculated_alpha",
            "alpha_error_pct",
            "alpha_ripple_pct",
            "induced_beta",
            "calculated_beta",
            "beta_error_pct",
            "beta_ripple_pct",
        ):
            if key in induced:
                rows.append(["ripplelab", TABLE_7_1_ROWS[key], *list(induced[key])])
            if key in t71:
                rows.append(["thesis", TABLE_7_1_ROWS[key], *list(t71[key])])
        if rows:
            fs.table(
                "table_7_1",
                "Induced and calculated current errors, error %, resulting ripple % (Table 7.1)",
                "Table 7.1",
                ["source", "quantity", "phase a", "phase b", "phase c"],
                rows,
            )
    return fs


def currents_figures(currents: np.ndarray, cfgs: list[str], torques: np.ndarray) -> FigureSet:
    """Fig. 7.26: the phase-a reference current of every configuration against the rotor
    position, one chart per torque set-point (``currents`` (n_cfg, n_t, n_enc), A: the
    calibrated tables of eqs 5.12–5.15)."""
    cur = np.asarray(currents, dtype=float)
    if cur.ndim != 3 or cur.shape[:2] != (len(cfgs), torques.size):
        raise ValueError(
            f"currents_phase_a has shape {cur.shape}, expected ({len(cfgs)}, {torques.size}, "
            "n_enc) for the summary's configurations and torques"
        )
    theta = np.arange(cur.shape[2]) * (360.0 / cur.shape[2])
    fs = FigureSet()
    for j, t in enumerate(torques):
        fs.add(
            f"currents_{t:g}_Nm",
            "fig. 7.26",
            figure(
                [
                    line(
                        theta,
                        cur[k, j],
                        c,
                        x_label="mechanical angle",
                        x_unit="deg",
                        y_label="i_a",
                        y_unit="A",
                        colour=METHOD_COLOURS.get(c),
                    )
                    for k, c in enumerate(cfgs)
                ],
                title=f"Phase a reference current of each configuration at {t:g} Nm, "
                "calibrated (fig. 7.26)",
                x=axis_title("mechanical angle", "deg"),
                y=axis_title("phase a reference current", "A"),
            ),
        )
    return fs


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
    mean = runs.mean(axis=0)
    peak = float(np.max(np.abs(mean))) or 1.0
    fs = FigureSet()
    traces = [
        line(
            theta,
            runs[k],
            labels[k],
            x_label="mechanical angle",
            x_unit="deg",
            y_label="cogging",
            y_unit="Nm",
        )
        for k in range(n_runs)
    ]
    if estimate is not None:
        traces.append(
            line(
                theta,
                estimate,
                "cogging estimate (calibration)",
                x_label="mechanical angle",
                x_unit="deg",
                y_label="cogging",
                y_unit="Nm",
                colour="#000",
                dash="dash",
            )
        )
    fs.add(
        "cogging_runs",
        "fig. 7.21",
        figure(
            traces,
            title="Cogging torque determined at each set-point (fig. 7.21)",
            x=axis_title("mechanical angle", "deg"),
            y=axis_title("cogging torque", "Nm"),
        ),
    )
    fs.add(
        "cogging_error",
        "fig. 7.22",
        figure(
            [
                line(
                    theta,
                    100.0 * (runs[k] - mean) / peak,
                    labels[k],
                    x_label="mechanical angle",
                    x_unit="deg",
                    y_label="error",
                    y_unit="% of peak",
                )
                for k in range(n_runs)
            ],
            title="Each set-point's cogging against their mean, % of the mean's peak "
            f"({peak:.3g} Nm) (fig. 7.22)",
            x=axis_title("mechanical angle", "deg"),
            y=axis_title("deviation from the mean cogging", "% of its peak"),
        ),
    )
    return fs


def _bins(v: np.ndarray) -> tuple[dict[str, Any], int]:
    """Explicit histogram bins over the values' range, about 2 sqrt(n) of them (plotly's
    automatic bins put a handful of draws into one or two bins spanning far more), as the
    trace's ``xbins`` entry (none for values without spread), and their largest count."""
    v = np.asarray(v, dtype=float)
    n = int(np.count_nonzero(np.isfinite(v)))
    bins, largest = histogram_bins(v, max(4, int(np.ceil(2.0 * np.sqrt(max(n, 1))))))
    return ({"xbins": bins} if bins else {}), largest


def tolerance_figures(summary: Mapping[str, Any], arrays: Mapping[str, Any]) -> FigureSet:
    """Distributions over the drawn rigs: the ripple per configuration uncalibrated and
    calibrated with the thesis's bands (fig. 7.23's bands, §7.4.1), epsilon (§7.5.1) and
    the current offsets."""
    cfgs = [str(c) for c in summary.get("configurations") or []]
    unc, cal = _arr(arrays, "uncalibrated_pct"), _arr(arrays, "calibrated_pct")
    if unc.ndim != 2 or unc.shape != cal.shape or unc.shape[1] != len(cfgs):
        raise ValueError(
            f"uncalibrated_pct and calibrated_pct must be (draws, {len(cfgs)}), got "
            f"{unc.shape} and {cal.shape}"
        )
    fs = FigureSet()
    n = unc.shape[0]
    traces = []
    for k, c in enumerate(cfgs):
        for stage, data, colour in (
            ("uncalibrated", unc, "#d62728"),
            ("calibrated", cal, "#2ca02c"),
        ):
            traces.append(
                {
                    "type": "box",
                    "x": [c] * n,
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
            )
    fig = figure(
        traces,
        title=f"Pulsating torque over {n} rigs drawn within the part tolerances, with the "
        "thesis's bands (§7.4.1, fig. 7.23)",
        x=axis_title("configuration", "* = star constraint"),
        y=axis_title("mean RMS pulsating torque over the grid", "% of T_max = 5 Nm"),
        boxmode="group",
        height=460,
    )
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
    for key, (lo, hi) in thesis.items():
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
    fs.add("tolerance_ripple", "§7.4.1, fig. 7.23", fig)
    for name, what, unit, ref in (
        ("epsilon", "system gain epsilon", "dimensionless", "§7.5.1, fig. 7.18"),
        ("beta_common_A", "common current offset", "A", "§7.4.1"),
        ("beta_differential_A", "differential current offset", "A", "§7.4.1"),
    ):
        if name not in arrays:
            continue
        v = _arr(arrays, name)
        bins, largest = _bins(v)
        fs.add(
            f"tolerance_{name}",
            ref,
            figure(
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
            ),
        )
    s = summary.get("summary") or {}
    rows = []
    for stage in ("uncalibrated_pct", "calibrated_pct"):
        for c, p in (s.get(stage) or {}).items():
            rows.append([f"{stage[:-4]} {c} (%)", p.get("p10"), p.get("p50"), p.get("p90")])
    for k, label in (
        ("epsilon", "system gain epsilon"),
        # the summary's percentiles are of the magnitude (sim.campaign.tolerance.summary);
        # the histogram beside them shows the signed values
        ("beta_common_A", "|common current offset| (A)"),
        ("beta_differential_A", "differential current offset (A)"),
    ):
        p = s.get(k) or {}
        if p:
            rows.append([label, p.get("p10"), p.get("p50"), p.get("p90")])
    fs.table(
        "tolerance_percentiles",
        f"Percentiles over {n} rigs",
        "§7.4.1",
        ["quantity", "p10", "p50", "p90"],
        rows,
    )
    shares = dict(s.get("share_in_thesis_band") or {})
    if "calibrated_prcw_in_band" in shares and "calibrated_pct" in arrays:
        # below the band is better than the thesis, not a miss: say how many
        from ripplelab.sim.campaign.setup import THESIS

        prcw = [k for k, c in enumerate(summary.get("configurations") or []) if c != "SIN"]
        cal = np.asarray(arrays["calibrated_pct"], dtype=float)
        if prcw and cal.ndim == 2 and cal.shape[1] > max(prcw):
            v = cal[:, prcw].mean(axis=1)
            shares["calibrated_prcw_below_band"] = float(
                np.mean(v < THESIS["calibrated_prcw_pct"][0])
            )
    fs.table(
        "tolerance_shares",
        "Share of the drawn rigs inside the thesis's bands",
        "fig. 7.23, §7.6.1",
        ["band", "share of rigs (%)"],
        [[_share_label(k), None if v is None else 100.0 * v] for k, v in shares.items()],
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
