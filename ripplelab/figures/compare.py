"""Compare page: two or more results overlaid, their metrics side by side.

Each item is a mapping with ``label``, ``kind`` (a job kind, or ``"calibration"``),
``metrics`` (scalars) and ``arrays`` (what the job stores, see the page modules):

- rig runs: the revolution-averaged measured and true torque and the phase a reference
  current against mechanical angle (figs 7.8, 7.23);
- campaigns: fig. 7.23's means per configuration;
- calibrations (and campaigns, which make one): the cogging estimates (fig. 7.21) and
  alpha, beta per phase (Table 7.1);
- every item: a metrics table, a row per metric and a column per item.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ._common import FigureSet, axis_title, figure, lean, line

PALETTE = (
    "#1f77b4",
    "#d62728",
    "#2ca02c",
    "#ff7f0e",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
)


def _theta(n: int) -> np.ndarray:
    return np.arange(n) * (360.0 / n)


def compare_figures(items: Sequence[Mapping[str, Any]]) -> FigureSet:
    """Overlays of the items' comparable curves and their metrics side by side."""
    if len(items) < 2:
        raise ValueError("compare needs at least two results")
    fs = FigureSet()
    colour = {it["label"]: PALETTE[k % len(PALETTE)] for k, it in enumerate(items)}

    rigs = [it for it in items if it["kind"] == "rig" and "tau_meas" in it["arrays"]]
    if rigs:
        traces = []
        for it in rigs:
            a = it["arrays"]
            tm = np.asarray(a["tau_meas"], dtype=float).mean(axis=0)
            traces.append(
                line(
                    _theta(tm.size),
                    tm,
                    f"{it['label']} measured",
                    x_label="mechanical angle",
                    x_unit="deg",
                    y_label="torque",
                    y_unit="Nm",
                    colour=colour[it["label"]],
                )
            )
            if "tau_true" in a:
                tt = np.asarray(a["tau_true"], dtype=float).mean(axis=0)
                traces.append(
                    line(
                        _theta(tt.size),
                        tt,
                        f"{it['label']} true",
                        x_label="mechanical angle",
                        x_unit="deg",
                        y_label="torque",
                        y_unit="Nm",
                        colour=colour[it["label"]],
                        dash="dot",
                    )
                )
        fs.add(
            "torque",
            "fig. 7.23",
            figure(
                traces,
                title="Revolution-averaged torque of the rig runs (§6.5, fig. 7.23)",
                x=axis_title("mechanical angle", "deg"),
                y=axis_title("torque", "Nm"),
            ),
        )
        cur = []
        for it in rigs:
            if "i_ref" in it["arrays"]:
                i = np.asarray(it["arrays"]["i_ref"], dtype=float)[0, :, 0]
                cur.append(
                    line(
                        _theta(i.size),
                        i,
                        f"{it['label']} i_a reference",
                        x_label="mechanical angle",
                        x_unit="deg",
                        y_label="current",
                        y_unit="A",
                        colour=colour[it["label"]],
                    )
                )
        if cur:
            fs.add(
                "current",
                "fig. 7.8",
                figure(
                    cur,
                    title="Phase a reference current of the rig runs (fig. 7.8)",
                    x=axis_title("mechanical angle", "deg"),
                    y=axis_title("phase a current", "A"),
                ),
            )

    camps = [it for it in items if it["kind"] == "campaign" and it.get("summary")]
    if camps:
        traces = []
        for it in camps:
            s = it["summary"]
            cfgs = list(s.get("configurations") or [])
            for stage, dash in (("uncalibrated", "dot"), ("calibrated", "solid")):
                st = (s.get("stats") or {}).get(stage) or {}
                traces.append(
                    {
                        "type": "scatter",
                        "x": cfgs,
                        "y": lean(np.array([st.get(c, {}).get("mean") for c in cfgs], dtype=float)),
                        "mode": "lines+markers",
                        "name": f"{it['label']} {stage}",
                        "line": {"color": colour[it["label"]], "dash": dash},
                        "hovertemplate": f"<b>{it['label']} {stage}</b><br>%{{x}}: %{{y:.3f}} % of "
                        "T_max<extra></extra>",
                    }
                )
        fs.add(
            "campaign_summary",
            "fig. 7.23",
            figure(
                traces,
                title="Mean pulsating torque per configuration (fig. 7.23)",
                x=axis_title("configuration", "* = star constraint"),
                y=axis_title("RMS pulsating torque", "% of T_max = 5 Nm"),
            ),
        )

    cogs = [it for it in items if "tau_cog" in it["arrays"]]
    if cogs:
        traces = []
        for it in cogs:
            c = np.asarray(it["arrays"]["tau_cog"], dtype=float)
            traces.append(
                line(
                    _theta(c.size),
                    c,
                    f"{it['label']} cogging estimate",
                    x_label="mechanical angle",
                    x_unit="deg",
                    y_label="cogging",
                    y_unit="Nm",
                    colour=colour[it["label"]],
                )
            )
        fs.add(
            "cogging",
            "fig. 7.21",
            figure(
                traces,
                title="Cogging torque estimates (eq. 5.3, fig. 7.21)",
                x=axis_title("mechanical angle", "deg"),
                y=axis_title("cogging torque", "Nm"),
            ),
        )
    ab = [it for it in items if it.get("alpha")]
    if ab:
        rows = []
        for it in ab:
            rows.append([it["label"], *it["alpha"][:3], *it["beta"][:3], it.get("epsilon")])
        fs.table(
            "alpha_beta",
            "Current errors alpha, beta per phase and epsilon (Table 7.1)",
            "Table 7.1, eqs 5.1, 5.2",
            [
                "result",
                "alpha_a",
                "alpha_b",
                "alpha_c",
                "beta_a (A)",
                "beta_b (A)",
                "beta_c (A)",
                "epsilon",
            ],
            rows,
        )

    keys: list[str] = []
    for it in items:
        for k, v in (it.get("metrics") or {}).items():
            if k not in keys and (v is None or isinstance(v, int | float)):
                keys.append(k)
    fs.table(
        "metrics",
        "Metrics side by side",
        "",
        ["metric", *(it["label"] for it in items)],
        [[k, *((it.get("metrics") or {}).get(k) for it in items)] for k in keys],
    )
    return fs
