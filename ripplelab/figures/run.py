"""Run page: one rig run's logs against encoder position (§6.5, figs 7.8, 7.9).

The input is what a ``rig`` job stores: arrays ``tau_meas``, ``tau_true`` (revs, n_enc) Nm,
``i_ref``, ``i_fb``, ``i_true`` (revs, n_enc, 3) A, optionally ``omega`` (revs, n_enc) rad/s
and ``duty`` (revs, n_enc, 3); its metrics (``sim.rig.RigRun.metrics``); and the motor's
pole pairs for the electrical orders.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import plotly.graph_objects as go

from ripplelab.sim.evaluate import T_MAX_RIG, spectrum

from ._common import PHASE_COLOURS, PHASES, FigureSet, axis_title, bars, figure, line
from .stored import StoredJob

SPECTRUM_ORDERS = 40
"""Electrical orders drawn in the torque spectrum."""
RIG_ARRAYS = ("tau_meas", "tau_true", "i_ref", "i_fb", "i_true")
"""The logs a rig run's figures need."""
POS = ("encoder position", "rev")
POS_TITLE = axis_title("encoder position", "mechanical revolutions")


def _check(arrays: Mapping[str, Any]) -> tuple[int, int]:
    missing = [k for k in RIG_ARRAYS if k not in arrays]
    if missing:
        raise ValueError(f"a rig run needs the arrays {list(RIG_ARRAYS)}; missing {missing}")
    revs, n = np.shape(arrays["tau_meas"])
    for k in ("i_ref", "i_fb", "i_true"):
        if np.shape(arrays[k]) != (revs, n, 3):
            raise ValueError(f"{k} must have shape (revs, n_enc, 3) = {(revs, n, 3)}")
    return revs, n


def _along(pos: np.ndarray, y: np.ndarray, name: str, y_label: str, y_unit: str, **kw) -> dict:
    """A trace against the encoder position (revolutions)."""
    return line(pos, y, name, x_label=POS[0], x_unit=POS[1], y_label=y_label, y_unit=y_unit, **kw)


def _torque_figure(pos, tau_meas, tau_true, title: str) -> go.Figure:
    """§6.5: the measured and the true torque against encoder position."""
    return figure(
        [
            _along(
                pos,
                tau_meas.reshape(-1),
                "measured torque (piezo sensor: pulsating part only, datasheet gain)",
                "torque",
                "Nm",
                colour="#d62728",
            ),
            _along(
                pos, tau_true.reshape(-1), "true motor torque", "torque", "Nm", colour="#1f77b4"
            ),
        ],
        title=f"Measured and true torque against encoder position, {title} (§6.5)",
        x=POS_TITLE,
        y=axis_title("torque", "Nm"),
    )


def _currents_figure(pos, i_ref, i_fb, i_true, title: str) -> go.Figure:
    """Fig. 7.8: reference, feedback and true current of every phase."""
    cur = []
    for p, ph in enumerate(PHASES):
        for arr, what, dash in (
            (i_ref, "reference", "solid"),
            (i_fb, "feedback", "dash"),
            (i_true, "true", "dot"),
        ):
            cur.append(
                _along(
                    pos,
                    arr[..., p].reshape(-1),
                    f"i_{ph} {what}",
                    "current",
                    "A",
                    colour=PHASE_COLOURS[p],
                    dash=dash,
                    legendgroup=ph,
                )
            )
    return figure(
        cur,
        title=f"Reference, feedback and true currents, {title} (fig. 7.8)",
        x=POS_TITLE,
        y=axis_title("phase current", "A"),
    )


def _tracking_figure(pos, i_ref, i_fb, title: str) -> go.Figure:
    """Fig. 7.9: feedback minus reference, % of the reference's peak."""
    peak = float(np.max(np.abs(i_ref))) or 1.0
    err = 100.0 * (i_fb - i_ref) / peak
    return figure(
        [
            _along(
                pos,
                err[..., p].reshape(-1),
                f"i_{ph} feedback − reference",
                "error",
                "% of peak",
                colour=PHASE_COLOURS[p],
            )
            for p, ph in enumerate(PHASES)
        ],
        title=f"Current tracking error in % of the reference's peak ({peak:.3g} A), "
        f"{title} (fig. 7.9)",
        x=POS_TITLE,
        y=axis_title("tracking error", "% of i_ref peak"),
    )


def _spectrum_figure(avg_meas, avg_true, pole_pairs: int, orders: str, title: str) -> go.Figure:
    """The revolution-averaged torques' harmonics in ``orders`` (cf. figs C.10, C.11)."""
    unit = f"{orders} order"
    o, a_m = spectrum(avg_meas, pole_pairs, orders=orders)
    _, a_t = spectrum(avg_true, pole_pairs, orders=orders)
    top = SPECTRUM_ORDERS if orders == "electrical" else SPECTRUM_ORDERS * pole_pairs
    sel = slice(1, min(top + 1, o.size))
    spec = {"x_label": "order", "x_unit": unit, "y_label": "amplitude", "y_unit": "Nm"}
    return figure(
        [
            bars(o[sel], a_m[sel], "measured torque", **spec, marker_color="#d62728"),
            bars(o[sel], a_t[sel], "true torque", **spec, marker_color="#1f77b4"),
        ],
        title=f"Torque harmonics in {orders} orders (revolution average), {title} "
        "(cf. figs C.10, C.11)",
        x=axis_title("harmonic order", unit),
        y=axis_title("peak amplitude", "Nm"),
        barmode="group",
    )


def _speed_figure(pos, omega: np.ndarray, title: str) -> go.Figure:
    """§6.5: the true shaft speed against encoder position."""
    return figure(
        [_along(pos, omega / (2 * np.pi), "true speed", "speed", "Hz", colour="#444")],
        title=f"Shaft speed against encoder position, {title} (§6.5)",
        x=POS_TITLE,
        y=axis_title("speed", "Hz"),
    )


def _metric_rows(metrics: Mapping[str, Any], revs: int) -> list[list[Any]]:
    pct = f"% of T_max = {T_MAX_RIG:g} Nm"
    return [
        ["pulsating torque, measured", metrics.get("pulsating_pct"), pct],
        ["pulsating torque, true", metrics.get("pulsating_pct_true"), pct],
        ["RMS current", metrics.get("rms_current"), "A"],
        ["tracking error", metrics.get("tracking_error_pct"), "% of peak"],
        ["mean speed", metrics.get("f_hz_mean"), "Hz"],
        ["torque set-point", metrics.get("tau_ref"), "Nm"],
        ["set speed", metrics.get("f_hz_set"), "Hz"],
        ["largest duty (state average)", metrics.get("duty_max_state"), ""],
        ["largest duty (PWM period)", metrics.get("duty_max"), ""],
        ["brake strength", metrics.get("brake_strength"), ""],
        ["revolutions", revs, "rev"],
    ]


def run_figures(
    arrays: Mapping[str, Any],
    metrics: Mapping[str, Any],
    *,
    pole_pairs: int,
    title: str = "rig run",
) -> FigureSet:
    """Measured and true torque, currents, tracking error and torque spectra of a rig run.

    Parameters
    ----------
    arrays : mapping
        The run's logs (see the module docstring).
    metrics : mapping
        Its scalar metrics (``pulsating_pct``, ``rms_current``, ...).
    pole_pairs : int
        Of the motor the run was on.
    title : str
        What the run is (``"TDM at 3 Nm, 1 Hz"``), for the titles.
    """
    revs, n = _check(arrays)
    tau_meas = np.asarray(arrays["tau_meas"], dtype=float)
    tau_true = np.asarray(arrays["tau_true"], dtype=float)
    i_ref, i_fb, i_true = (np.asarray(arrays[k], dtype=float) for k in ("i_ref", "i_fb", "i_true"))
    pos = np.arange(revs * n) / n  # encoder position in revolutions
    fs = FigureSet()
    fs.add("torque", "§6.5, fig. 7.23", _torque_figure(pos, tau_meas, tau_true, title))
    fs.add("currents", "fig. 7.8", _currents_figure(pos, i_ref, i_fb, i_true, title))
    fs.add("tracking", "fig. 7.9", _tracking_figure(pos, i_ref, i_fb, title))
    avg_meas, avg_true = tau_meas.mean(axis=0), tau_true.mean(axis=0)
    for orders in ("electrical", "mechanical"):
        fig = _spectrum_figure(avg_meas, avg_true, pole_pairs, orders, title)
        fs.add(f"spectrum_{orders}", "figs C.10, C.11", fig)
    if "omega" in arrays:
        omega = np.asarray(arrays["omega"], dtype=float).reshape(-1)
        fs.add("speed", "§6.5", _speed_figure(pos, omega, title))
    fs.table(
        "metrics",
        f"Rig run metrics, {title}",
        "§6.5, figs 7.8, 7.9, 7.23",
        ["quantity", "value", "unit"],
        _metric_rows(metrics, revs),
    )
    return fs


def run_label(params: Mapping[str, Any]) -> str:
    """``TDM* at 3 Nm, 1 Hz`` from a rig job's parameters."""
    from .explorer import label

    m = label(str(params.get("method", "?")), bool(params.get("star")))
    tau, f = params.get("tau_ref"), params.get("f_hz")
    if isinstance(tau, int | float) and isinstance(f, int | float):
        return f"{m} at {tau:g} Nm, {f:g} Hz"
    return m


def job_figures(job: StoredJob) -> FigureSet:
    """A ``rig`` job's figures: its logs (the five of :data:`RIG_ARRAYS` required, the
    speed where stored), its metrics and its motor's pole pairs."""
    arrays = job.arrays((*RIG_ARRAYS, "omega"), required=RIG_ARRAYS)
    metrics = job.metrics()
    P = job.pole_pairs()
    return run_figures(
        arrays, metrics, pole_pairs=P, title=f"job {job.id}, {run_label(job.params)}"
    )


def compare_item(job: StoredJob) -> dict[str, Any]:
    """A rig run in the Compare view (:mod:`.compare`'s item): its metrics and its logs'
    measured and true torque and reference current, where stored."""
    item: dict[str, Any] = {
        "label": f"job {job.id} ({run_label(job.params)})",
        "kind": "rig",
        "metrics": job.metrics(),
    }
    runs = job.arrays(("tau_meas", "tau_true", "i_ref"))
    if "tau_meas" in runs:
        item["runs"] = runs
    return item
