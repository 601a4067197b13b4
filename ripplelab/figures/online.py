"""On-line PTD (``sim.online``, beyond the thesis, §9.1.3): the ripple and the estimates
against revolutions as the tables are rebuilt while the motor runs, each observer's error,
the final tables beside batch PTD and the drive's own on-line learning, and the cogging
estimate against the motor's true cogging.

The builder takes the run's summary (``OnlineResult.to_dict()``, as the job stores it)
and its arrays (``OnlineResult.arrays()``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ._common import FigureSet, angle_deg, axis_title, bars, figure, lean, line
from .stored import StoredJob

REF = "§9.1.3 (beyond the thesis)"
UNIT = "% of T_max = 5 Nm"
PHASES = ("a", "b", "c")
PHASE_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c")
SET_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2")


def _arr(arrays: Mapping[str, Any], name: str) -> np.ndarray:
    if name not in arrays:
        raise ValueError(f"the on-line run's array {name!r} is missing")
    return np.asarray(arrays[name], dtype=float)


def _ripple_figure(summary, rev, ripple, tau):
    """The ripple of each revolution as it ran, and of the tables after each rebuild at
    every set-point."""
    traces = [
        line(
            rev,
            ripple,
            "each revolution as it ran",
            x_label="revolution",
            x_unit="",
            y_label="true pulsating torque",
            y_unit=UNIT,
            colour="#7f7f7f",
            mode="markers",
            customdata=lean(tau),
            hovertemplate="revolution %{x}<br>%{customdata:g} Nm<br>%{y:.3f} %<extra></extra>",
        )
    ]
    updates = summary.get("updates") or []
    keys = sorted({k for u in updates for k in u["pct"]}, key=float)
    for j, k in enumerate(keys):
        traces.append(
            line(
                [u["rev"] for u in updates],
                [u["pct"].get(k) for u in updates],
                f"the tables at {k} Nm",
                x_label="revolution",
                x_unit="",
                y_label="true pulsating torque",
                y_unit=UNIT,
                colour=SET_COLOURS[j % len(SET_COLOURS)],
                mode="lines+markers",
            )
        )
    batch = summary.get("batch_pct") or {}
    if batch:
        b = float(np.mean(list(batch.values())))
        traces.append(
            line(
                [float(rev.min()), float(rev.max())],
                [b, b],
                "batch PTD (mean over the set-points)",
                x_label="revolution",
                x_unit="",
                y_label="true pulsating torque",
                y_unit=UNIT,
                colour="#000",
                dash="dash",
            )
        )
    return figure(
        traces,
        title="True pulsating torque against revolutions as the tables are rebuilt "
        "(eq. 2.45, §9.1.3)",
        x=axis_title("revolution", "count"),
        y=axis_title("RMS pulsating true torque", UNIT),
        yaxis={"type": "log", "title": {"text": axis_title("RMS pulsating true torque", UNIT)}},
        height=440,
    )


def _estimates_figure(rev, values, name: str, unit: str, batch: list | None, title: str):
    traces = []
    for p, ph in enumerate(PHASES):
        traces.append(
            line(
                rev,
                values[:, p],
                f"{name}_{ph}",
                x_label="revolution",
                x_unit="",
                y_label=name,
                y_unit=unit,
                colour=PHASE_COLOURS[p],
                mode="lines+markers",
            )
        )
        if batch is not None:
            traces.append(
                line(
                    [float(rev.min()), float(rev.max())],
                    [batch[p], batch[p]],
                    f"{name}_{ph}, batch PTD",
                    x_label="revolution",
                    x_unit="",
                    y_label=name,
                    y_unit=unit,
                    colour=PHASE_COLOURS[p],
                    dash="dot",
                )
            )
    return figure(
        traces,
        title=title,
        x=axis_title("revolution", "count"),
        y=axis_title(name, unit),
        height=380,
    )


def _comparison_figure(summary):
    keys = sorted((summary.get("final_pct") or {}).keys(), key=float)
    series = (
        ("uncalibrated_pct", "uncalibrated TDM", "#8c564b"),
        ("peer_pct", "SIN + the drive's on-line learning", "#9467bd"),
        ("batch_pct", "batch PTD, calibrated cold", "#7f7f7f"),
        ("final_pct", "on-line PTD, its final tables", "#2ca02c"),
    )
    traces = [
        bars(
            [float(k) for k in keys],
            [summary[s].get(k) for k in keys],
            label,
            x_label="torque set-point",
            x_unit="Nm",
            y_label="true pulsating torque",
            y_unit=UNIT,
            marker={"color": colour},
        )
        for s, label, colour in series
        if summary.get(s)
    ]
    dT = (summary.get("settings") or {}).get("temperature_rise", 0.0)
    warm = f", the motor {dT:g} K warmer than at the start" if dT else ""
    return figure(
        traces,
        title=f"At the end of the run{warm}: the final tables beside batch PTD and the "
        "drive's learning (eq. 2.45)",
        x=axis_title("torque set-point", "Nm"),
        y=axis_title("RMS pulsating true torque", UNIT),
        yaxis={"type": "log", "title": {"text": axis_title("RMS pulsating true torque", UNIT)}},
        barmode="group",
        height=420,
    )


def _cogging_figure(arrays):
    est, true = _arr(arrays, "tau_cog_final"), _arr(arrays, "tau_cog_true")
    deg = angle_deg(true.size)
    return figure(
        [
            line(
                deg,
                true,
                "true cogging",
                x_label="rotor angle",
                x_unit="°",
                y_label="cogging torque",
                y_unit="Nm",
                colour="#000",
                dash="dot",
            ),
            line(
                deg,
                est,
                "on-line estimate",
                x_label="rotor angle",
                x_unit="°",
                y_label="cogging torque",
                y_unit="Nm",
                colour="#2ca02c",
            ),
        ],
        title="The cogging estimate at the end of the run against the true cogging "
        "(§7.5.2, fig. 7.21)",
        x=axis_title("rotor angle", "°"),
        y=axis_title("cogging torque", "Nm"),
        height=400,
    )


def _speeds_figure(sp: Mapping[str, Any]):
    """True and measured ripple of the tables over speed (§9.1.2's natural frequencies)."""
    f = sp["speeds_hz"]
    traces = []
    for j, (name, d) in enumerate((k, v) for k, v in sp.items() if isinstance(v, dict)):
        c = SET_COLOURS[j % len(SET_COLOURS)]
        for which, dash in (("true", None), ("measured", "dash")):
            traces.append(
                line(
                    f,
                    d[f"{which}_pct"],
                    f"{name}, {which}",
                    x_label="speed",
                    x_unit="Hz",
                    y_label=f"{which} pulsating torque",
                    y_unit=UNIT,
                    colour=c,
                    dash=dash,
                    mode="lines+markers",
                )
            )
    return figure(
        traces,
        title=f"The tables at {sp['tau_ref']:g} Nm over speed: true and measured ripple near "
        "the torque sensor's 756 Hz mode (§9.1.2, §6.3.2)",
        x=axis_title("speed", "Hz"),
        y=axis_title("RMS pulsating torque (eq. 2.45)", UNIT),
        yaxis={"type": "log", "title": {"text": axis_title("RMS pulsating torque", UNIT)}},
        height=420,
    )


def _dynamic_figure(dyn: Mapping[str, Any]):
    """The ripple through a torque step and a ramp, per window (§9.1.2)."""
    traces = []
    names = [k for k, v in dyn["step"].items() if isinstance(v, dict)]
    for j, name in enumerate(names):
        c = SET_COLOURS[j % len(SET_COLOURS)]
        for kind, dash in (("step", None), ("ramp", "dash")):
            d = dyn[kind]
            traces.append(
                line(
                    d["t"],
                    d[name]["ripple_pct"],
                    f"{name}, {kind}",
                    x_label="time",
                    x_unit="s",
                    y_label="ripple about the commanded torque",
                    y_unit=UNIT,
                    colour=c,
                    dash=dash,
                    mode="lines+markers",
                )
            )
    st = dyn["step"]
    return figure(
        traces,
        title=f"The tables through a torque step and a {dyn['ramp']['ramp_s']:g} s ramp from "
        f"{st['tau0']:g} to {st['tau1']:g} Nm, interpolated between set-points (§9.1.2, "
        "eq. 5.15)",
        x=axis_title("time", "s"),
        y=axis_title("RMS of the true torque about the commanded one", UNIT),
        yaxis={"type": "log", "title": {"text": axis_title("ripple", UNIT)}},
        height=420,
    )


def online_figures(summary: Mapping[str, Any], arrays: Mapping[str, Any]) -> FigureSet:
    """The ripple against revolutions, the estimates (alpha, beta, cogging RMS) against
    revolutions, the observer's error, the final comparison and the cogging estimate,
    with a table of the final numbers.

    Parameters
    ----------
    summary : mapping
        ``OnlineResult.to_dict()``.
    arrays : mapping
        ``OnlineResult.arrays()``: ``rev``, ``tau_ref``, ``pulsating_true_pct``,
        ``observer_error_pct``, ``alpha`` and ``beta`` (n_revs, 3), ``cogging_rms_nm``,
        ``tau_cog_final``, ``tau_cog_true``.
    """
    rev = _arr(arrays, "rev")
    ripple = _arr(arrays, "pulsating_true_pct")
    if rev.ndim != 1 or rev.size == 0 or ripple.shape != rev.shape:
        raise ValueError(f"rev and pulsating_true_pct must be two (n,) arrays, got {rev.shape}")
    tau = _arr(arrays, "tau_ref")
    batch = summary.get("batch") or {}
    eps = batch.get("epsilon") or 1.0
    obs = (summary.get("settings") or {}).get("observer", "")
    fs = FigureSet()
    fs.add("online_ripple", REF, _ripple_figure(summary, rev, ripple, tau))
    fs.add("online_final", REF, _comparison_figure(summary))
    a_batch = [a / eps for a in batch["alpha"]] if batch.get("alpha") and obs == "sensor" else None
    fs.add(
        "online_alpha",
        "eqs 5.1, 5.27",
        _estimates_figure(
            rev,
            _arr(arrays, "alpha"),
            "alpha",
            "relative to its common mode",
            a_batch,
            "The current-scaling estimates against revolutions (eq. 5.1, its common mode "
            "fixed by epsilon, eq. 5.27)",
        ),
    )
    b_batch = batch.get("beta") if obs == "sensor" else None
    fs.add(
        "online_beta",
        "eq. 5.2",
        _estimates_figure(
            rev,
            _arr(arrays, "beta"),
            "beta",
            "A",
            b_batch,
            "The current-offset estimates against revolutions (eq. 5.2)",
        ),
    )
    fs.add(
        "online_observer",
        REF,
        figure(
            [
                line(
                    rev,
                    _arr(arrays, "observer_error_pct"),
                    f"{obs} observer",
                    x_label="revolution",
                    x_unit="",
                    y_label="observer error",
                    y_unit=UNIT,
                    colour="#d62728",
                    mode="lines+markers",
                ),
                line(
                    rev,
                    _arr(arrays, "cogging_rms_nm") * 20.0,
                    "cogging estimate RMS",
                    x_label="revolution",
                    x_unit="",
                    y_label="cogging RMS",
                    y_unit="% of 5 Nm",
                    colour="#2ca02c",
                    dash="dot",
                ),
            ],
            title="The observer's error against the true pulsating torque, and the "
            "cogging estimate's RMS, per revolution (eq. 2.45)",
            x=axis_title("revolution", "count"),
            y=axis_title("RMS", UNIT),
            height=360,
        ),
    )
    fs.add("online_cogging", "§7.5.2, fig. 7.21", _cogging_figure(arrays))
    if summary.get("speeds"):
        fs.add("online_speeds", "§9.1.2", _speeds_figure(summary["speeds"]))
    if summary.get("dynamic"):
        fs.add("online_dynamic", "§9.1.2", _dynamic_figure(summary["dynamic"]))
    keys = sorted((summary.get("final_pct") or {}).keys(), key=float)
    fs.table(
        "online_table",
        f"True pulsating torque at each set-point at the end of the run, {UNIT}",
        REF,
        ["set-point (Nm)", "on-line PTD", "batch PTD", "drive's learning", "uncalibrated"],
        [
            [
                float(k),
                summary["final_pct"].get(k),
                (summary.get("batch_pct") or {}).get(k),
                (summary.get("peer_pct") or {}).get(k),
                (summary.get("uncalibrated_pct") or {}).get(k),
            ]
            for k in keys
        ],
    )
    return fs


def job_figures(job: StoredJob) -> FigureSet:
    """An ``online`` job's figures from its summary and every array it stores."""
    return online_figures(job.summary(), job.all_arrays())
