"""Sensitivity page: the ripple against calibration errors (§5.5, figs 7.28–7.31, fig. C.1).

The input is what a ``sensitivity`` job stores: arrays ``<parameter>_values`` and
``<parameter>_ripple_pct`` for each swept parameter (``alpha_a``, ``beta_a``,
``cog_scale``, ``epsilon``), ``grid_<k>_ripple_pct`` (n_y, n_x) for each grid of fig. C.1,
and the summary (``nominal_pct``, ``threshold_pct``, ``bands``, ``grids`` with each
grid's ``x``, ``y`` and ``fixed`` parameter).

The grids' axes are not stored: each runs over its parameter's range of
:data:`sim.ptd.sensitivity.RANGES` in as many equal steps as the array has columns (rows)
(``np.linspace`` in ``sim.ptd.sensitivity``), so they are rebuilt from the array's shape.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import plotly.graph_objects as go

from ripplelab.sim.ptd.sensitivity import RANGES, THESIS_BANDS

from ._common import FigureSet, axis_title, figure, lean, line
from .stored import StoredJob

CURVES = {
    # parameter -> (thesis figure, axis label, unit)
    "alpha_a": ("fig. 7.28", "alpha_a (phase a gain of the plant over the estimate)", "ratio"),
    "beta_a": ("fig. 7.29", "beta_a (phase a current offset)", "A"),
    "cog_scale": ("fig. 7.30", "cogging estimate over the true cogging", "ratio"),
    "epsilon": ("fig. 7.31", "epsilon estimate over the true system gain", "ratio"),
}
UNITS = {k: v[2] for k, v in CURVES.items()}
ERRORS = {
    "alpha_a": "phase a's current scaling alpha_a",
    "beta_a": "phase a's current offset beta_a",
    "cog_scale": "the cogging estimate",
    "epsilon": "the system gain epsilon",
}
"""What each curve's parameter is an error in, for the titles."""


def _curve_figure(
    name: str, x: np.ndarray, y: np.ndarray, method: str, threshold: Any, band: Any
) -> go.Figure:
    """Figs 7.28–7.31: the ripple against one parameter's error, the threshold dashed and
    the band below it shaded."""
    ref, what, unit = CURVES[name]
    pct = {"x_label": name, "x_unit": unit, "y_unit": "% of T_max"}
    traces = [line(x, y, f"{method} ripple", **pct, y_label="ripple", colour="#d62728")]
    if isinstance(threshold, int | float):
        traces.append(
            line(
                [x[0], x[-1]],
                [threshold, threshold],
                f"threshold {threshold:g} %",
                **pct,
                y_label="threshold",
                colour="#888",
                dash="dash",
            )
        )
    fig = figure(
        traces,
        title=f"Sensitivity of the pulsating torque to an error in {ERRORS[name]}, "
        f"{method} ({ref})",
        x=axis_title(what, unit),
        y=axis_title("RMS pulsating torque", "% of T_max = 5 Nm"),
        height=360,
    )
    if isinstance(band, list | tuple) and len(band) == 2:
        fig.add_vrect(
            x0=band[0],
            x1=band[1],
            fillcolor="rgba(44,160,44,0.15)",
            line_width=0,
            layer="below",
            annotation_text=f"below {threshold:g} %"
            if isinstance(threshold, int | float)
            else "band",
            annotation_position="top left",
            annotation_font_size=10,
        )
    return fig


def _grid_figure(k: int, g: Mapping[str, Any], z: np.ndarray, method: str) -> go.Figure:
    """Fig. C.1: the ripple over two parameters' errors, the others fixed; the axes rebuilt
    from the array's shape (module docstring)."""
    gx, gy = str(g.get("x")), str(g.get("y"))
    if gx not in RANGES or gy not in RANGES or z.ndim != 2:
        raise ValueError(f"grid {k}: unknown axes {gx!r}, {gy!r} or not a 2-D array")
    xv = np.linspace(*RANGES[gx], z.shape[1])
    yv = np.linspace(*RANGES[gy], z.shape[0])
    fixed = ", ".join(f"{p} = {v:g}" for p, v in (g.get("fixed") or {}).items())
    contour = {
        "type": "contour",
        "x": lean(xv),
        "y": lean(yv),
        "z": lean(z),
        "name": f"ripple ({fixed})",
        "colorscale": "Viridis",
        "contours": {"showlabels": True},
        "colorbar": {"title": {"text": "% of T_max"}},
        "hovertemplate": f"{gx}: %{{x:.3g}} {UNITS.get(gx, '')}<br>{gy}: "
        f"%{{y:.3g}} {UNITS.get(gy, '')}<br>ripple: %{{z:.3f}} % of T_max"
        "<extra></extra>",
    }
    return figure(
        [contour],
        title=f"Pulsating torque over {gx} and {gy} with {fixed}, {method} (fig. C.1)",
        x=axis_title(gx, UNITS.get(gx, "")),
        y=axis_title(gy, UNITS.get(gy, "")),
        height=420,
    )


def _bands_table(fs: FigureSet, summary: Mapping[str, Any]) -> None:
    """The tolerance band of every swept parameter beside the thesis's (§5.5, §7.7)."""
    threshold, nominal = summary.get("threshold_pct"), summary.get("nominal_pct")
    bands = summary.get("bands") or {}
    fs.table(
        "bands",
        f"Tolerance bands for ripple below {threshold} % (§5.5, §7.7), nominal "
        f"{nominal if nominal is None else round(nominal, 4)} %",
        "§5.5, figs 7.28–7.31",
        ["parameter", "band low", "band high", "unit", "thesis"],
        [
            [
                name,
                *(((bands.get(name) or {}).get("band") or [None, None])[:2]),
                UNITS.get(name, ""),
                THESIS_BANDS.get(name, ""),
            ]
            for name in CURVES
            if name in bands
        ],
    )


def sensitivity_figures(summary: Mapping[str, Any], arrays: Mapping[str, Any]) -> FigureSet:
    """The curves of figs 7.28–7.31 (ripple against one error, the threshold drawn) and
    the contour grids of fig. C.1, with the tolerance bands beside the thesis's."""
    fs = FigureSet()
    threshold = summary.get("threshold_pct")
    method = str(summary.get("method", "")).upper() + ("*" if summary.get("star") else "")
    bands = summary.get("bands") or {}
    found = False
    for name, (ref, _, _) in CURVES.items():
        if f"{name}_values" not in arrays:
            continue
        found = True
        x = np.asarray(arrays[f"{name}_values"], dtype=float)
        y = np.asarray(arrays[f"{name}_ripple_pct"], dtype=float)
        band = (bands.get(name) or {}).get("band")
        fs.add(f"curve_{name}", ref, _curve_figure(name, x, y, method, threshold, band))
    for k, g in enumerate(summary.get("grids") or []):
        key = f"grid_{k}_ripple_pct"
        if key not in arrays:
            continue
        found = True
        z = np.asarray(arrays[key], dtype=float)
        fs.add(f"grid_{k}", "fig. C.1", _grid_figure(k, g, z, method))
    if not found:
        raise ValueError("the sensitivity result has no curves and no grids")
    _bands_table(fs, summary)
    return fs


def job_figures(job: StoredJob) -> FigureSet:
    """A ``sensitivity`` job's figures from its summary and every array it stores."""
    return sensitivity_figures(job.summary(), job.all_arrays())
