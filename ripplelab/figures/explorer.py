"""Method explorer: a method's per-phase reference current and the torque it gives on the
motor, in one chart of two panels as figs 4.1 and 4.2 show them (and fig. 4.6's star
constraint), methods overlaid, and their metrics (Tables 4.1, 4.2).

The input is what ``POST /waveforms`` returns: the current table ``I_ref`` (n_enc, 3) in A
and the torque of eq. 2.3 ``tau`` (n_enc,) in Nm, indexed by mechanical encoder state, and
the scalar metrics of :class:`sim.evaluate.Waveform`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import plotly.graph_objects as go

from ._common import METHOD_COLOURS, PHASES, FigureSet, angle_deg, axis_title, figure, line

DASHES = ("solid", "dash", "dot")
METRIC_COLUMNS = (
    ("tau_mean", "mean torque (Nm)"),
    ("pulsating_pct", "pulsating torque (% of full scale)"),
    ("pulsating_rms", "pulsating torque (Nm RMS)"),
    ("full_scale", "full scale (Nm)"),
    ("rms_current", "RMS current (A)"),
    ("increase_over_mcm_pct", "current increase over MCM (%)"),
    ("increase_over_sin_pct", "current increase over SIN (%)"),
)


STARRED = ("FDM", "TDM")
"""Methods whose star constraint is a choice (fig. 7.23's labels); SIN, MCM and PLM have
no zero-sequence current either way."""


def label(method: str, star: bool) -> str:
    """The thesis's label: ``TDM``, or ``TDM*`` with the star constraint."""
    m = method.upper().rstrip("*")
    return m + ("*" if star and m in STARRED else "")


def _arrays(w: Mapping[str, Any], n: int | None) -> tuple[np.ndarray, np.ndarray]:
    """A waveform's current table and torque, checked against the first one's states."""
    I = np.asarray(w["I_ref"], dtype=float)
    tau = np.asarray(w["tau"], dtype=float)
    if I.ndim != 2 or I.shape[1] != 3 or tau.shape != (I.shape[0],):
        raise ValueError(f"I_ref must be (n_enc, 3) and tau (n_enc,), got {I.shape}")
    if n is not None and I.shape[0] != n:
        raise ValueError("overlaid waveforms must have the same encoder states")
    return I, tau


def _traces(lab: str, theta: np.ndarray, I: np.ndarray, tau: np.ndarray) -> tuple[list, dict]:
    """A method's three phase currents and its torque, in its colour."""
    colour = METHOD_COLOURS.get(lab, None)
    angle = {"x_label": "mechanical angle", "x_unit": "deg", "colour": colour}
    cur = [
        line(
            theta,
            I[:, p],
            f"{lab} i_{ph}",
            **angle,
            y_label="current",
            y_unit="A",
            dash=DASHES[p],
            legendgroup=lab,
        )
        for p, ph in enumerate(PHASES)
    ]
    tor = line(theta, tau, f"{lab} torque", **angle, y_label="torque", y_unit="Nm", legendgroup=lab)
    return cur, tor


CURRENT_DOMAIN, TORQUE_DOMAIN = (0.47, 1.0), (0.0, 0.37)
"""The two panels of the waveform chart, as fractions of its plot height: the phase
currents above, the torque below (figs 4.1, 4.2 stack them the same way)."""
WAVEFORM_HEIGHT = 640


def _waveform_figure(cur, tor, title: str, pole_pairs: int, validate: bool) -> go.Figure:
    """The phase currents and the torque they give, two panels on one mechanical angle
    axis ticked every electrical revolution (a zoom of one is a zoom of both)."""
    xt = axis_title("mechanical angle", "deg")
    electrical = {"tickmode": "linear", "tick0": 0, "dtick": 360.0 / pole_pairs}
    # both y axes and the x axis named linear: plotly need not guess each axis's type from
    # the data at every redraw of the explorer
    return figure(
        [*cur, *({**t, "yaxis": "y2"} for t in tor)],
        title=title,
        x=xt,
        y=axis_title("reference current", "A"),
        height=WAVEFORM_HEIGHT,
        xaxis=dict(
            title={"text": xt + ", ticks every electrical revolution"},
            type="linear",
            anchor="y2",
            **electrical,
        ),
        yaxis={"type": "linear", "domain": list(CURRENT_DOMAIN)},
        yaxis2={
            "title": {"text": axis_title("torque (eq. 2.3)", "Nm")},
            "type": "linear",
            "domain": list(TORQUE_DOMAIN),
            "anchor": "x",
            "gridcolor": "#e5e5e5",
            "zeroline": False,
        },
        validate=validate,
    )


def waveform_figures(
    waveforms: Sequence[Mapping[str, Any]],
    *,
    pole_pairs: int,
    motor_name: str = "motor",
    validate: bool = True,
) -> FigureSet:
    """Per-phase current and torque output of one or more waveforms on the same motor.

    Parameters
    ----------
    waveforms : sequence of mappings
        Each with ``method``, ``star``, ``I_ref`` (n_enc, 3) A, ``tau`` (n_enc,) Nm and
        ``metrics`` (``WaveformPublic``'s fields); the first is the selected method, the
        rest overlays.
    pole_pairs : int
        Of the motor (for the electrical-angle hover).
    motor_name : str
    validate : bool
        Validate the figures' properties (plotly); the API's hot path skips it.
    """
    if not waveforms:
        raise ValueError("no waveform to draw")
    cur, tor, rows = [], [], []
    n = None
    for w in waveforms:
        I, tau = _arrays(w, n)
        n = I.shape[0]
        lab = label(str(w["method"]), bool(w["star"]))
        c, t = _traces(lab, angle_deg(n), I, tau)
        cur += c
        tor.append(t)
        m = w.get("metrics") or {}
        rows.append([lab] + [m.get(k) for k, _ in METRIC_COLUMNS])
    # the angles are uniform: sent as x0, dx (plotly's own form of an evenly spaced x) and
    # not as an array, which halves the payload and plotly's work on the hot path
    for tr in (*cur, *tor):
        del tr["x"]
        tr["x0"], tr["dx"] = 0.0, 360.0 / n
    labels = ", ".join(r[0] for r in rows)
    fs = FigureSet()
    title = f"Current and torque output, {labels} on {motor_name} (figs 4.1, 4.2, 4.6)"
    fig = _waveform_figure(cur, tor, title, pole_pairs, validate)
    fs.add("waveform", "figs 4.1, 4.2, 4.6", fig)
    fs.table(
        "metrics",
        f"Metrics on {motor_name} (Tables 4.1, 4.2)",
        "Tables 4.1, 4.2",
        ["method", *(c for _, c in METRIC_COLUMNS)],
        rows,
    )
    return fs
