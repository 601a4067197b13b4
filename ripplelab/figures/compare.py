"""Compare page: two or more results overlaid, their metrics side by side.

Each item is a mapping that says what it carries; what is drawn follows from the keys, not
from the kind of job the item came from:

- ``label`` (str, required): the result's name in legends and columns, unique per item.
- ``kind`` (str): what the result is (``"rig"``, ``"campaign"``, ``"calibration"``, ...);
  carried for the page, not read here.
- ``metrics`` (mapping of scalars): one row per metric in the side-by-side table.
- ``runs`` (mapping of arrays): a rig run's logs, ``tau_meas`` (revs, n_enc) Nm and
  optionally ``tau_true`` (revs, n_enc) Nm and ``i_ref`` (revs, n_enc, 3) A: the
  revolution-averaged torque (fig. 7.23) and the phase a reference current of the first
  revolution (fig. 7.8) against mechanical angle.
- ``means`` (mapping): fig. 7.23's means, ``configurations`` (list of str) and ``stats``
  (``{"uncalibrated" | "calibrated": {configuration: {"mean": % of T_max}}}``, a campaign
  summary's).
- ``cogging`` (array, (n_enc,) Nm): a cogging estimate (fig. 7.21).
- ``alpha``, ``beta`` (3 each, beta in A) and ``epsilon``: a row of Table 7.1 (where
  ``alpha`` is not empty).

Each kind's figures module builds its items: ``compare_item(job)`` in :mod:`.run`,
:mod:`.campaign` and :mod:`.calibration` (and ``calibration_compare_item`` for a stored
calibration); any other job is ``{"label", "kind", "metrics"}``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import plotly.graph_objects as go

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
ANGLE = {"x_label": "mechanical angle", "x_unit": "deg"}
ALPHA_BETA_COLUMNS = (
    "result",
    "alpha_a",
    "alpha_b",
    "alpha_c",
    "beta_a (A)",
    "beta_b (A)",
    "beta_c (A)",
    "epsilon",
)

Item = Mapping[str, Any]


def _theta(n: int) -> np.ndarray:
    return np.arange(n) * (360.0 / n)


def _torque_figure(rigs: Sequence[Item], colour: Mapping[str, str]) -> go.Figure:
    """The runs' revolution-averaged measured torque, and the true torque dotted."""
    traces = []
    for it in rigs:
        a = it["runs"]
        tm = np.asarray(a["tau_meas"], dtype=float).mean(axis=0)
        style = {"y_label": "torque", "y_unit": "Nm", "colour": colour[it["label"]]}
        traces.append(line(_theta(tm.size), tm, f"{it['label']} measured", **ANGLE, **style))
        if "tau_true" in a:
            tt = np.asarray(a["tau_true"], dtype=float).mean(axis=0)
            traces.append(
                line(_theta(tt.size), tt, f"{it['label']} true", **ANGLE, **style, dash="dot")
            )
    return figure(
        traces,
        title="Revolution-averaged torque of the rig runs (§6.5, fig. 7.23)",
        x=axis_title("mechanical angle", "deg"),
        y=axis_title("torque", "Nm"),
    )


def _current_traces(rigs: Sequence[Item], colour: Mapping[str, str]) -> list[dict[str, Any]]:
    """Phase a's reference current of each run's first revolution (where stored)."""
    cur = []
    for it in rigs:
        if "i_ref" in it["runs"]:
            i = np.asarray(it["runs"]["i_ref"], dtype=float)[0, :, 0]
            cur.append(
                line(
                    _theta(i.size),
                    i,
                    f"{it['label']} i_a reference",
                    **ANGLE,
                    y_label="current",
                    y_unit="A",
                    colour=colour[it["label"]],
                )
            )
    return cur


def _runs(fs: FigureSet, items: Sequence[Item], colour: Mapping[str, str]) -> None:
    rigs = [it for it in items if "tau_meas" in (it.get("runs") or {})]
    if not rigs:
        return
    fs.add("torque", "fig. 7.23", _torque_figure(rigs, colour))
    cur = _current_traces(rigs, colour)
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


def _mean_trace(label: str, means: Item, stage: str, dash: str, colour: str) -> dict[str, Any]:
    """One result's fig. 7.23 means at one stage, a line over its configurations."""
    cfgs = list(means.get("configurations") or [])
    st = (means.get("stats") or {}).get(stage) or {}
    return {
        "type": "scatter",
        "x": cfgs,
        "y": lean(np.array([st.get(c, {}).get("mean") for c in cfgs], dtype=float)),
        "mode": "lines+markers",
        "name": f"{label} {stage}",
        "line": {"color": colour, "dash": dash},
        "hovertemplate": f"<b>{label} {stage}</b><br>%{{x}}: %{{y:.3f}} % of T_max<extra></extra>",
    }


def _means(fs: FigureSet, items: Sequence[Item], colour: Mapping[str, str]) -> None:
    camps = [it for it in items if it.get("means")]
    if not camps:
        return
    traces = [
        _mean_trace(it["label"], it["means"], stage, dash, colour[it["label"]])
        for it in camps
        for stage, dash in (("uncalibrated", "dot"), ("calibrated", "solid"))
    ]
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


def _cogging(fs: FigureSet, items: Sequence[Item], colour: Mapping[str, str]) -> None:
    cogs = [it for it in items if it.get("cogging") is not None]
    if not cogs:
        return
    traces = []
    for it in cogs:
        c = np.asarray(it["cogging"], dtype=float)
        name = f"{it['label']} cogging estimate"
        style = {"y_label": "cogging", "y_unit": "Nm", "colour": colour[it["label"]]}
        traces.append(line(_theta(c.size), c, name, **ANGLE, **style))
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


def _tables(fs: FigureSet, items: Sequence[Item]) -> None:
    """Table 7.1's rows of the items that carry alpha, and every item's metrics."""
    ab = [it for it in items if it.get("alpha")]
    if ab:
        rows = [[it["label"], *it["alpha"][:3], *it["beta"][:3], it.get("epsilon")] for it in ab]
        fs.table(
            "alpha_beta",
            "Current errors alpha, beta per phase and epsilon (Table 7.1)",
            "Table 7.1, eqs 5.1, 5.2",
            list(ALPHA_BETA_COLUMNS),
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


def compare_figures(items: Sequence[Item]) -> FigureSet:
    """Overlays of the items' comparable curves and their metrics side by side (the
    items' keys: the module docstring)."""
    if len(items) < 2:
        raise ValueError("compare needs at least two results")
    fs = FigureSet()
    colour = {it["label"]: PALETTE[k % len(PALETTE)] for k, it in enumerate(items)}
    _runs(fs, items, colour)
    _means(fs, items, colour)
    _cogging(fs, items, colour)
    _tables(fs, items)
    return fs
