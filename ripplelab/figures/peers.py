"""The drives' calibrations beside PTD (``sim.peers``): the pulsating torque of each
compensation against the torque set-point (fig. 7.23's style), the learnt tables against
the rig's true cogging, and what each calibration cost.

The builder takes the comparison's summary (``PeersResult.to_dict()``, as the job stores
it) and its arrays (``PeersResult.arrays()``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ._common import FigureSet, angle_deg, axis_title, figure, lean, line
from .stored import StoredJob

REF = "as fig. 7.23, beyond the thesis"
UNIT = "% of T_max = 5 Nm"
COLOURS = {
    "sin": "#7f7f7f",
    "sin+odrive": "#1f77b4",
    "sin+moteus": "#ff7f0e",
    "sin+odrive-online": "#9467bd",
    "tdm": "#8c564b",
    "tdm+odrive": "#17becf",
    "tdm+ptd": "#2ca02c",
}
TABLE_COLOURS = {
    "odrive": "#1f77b4",
    "moteus": "#ff7f0e",
    "odrive-online": "#9467bd",
    "ptd": "#2ca02c",
}
TABLE_NAMES = {
    "odrive": "ODrive v0.5.6 anticogging",
    "moteus": "moteus compensate_cogging",
    "odrive-online": "ODrive auto-anticog (on-line)",
    "ptd": "PTD cogging estimate (§7.5.2)",
}


def _arr(arrays: Mapping[str, Any], name: str) -> np.ndarray:
    if name not in arrays:
        raise ValueError(f"the comparison's array {name!r} is missing")
    return np.asarray(arrays[name], dtype=float)


def _ripple_figure(names, pct, speeds, torques, which: str):
    """Each compensation's pulsating torque against the set-point, the mean over the
    speeds with their range as error bars."""
    traces = []
    for k, name in enumerate(names):
        v = pct[k]  # (n_speeds, n_torques)
        mean = v.mean(axis=0)
        traces.append(
            line(
                torques,
                mean,
                name,
                x_label="torque set-point",
                x_unit="Nm",
                y_label=f"{which} pulsating torque",
                y_unit=UNIT,
                colour=COLOURS.get(name),
                mode="lines+markers",
                error_y={
                    "type": "data",
                    "symmetric": False,
                    "array": lean(v.max(axis=0) - mean),
                    "arrayminus": lean(mean - v.min(axis=0)),
                    "thickness": 1,
                },
            )
        )
    f_lo, f_hi = float(np.min(speeds)), float(np.max(speeds))
    at = f"at {f_lo:g} Hz" if f_lo == f_hi else f"mean over {f_lo:g}–{f_hi:g} Hz (bars: the range)"
    return figure(
        traces,
        title=f"RMS pulsating {which} torque of each compensation (eq. 2.45, as fig. 7.23), {at}",
        x=axis_title("torque set-point", "Nm"),
        y=axis_title(f"RMS pulsating {which} torque (eq. 2.45)", UNIT),
        yaxis={"type": "log", "title": {"text": axis_title(f"{which} pulsating torque", UNIT)}},
        height=440,
    )


def _tables_figure(arrays: Mapping[str, Any]):
    """Each learnt table (Nm at the shaft, per encoder state) against -tau_cog."""
    cog = _arr(arrays, "tau_cog")
    deg = angle_deg(cog.size)
    traces = [
        line(
            deg,
            -cog,
            "−τ_cog (the rig's true cogging)",
            x_label="rotor angle",
            x_unit="°",
            y_label="torque",
            y_unit="Nm",
            colour="#000",
            dash="dot",
        )
    ]
    for key, name in TABLE_NAMES.items():
        a = f"table_{key}"
        if a in arrays:
            traces.append(
                line(
                    deg,
                    _arr(arrays, a),
                    name,
                    x_label="rotor angle",
                    x_unit="°",
                    y_label="compensation",
                    y_unit="Nm",
                    colour=TABLE_COLOURS[key],
                )
            )
    return figure(
        traces,
        title="The learnt tables as the rig applies them, against the true cogging (§7.5.2, "
        "fig. 7.21)",
        x=axis_title("rotor angle", "°"),
        y=axis_title("compensation torque at the shaft", "Nm"),
        height=440,
    )


def _cost_rows(summary: Mapping[str, Any]) -> list[list[Any]]:
    tables = summary.get("tables") or {}
    procs = summary.get("procedures") or {}
    rows = []
    for key, name in TABLE_NAMES.items():
        cal = next(
            (
                p["calibration"]
                for p in procs.values()
                if p.get("table") == key and p.get("calibration")
            ),
            None,
        )
        v = (tables.get(key) or {}).get("versus_cogging") or {}
        rows.append(
            [
                name,
                None if cal is None else cal["revolutions"],
                None if cal is None else cal["sim_s"],
                None if cal is None else cal["wall_s"],
                v.get("correlation"),
                v.get("rms_error_nm"),
                v.get("rms_error_pct"),
                v.get("mean_nm"),
            ]
        )
    return rows


def _result_rows(summary: Mapping[str, Any], torques) -> list[list[Any]]:
    rows = []
    for name, p in (summary.get("procedures") or {}).items():
        res = p.get("results") or []
        row: list[Any] = [name]
        for t in torques:
            at = [r for r in res if abs(r["tau_ref"] - t) < 1e-9]
            row.append(float(np.mean([r["pulsating_true_pct"] for r in at])) if at else None)
            row.append(float(np.mean([r["pulsating_measured_pct"] for r in at])) if at else None)
        rows.append(row)
    return rows


def peers_figures(summary: Mapping[str, Any], arrays: Mapping[str, Any]) -> FigureSet:
    """The pulsating torque of each compensation against the set-point (true, and as
    the torque sensor reads it), the learnt tables against the true cogging, and the
    tables of cost and results.

    Parameters
    ----------
    summary : mapping
        ``PeersResult.to_dict()``.
    arrays : mapping
        ``PeersResult.arrays()``: ``speeds_hz``, ``torques``, ``true_pct``,
        ``measured_pct`` (n_procedures, n_speeds, n_torques), ``tau_cog`` and the
        ``table_*`` arrays.
    """
    names = list((summary.get("procedures") or {}).keys())
    speeds, torques = _arr(arrays, "speeds_hz"), _arr(arrays, "torques")
    true_pct, meas_pct = _arr(arrays, "true_pct"), _arr(arrays, "measured_pct")
    if true_pct.shape != (len(names), speeds.size, torques.size):
        raise ValueError(
            f"true_pct has shape {true_pct.shape}, not (procedures, speeds, torques) = "
            f"({len(names)}, {speeds.size}, {torques.size})"
        )
    fs = FigureSet()
    fs.add("peers_true", REF, _ripple_figure(names, true_pct, speeds, torques, "true"))
    fs.add("peers_measured", REF, _ripple_figure(names, meas_pct, speeds, torques, "measured"))
    fs.add("peers_tables", "§7.5.2, fig. 7.21", _tables_figure(arrays))
    fs.table(
        "peers_cost",
        "What each calibration took, and its table against the rig's true cogging",
        REF,
        [
            "table",
            "revolutions",
            "simulated (s)",
            "wall here (s)",
            "correlation with −τ_cog",
            "RMS error (Nm)",
            "RMS error (% of the cogging's RMS)",
            "mean (Nm)",
        ],
        _cost_rows(summary),
    )
    cols = ["compensation"]
    for t in torques:
        cols += [f"true at {t:g} Nm (%)", f"measured at {t:g} Nm (%)"]
    fs.table(
        "peers_results",
        f"RMS pulsating torque, {UNIT}, mean over the speeds",
        REF,
        cols,
        _result_rows(summary, torques),
    )
    return fs


def job_figures(job: StoredJob) -> FigureSet:
    """A ``peers`` job's figures from its summary and every array it stores."""
    return peers_figures(job.summary(), job.all_arrays())
