"""Calibration page: a PTD calibration's alpha, beta, epsilon and cogging estimate, and —
where the result carries them — the system transfer function H1 (figs 7.17, 7.18), the
cogging per set-point (figs 7.21, 7.22) and the decoupled torque (figs 7.19, 7.20).

The first chart is the cogging estimate alone (eq. 5.3), the table every export carries,
whose CSV is that table; the estimate per set-point (fig. 7.21, the estimate dashed over
them) and their deviation (fig. 7.22) follow.

Inputs: the calibration (``GET /calibrations/{id}``: ``alpha``, ``beta`` (A), ``epsilon``,
``metrics``) and arrays by name, each optional except ``tau_cog``:

- ``tau_cog`` (n_enc,) Nm: the cogging estimate (eq. 5.3).
- ``cogging_runs`` (n_runs, n_enc) Nm: one cogging estimate per set-point (§5.2.2).
- ``gain_order``, ``gain_H_real``, ``gain_H_imag``, ``gain_coherence`` (n_orders,) and
  ``gain_kept``, ``gain_powered`` (bool): the H1 estimate of eq. 5.29 and the coherence of
  eq. 5.30 at every mechanical order, which orders gave epsilon and which carried injected
  torque (§5.4, §7.5.1).
- ``tau_meas``, ``z``, ``rest`` (n_runs, n_enc) Nm and ``offset`` (n_runs,) Nm: the
  decoupled series (eq. 5.11: ``z = tau_meas - X y - offset``).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import plotly.graph_objects as go

from ripplelab.sim.evaluate import spectrum

from ._common import PHASES, FigureSet, axis_title, bars, figure, line
from .calibration_arrays import CALIBRATION_ARRAYS
from .cogging import cogging_runs_figures
from .stored import StoredJob

SUMMARY_ROWS = (
    ("sensor", "torque sensor", ""),
    ("model", "cogging model", ""),
    ("epsilon_source", "epsilon from", ""),
    ("cogging_rms", "cogging estimate RMS", "Nm"),
    ("cogging_peak", "cogging estimate peak", "Nm"),
    ("residual_rms", "residual after the cogging estimate, RMS", "Nm"),
    ("rest_rms", "'rest' outside the cogging orders, RMS", "Nm"),
    ("cogging_spread_pct", "cogging spread between set-points", "% of peak"),
    ("rank", "rank of the design matrix", ""),
    ("condition", "condition number", ""),
    # the system-gain estimate's summary (§5.4, figs 7.17, 7.18), where stored
    ("gain_orders_kept", "H1: mechanical orders that gave epsilon", ""),
    ("gain_magnitude_spread", "H1: spread (std) of |H1| over those orders", "Nm/Nm"),
    ("gain_max_abs_phase_deg", "H1: largest |phase| over those orders", "deg"),
    ("gain_min_coherence", "H1: smallest coherence over those orders (eq. 5.30)", ""),
)


H1_CHARTS = (
    # key, trace name, its y label and unit, colour, the chart's title and y axis
    (
        "magnitude",
        "|H1|",
        "|H1|",
        "Nm/Nm",
        "#1f77b4",
        "System transfer function magnitude, {what} ({ref})",
        axis_title("|H1| = |tau_meas / tau_em|", "Nm/Nm"),
    ),
    (
        "phase",
        "phase of H1",
        "phase",
        "deg",
        "#ff7f0e",
        "System transfer function phase, {what} ({ref})",
        axis_title("phase of H1", "deg"),
    ),
    (
        "coherence",
        "coherence",
        "coherence",
        "",
        "#2ca02c",
        "Coherence of commanded and measured torque, {what} (eq. 5.30, {ref})",
        axis_title("coherence", "0–1"),
    ),
)
"""The three charts of H1 over a set of orders (figs 7.17, 7.18)."""


def _true_units(eps: Any, metrics: Mapping[str, Any]) -> bool:
    """A dynamic sensor's alpha and beta are referred to it (eqs 5.1-5.2); the calibration
    file and every export hand them on divided by epsilon (eq. 5.24, compensate's
    true_units): both are shown, so that a value copied from here is the file's."""
    return eps is not None and eps > 0 and metrics.get("sensor", "dynamic") == "dynamic"


def _alpha_beta_table(fs: FigureSet, calibration: Mapping[str, Any], name: str) -> None:
    """alpha and beta per phase (eqs 5.1, 5.2), and divided by epsilon where they are
    referred to a dynamic sensor."""
    alpha = [float(a) for a in calibration.get("alpha") or []]
    beta = [float(b) for b in calibration.get("beta") or []]
    eps = calibration.get("epsilon")
    true_units = _true_units(eps, dict(calibration.get("metrics") or {}))
    rows = []
    for p, ph in enumerate(PHASES):
        a = alpha[p] if p < len(alpha) else None
        b = beta[p] if p < len(beta) else None
        row = [ph, a, b]
        if true_units:
            row += [None if a is None else a / eps, None if b is None else b / eps]
        rows.append(row)
    columns = ["phase", "alpha", "beta (A)"]
    if true_units:
        columns = [
            "phase",
            "alpha, referred to the sensor",
            "beta (A), referred to the sensor",
            "alpha / epsilon (file, exports)",
            "beta / epsilon (A, file, exports)",
        ]
    fs.table(
        "alpha_beta",
        f"Current scaling alpha and offset beta per phase (eqs 5.1, 5.2), epsilon = "
        f"{'–' if eps is None else f'{eps:.4f}'} (eq. 5.24), {name}",
        "eqs 5.1, 5.2, 5.24, Table 7.1",
        columns,
        rows,
    )


def _summary_table(fs: FigureSet, eps: Any, metrics: Mapping[str, Any], name: str) -> None:
    """The decoupling's summary (§5.2, §7.5.2): the rows the metrics carry."""
    srows = [
        [label, metrics[k], unit] for k, label, unit in SUMMARY_ROWS if metrics.get(k) is not None
    ]
    if eps is not None:
        srows.insert(0, ["system gain epsilon", eps, ""])
    fs.table(
        "summary",
        f"Decoupling summary, {name} (§5.2, §7.5.2)",
        "§5.2, §7.5.2",
        ["quantity", "value", "unit"],
        srows,
    )


def _cogging_figure(theta: np.ndarray, tau_cog: np.ndarray, name: str, cite: str) -> go.Figure:
    """The cogging estimate alone (eq. 5.3): the first chart of every calibration, and its
    fig. 7.21 when it has no cogging per set-point (``cite``: the thesis's, in the title)."""
    return figure(
        [
            line(
                theta,
                tau_cog,
                "cogging estimate tau_cog*",
                x_label="mechanical angle",
                x_unit="deg",
                y_label="cogging",
                y_unit="Nm",
                colour="#000",
            )
        ],
        title=f"Cogging torque estimate of the calibration, {name} ({cite})",
        x=axis_title("mechanical angle", "deg"),
        y=axis_title("cogging torque", "Nm"),
    )


def _h1_chart(chart: tuple, title: str, order, y) -> go.Figure:
    """One of :data:`H1_CHARTS` at ``order``."""
    _, name, y_label, y_unit, colour, _, y_title = chart
    trace = line(
        order,
        y,
        name,
        x_label="order",
        x_unit="mechanical",
        y_label=y_label,
        y_unit=y_unit,
        mode="markers",
        colour=colour,
    )
    return figure(
        [trace], title=title, x=axis_title("harmonic", "mechanical order"), y=y_title, height=300
    )


def _h1_set(fs: FigureSet, key: str, ref: str, what: str, order, values) -> None:
    """Magnitude, phase and coherence of H1 at ``order`` (``values``: each chart's y),
    each built when asked for."""
    for chart, y in zip(H1_CHARTS, values, strict=True):
        title = chart[5].format(what=what, ref=ref)
        build = functools.partial(_h1_chart, chart, title, order, y)
        fs.add_lazy(f"{key}_{chart[0]}", ref, build, title=title, height=300)


def _h1_figures(fs: FigureSet, arrays: Mapping[str, Any], pole_pairs: int | None) -> None:
    """Figs 7.17 (every order with commanded torque) and 7.18 (the orders kept)."""
    order = np.asarray(arrays["gain_order"])
    H = np.asarray(arrays["gain_H_real"], dtype=float) + 1j * np.asarray(
        arrays["gain_H_imag"], dtype=float
    )
    coh = np.asarray(arrays["gain_coherence"], dtype=float)
    kept = np.asarray(arrays.get("gain_kept", np.ones(order.size, bool)), dtype=bool)
    powered = np.asarray(arrays.get("gain_powered", np.isfinite(H)), dtype=bool)
    # fig. 7.17 spans the injected range: the orders that carry commanded torque up to
    # the highest one that gave epsilon (above it the coherence of eq. 5.30 says the
    # measured torque there is not the commanded one's response)
    top = int(order[kept].max()) if np.any(kept) else int(order.max())
    upto = order <= top + int(pole_pairs or 1)
    for key, sel, ref, what in (
        (
            "h1_all",
            powered & np.isfinite(H) & upto,
            "fig. 7.17",
            f"every order with commanded torque up to {top + int(pole_pairs or 1)}",
        ),
        ("h1_kept", kept, "fig. 7.18", "orders kept (no multiple of the pole pairs)"),
    ):
        values = (np.abs(H[sel]), np.degrees(np.angle(H[sel])), coh[sel])
        _h1_set(fs, key, ref, what, order[sel], values)


DECOUPLED_TITLE = "Decoupling the pulsating torque at {lab} (time domain, fig. 7.19)"
SPECTRUM_TITLE = "Decoupling the pulsating torque at {lab} (frequency domain, fig. 7.20)"


def _decoupled_parts(arrays: Mapping[str, Any], run_labels: Sequence[str] | None):
    """The first set-point's label (fig. 7.19 shows one) and its torque split by eq. 5.11
    as (name, series Nm, colour)."""
    tau_meas = np.atleast_2d(np.asarray(arrays["tau_meas"], dtype=float))
    z = np.atleast_2d(np.asarray(arrays["z"], dtype=float))
    rest = np.atleast_2d(np.asarray(arrays["rest"], dtype=float))
    offset = np.asarray(arrays.get("offset", np.zeros(tau_meas.shape[0])), dtype=float)
    k = 0  # one set-point, as fig. 7.19 shows
    labels = list(run_labels or []) or [f"set-point {j + 1}" for j in range(tau_meas.shape[0])]
    em = tau_meas[k] - offset[k] - z[k]  # eq. 5.11: X y
    cog = z[k] - rest[k]
    parts = (
        ("measured torque", tau_meas[k] - offset[k], "#444"),
        ("electromagnetic X y", em, "#1f77b4"),
        ("residual z", z[k], "#d62728"),
        ("cogging part of z", cog, "#2ca02c"),
        ("rest", rest[k], "#9467bd"),
    )
    return labels[k], parts


def _decoupled_time(theta: np.ndarray, parts, lab: str, dynamic: bool) -> go.Figure:
    """Fig. 7.19: the parts of the pulsating torque against the mechanical angle."""
    return figure(
        [
            line(
                theta,
                y,
                w,
                x_label="mechanical angle",
                x_unit="deg",
                y_label="torque",
                y_unit="Nm",
                colour=c,
            )
            for w, y, c in parts
        ],
        title=DECOUPLED_TITLE.format(lab=lab),
        x=axis_title("mechanical angle", "deg"),
        y=axis_title("torque, average removed (dynamic sensor)" if dynamic else "torque", "Nm"),
    )


def _decoupled_spectrum(parts, lab: str, pole_pairs: int | None) -> go.Figure:
    """Fig. 7.20: the parts' spectra in electrical orders (up to the 40th)."""
    P = int(pole_pairs or 1)
    traces = []
    for w, y, c in parts:
        o, a = spectrum(y, P, orders="electrical")
        sel = slice(1, min(41, o.size))
        traces.append(
            bars(
                o[sel],
                a[sel],
                w,
                x_label="order",
                x_unit="electrical",
                y_label="amplitude",
                y_unit="Nm",
                marker_color=c,
            )
        )
    return figure(
        traces,
        title=SPECTRUM_TITLE.format(lab=lab),
        x=axis_title("harmonic", "electrical order"),
        y=axis_title("peak amplitude", "Nm"),
        barmode="group",
    )


def calibration_figures(
    calibration: Mapping[str, Any],
    arrays: Mapping[str, Any],
    *,
    pole_pairs: int | None = None,
    run_labels: Sequence[str] | None = None,
    name: str = "calibration",
) -> FigureSet:
    """The calibration's tables and every figure its arrays allow (module docstring).

    Parameters
    ----------
    calibration : mapping
        ``alpha`` (3,), ``beta`` (3,) A, ``epsilon``, and optionally ``metrics`` (the
        decoupling's summary).
    arrays : mapping
        Arrays by name (module docstring); ``tau_cog`` is required.
    pole_pairs : int, optional
        For the electrical orders of the decoupled torque's spectrum.
    run_labels : sequence of str, optional
        One label per set-point (run).
    name : str
        The calibration's name, for the titles.
    """
    if "tau_cog" not in arrays:
        raise ValueError("a calibration needs its cogging estimate (tau_cog)")
    metrics = dict(calibration.get("metrics") or {})
    fs = FigureSet()
    _alpha_beta_table(fs, calibration, name)
    _summary_table(fs, calibration.get("epsilon"), metrics, name)
    tau_cog = np.asarray(arrays["tau_cog"], dtype=float)
    theta = np.arange(tau_cog.size) * (360.0 / tau_cog.size)
    runs = arrays.get("cogging_runs")
    # the thesis's fig. 7.21 is the estimate per set-point when there is one
    thesis = "eq. 5.3" if runs is not None else "fig. 7.21"
    cite = thesis if runs is not None else "eq. 5.3, fig. 7.21"
    fs.add("cogging", thesis, _cogging_figure(theta, tau_cog, name, cite))
    if runs is not None:
        runs = np.asarray(runs, dtype=float)
        fs.extend(cogging_runs_figures(runs, labels=list(run_labels or []), estimate=tau_cog))
    if "gain_order" in arrays:
        _h1_figures(fs, arrays, pole_pairs)
    if all(k in arrays for k in ("tau_meas", "z", "rest")):
        lab, parts = _decoupled_parts(arrays, run_labels)
        dynamic = metrics.get("sensor", "dynamic") == "dynamic"
        fs.add_lazy(
            "decoupled",
            "fig. 7.19",
            functools.partial(_decoupled_time, theta, parts, lab, dynamic),
            title=DECOUPLED_TITLE.format(lab=lab),
            height=420,
        )
        fs.add_lazy(
            "decoupled_spectrum",
            "fig. 7.20",
            functools.partial(_decoupled_spectrum, parts, lab, pole_pairs),
            title=SPECTRUM_TITLE.format(lab=lab),
            height=420,
        )
    return fs


def log_run_labels(runs: Sequence[Any]) -> list[str]:
    """An uploaded log's run names (its ``run`` column) as the figures' set-point labels:
    ``run 1``, ``run tdm-3Nm``."""
    return [f"run {r}" for r in runs]


def job_figures(job: StoredJob) -> FigureSet:
    """A ``calibration`` job's figures: its summary (alpha, beta, epsilon, the decoupling's
    metrics), its cogging estimate (required) and what else it stores of figs 7.17–7.22."""
    s = job.summary()
    arrays = job.arrays(("tau_cog", "cogging_runs", *CALIBRATION_ARRAYS), required=("tau_cog",))
    return calibration_figures(
        {"alpha": s.get("alpha"), "beta": s.get("beta"), "epsilon": s.get("epsilon"), "metrics": s},
        arrays,
        pole_pairs=s.get("P"),
        run_labels=log_run_labels(s.get("runs") or []),
        name=str(job.params.get("name") or f"job {job.id}"),
    )


def compare_item(job: StoredJob) -> dict[str, Any]:
    """A ``calibration`` job in the Compare view (:mod:`.compare`'s item): its metrics and,
    where stored, its cogging estimate."""
    item: dict[str, Any] = {
        "label": f"job {job.id} (calibration)",
        "kind": "calibration",
        "metrics": job.metrics(),
    }
    cogging = job.arrays(("tau_cog",))
    if "tau_cog" in cogging:
        item["cogging"] = cogging["tau_cog"]
    return item


def calibration_compare_item(
    label: str, calibration: Mapping[str, Any], tau_cog: np.ndarray
) -> dict[str, Any]:
    """A stored calibration in the Compare view (:mod:`.compare`'s item), from what
    :func:`calibration_figures` takes: its numeric metrics, its cogging estimate, alpha,
    beta and epsilon (Table 7.1's row)."""
    metrics = calibration.get("metrics") or {}
    return {
        "label": label,
        "kind": "calibration",
        "metrics": {
            k: v
            for k, v in metrics.items()
            if isinstance(v, int | float) and not isinstance(v, bool)
        },
        "cogging": tau_cog,
        "alpha": list(calibration.get("alpha") or []),
        "beta": list(calibration.get("beta") or []),
        "epsilon": calibration.get("epsilon"),
    }
