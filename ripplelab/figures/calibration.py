"""Calibration page: a PTD calibration's alpha, beta, epsilon and cogging estimate, and —
where the result carries them — the system transfer function H1 (figs 7.17, 7.18), the
cogging per set-point (figs 7.21, 7.22) and the decoupled torque (figs 7.19, 7.20).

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

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ripplelab.sim.evaluate import spectrum

from ._common import PHASES, FigureSet, axis_title, bars, figure, line
from .campaign import cogging_runs_figures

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
    alpha = [float(a) for a in calibration.get("alpha") or []]
    beta = [float(b) for b in calibration.get("beta") or []]
    eps = calibration.get("epsilon")
    metrics = dict(calibration.get("metrics") or {})
    fs = FigureSet()
    # a dynamic sensor's alpha and beta are referred to it (eqs 5.1-5.2); the calibration
    # file and every export hand them on divided by epsilon (eq. 5.24, compensate's
    # true_units): both are shown, so that a value copied from here is the file's
    true_units = eps is not None and eps > 0 and metrics.get("sensor", "dynamic") == "dynamic"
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

    tau_cog = np.asarray(arrays["tau_cog"], dtype=float)
    n = tau_cog.size
    theta = np.arange(n) * (360.0 / n)
    runs = arrays.get("cogging_runs")
    if runs is not None:
        fs.extend(
            cogging_runs_figures(
                np.asarray(runs, dtype=float), labels=list(run_labels or []), estimate=tau_cog
            )
        )
    else:
        fs.add(
            "cogging",
            "fig. 7.21",
            figure(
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
                title=f"Cogging torque estimate of the calibration, {name} (eq. 5.3, fig. 7.21)",
                x=axis_title("mechanical angle", "deg"),
                y=axis_title("cogging torque", "Nm"),
            ),
        )

    if "gain_order" in arrays:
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
            fs.add(
                f"{key}_magnitude",
                ref,
                figure(
                    [
                        line(
                            order[sel],
                            np.abs(H[sel]),
                            "|H1|",
                            x_label="order",
                            x_unit="mechanical",
                            y_label="|H1|",
                            y_unit="Nm/Nm",
                            mode="markers",
                            colour="#1f77b4",
                        )
                    ],
                    title=f"System transfer function magnitude, {what} ({ref})",
                    x=axis_title("harmonic", "mechanical order"),
                    y=axis_title("|H1| = |tau_meas / tau_em|", "Nm/Nm"),
                    height=300,
                ),
            )
            fs.add(
                f"{key}_phase",
                ref,
                figure(
                    [
                        line(
                            order[sel],
                            np.degrees(np.angle(H[sel])),
                            "phase of H1",
                            x_label="order",
                            x_unit="mechanical",
                            y_label="phase",
                            y_unit="deg",
                            mode="markers",
                            colour="#ff7f0e",
                        )
                    ],
                    title=f"System transfer function phase, {what} ({ref})",
                    x=axis_title("harmonic", "mechanical order"),
                    y=axis_title("phase of H1", "deg"),
                    height=300,
                ),
            )
            fs.add(
                f"{key}_coherence",
                ref,
                figure(
                    [
                        line(
                            order[sel],
                            coh[sel],
                            "coherence",
                            x_label="order",
                            x_unit="mechanical",
                            y_label="coherence",
                            y_unit="",
                            mode="markers",
                            colour="#2ca02c",
                        )
                    ],
                    title=f"Coherence of commanded and measured torque, {what} (eq. 5.30, {ref})",
                    x=axis_title("harmonic", "mechanical order"),
                    y=axis_title("coherence", "0–1"),
                    height=300,
                ),
            )

    if all(k in arrays for k in ("tau_meas", "z", "rest")):
        tau_meas = np.atleast_2d(np.asarray(arrays["tau_meas"], dtype=float))
        z = np.atleast_2d(np.asarray(arrays["z"], dtype=float))
        rest = np.atleast_2d(np.asarray(arrays["rest"], dtype=float))
        offset = np.asarray(arrays.get("offset", np.zeros(tau_meas.shape[0])), dtype=float)
        k = 0  # one set-point, as fig. 7.19 shows
        lab = (list(run_labels or []) or [f"set-point {j + 1}" for j in range(tau_meas.shape[0])])[
            k
        ]
        em = tau_meas[k] - offset[k] - z[k]  # eq. 5.11: X y
        cog = z[k] - rest[k]
        parts = (
            ("measured torque", tau_meas[k] - offset[k], "#444"),
            ("electromagnetic X y", em, "#1f77b4"),
            ("residual z", z[k], "#d62728"),
            ("cogging part of z", cog, "#2ca02c"),
            ("rest", rest[k], "#9467bd"),
        )
        fs.add(
            "decoupled",
            "fig. 7.19",
            figure(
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
                title=f"Decoupling the pulsating torque at {lab} (time domain, fig. 7.19)",
                x=axis_title("mechanical angle", "deg"),
                y=axis_title(
                    "torque, average removed (dynamic sensor)"
                    if metrics.get("sensor", "dynamic") == "dynamic"
                    else "torque",
                    "Nm",
                ),
            ),
        )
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
        fs.add(
            "decoupled_spectrum",
            "fig. 7.20",
            figure(
                traces,
                title=f"Decoupling the pulsating torque at {lab} (frequency domain, fig. 7.20)",
                x=axis_title("harmonic", "electrical order"),
                y=axis_title("peak amplitude", "Nm"),
                barmode="group",
            ),
        )
    return fs
