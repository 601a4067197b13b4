"""The current a campaign's configurations use (§7.6.2): the phase-a reference current of
each (fig. 7.26) and the RMS current increase over SIN (fig. 7.27, Table 7.2)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ._common import METHOD_COLOURS, FigureSet, axis_title, figure, line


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


def _increase_traces(inc: Mapping[str, Any], cfgs: list[str], torques: np.ndarray) -> list:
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
    return traces


def current_increase_figures(
    summary: Mapping[str, Any], cfgs: list[str], torques: np.ndarray
) -> FigureSet:
    """Fig. 7.27 and Table 7.2 from the summary's ``current_increase_pct`` (none without)."""
    fs = FigureSet()
    inc = summary.get("current_increase_pct") or {}
    if not inc:
        return fs
    thesis_inc = (summary.get("thesis") or {}).get("current_increase_pct") or {}
    fs.add(
        "current_increase",
        "fig. 7.27",
        figure(
            _increase_traces(inc, cfgs, torques),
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
    return fs
