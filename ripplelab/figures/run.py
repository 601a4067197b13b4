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

from ripplelab.sim.evaluate import T_MAX_RIG, spectrum

from ._common import PHASE_COLOURS, PHASES, FigureSet, axis_title, bars, figure, line

SPECTRUM_ORDERS = 40
"""Electrical orders drawn in the torque spectrum."""
RIG_ARRAYS = ("tau_meas", "tau_true", "i_ref", "i_fb", "i_true")


def _check(arrays: Mapping[str, Any]) -> tuple[int, int]:
    missing = [k for k in RIG_ARRAYS if k not in arrays]
    if missing:
        raise ValueError(f"a rig run needs the arrays {list(RIG_ARRAYS)}; missing {missing}")
    revs, n = np.shape(arrays["tau_meas"])
    for k in ("i_ref", "i_fb", "i_true"):
        if np.shape(arrays[k]) != (revs, n, 3):
            raise ValueError(f"{k} must have shape (revs, n_enc, 3) = {(revs, n, 3)}")
    return revs, n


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
    xl, xu = "encoder position", "rev"
    xt = axis_title("encoder position", "mechanical revolutions")
    fs = FigureSet()
    fs.add(
        "torque",
        "§6.5, fig. 7.23",
        figure(
            [
                line(
                    pos,
                    tau_meas.reshape(-1),
                    "measured torque (piezo sensor: pulsating part only, datasheet gain)",
                    x_label=xl,
                    x_unit=xu,
                    y_label="torque",
                    y_unit="Nm",
                    colour="#d62728",
                ),
                line(
                    pos,
                    tau_true.reshape(-1),
                    "true motor torque",
                    x_label=xl,
                    x_unit=xu,
                    y_label="torque",
                    y_unit="Nm",
                    colour="#1f77b4",
                ),
            ],
            title=f"Measured and true torque against encoder position, {title} (§6.5)",
            x=xt,
            y=axis_title("torque", "Nm"),
        ),
    )
    cur = []
    for p, ph in enumerate(PHASES):
        for arr, what, dash in (
            (i_ref, "reference", "solid"),
            (i_fb, "feedback", "dash"),
            (i_true, "true", "dot"),
        ):
            cur.append(
                line(
                    pos,
                    arr[..., p].reshape(-1),
                    f"i_{ph} {what}",
                    x_label=xl,
                    x_unit=xu,
                    y_label="current",
                    y_unit="A",
                    colour=PHASE_COLOURS[p],
                    dash=dash,
                    legendgroup=ph,
                )
            )
    fs.add(
        "currents",
        "fig. 7.8",
        figure(
            cur,
            title=f"Reference, feedback and true currents, {title} (fig. 7.8)",
            x=xt,
            y=axis_title("phase current", "A"),
        ),
    )
    peak = float(np.max(np.abs(i_ref))) or 1.0
    err = 100.0 * (i_fb - i_ref) / peak
    fs.add(
        "tracking",
        "fig. 7.9",
        figure(
            [
                line(
                    pos,
                    err[..., p].reshape(-1),
                    f"i_{ph} feedback − reference",
                    x_label=xl,
                    x_unit=xu,
                    y_label="error",
                    y_unit="% of peak",
                    colour=PHASE_COLOURS[p],
                )
                for p, ph in enumerate(PHASES)
            ],
            title=f"Current tracking error in % of the reference's peak ({peak:.3g} A), "
            f"{title} (fig. 7.9)",
            x=xt,
            y=axis_title("tracking error", "% of i_ref peak"),
        ),
    )
    avg_meas, avg_true = tau_meas.mean(axis=0), tau_true.mean(axis=0)
    for orders, key, unit in (
        ("electrical", "spectrum_electrical", "electrical order"),
        ("mechanical", "spectrum_mechanical", "mechanical order"),
    ):
        o, a_m = spectrum(avg_meas, pole_pairs, orders=orders)
        _, a_t = spectrum(avg_true, pole_pairs, orders=orders)
        top = SPECTRUM_ORDERS if orders == "electrical" else SPECTRUM_ORDERS * pole_pairs
        sel = slice(1, min(top + 1, o.size))
        fs.add(
            key,
            "figs C.10, C.11",
            figure(
                [
                    bars(
                        o[sel],
                        a_m[sel],
                        "measured torque",
                        x_label="order",
                        x_unit=unit,
                        y_label="amplitude",
                        y_unit="Nm",
                        marker_color="#d62728",
                    ),
                    bars(
                        o[sel],
                        a_t[sel],
                        "true torque",
                        x_label="order",
                        x_unit=unit,
                        y_label="amplitude",
                        y_unit="Nm",
                        marker_color="#1f77b4",
                    ),
                ],
                title=f"Torque harmonics in {orders} orders (revolution average), {title} "
                "(cf. figs C.10, C.11)",
                x=axis_title("harmonic order", unit),
                y=axis_title("peak amplitude", "Nm"),
                barmode="group",
            ),
        )
    if "omega" in arrays:
        omega = np.asarray(arrays["omega"], dtype=float).reshape(-1)
        fs.add(
            "speed",
            "§6.5",
            figure(
                [
                    line(
                        pos,
                        omega / (2 * np.pi),
                        "true speed",
                        x_label=xl,
                        x_unit=xu,
                        y_label="speed",
                        y_unit="Hz",
                        colour="#444",
                    )
                ],
                title=f"Shaft speed against encoder position, {title} (§6.5)",
                x=xt,
                y=axis_title("speed", "Hz"),
            ),
        )
    rows = [
        [
            "pulsating torque, measured",
            metrics.get("pulsating_pct"),
            f"% of T_max = {T_MAX_RIG:g} Nm",
        ],
        [
            "pulsating torque, true",
            metrics.get("pulsating_pct_true"),
            f"% of T_max = {T_MAX_RIG:g} Nm",
        ],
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
    fs.table(
        "metrics",
        f"Rig run metrics, {title}",
        "§6.5, figs 7.8, 7.9, 7.23",
        ["quantity", "value", "unit"],
        rows,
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
