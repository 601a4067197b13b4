"""Motor page: back EMF and cogging of a motor's tables against electrical and mechanical
angle, and their spectra (§2.1.2, figs 7.3, 7.10, 7.12, 7.13, 7.16).

The input is what ``GET /motors/{id}/table`` returns: the pole pairs ``P``, the normalised
back EMF ``K`` (n_enc, 3) in V·s/rad (eq. 2.2) and the cogging torque ``tau_cog`` (n_enc,)
in Nm (eq. 2.3), indexed by mechanical encoder state.
"""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go

from ripplelab.sim.evaluate import spectrum

from ._common import (
    PHASE_COLOURS,
    PHASES,
    FigureSet,
    angle_deg,
    axis_title,
    bars,
    figure,
    line,
    log_axis,
    orders_axis,
)

SPECTRUM_ORDERS = 50
"""Highest harmonic order drawn in the spectra."""


XM = ("mechanical angle", "deg")
XE = ("electrical angle", "deg")
EMF = ("k", "V·s/rad")


def _phase_lines(theta: np.ndarray, K: np.ndarray, x: tuple[str, str]) -> list[dict]:
    """The back EMF of each phase against ``theta``."""
    return [
        line(
            theta,
            K[:, p],
            f"k_{ph}",
            x_label=x[0],
            x_unit=x[1],
            y_label=EMF[0],
            y_unit=EMF[1],
            colour=PHASE_COLOURS[p],
        )
        for p, ph in enumerate(PHASES)
    ]


def _emf_figures(fs: FigureSet, K: np.ndarray, P: int, name: str) -> None:
    """Fig. 7.3: the back EMF over the first electrical and over one mechanical
    revolution."""
    n = K.shape[0]
    n_e = n // P
    for key, theta, k, x, span in (
        ("emf_electrical", angle_deg(n_e), K[:n_e], XE, "first electrical revolution"),
        ("emf_mechanical", angle_deg(n), K, XM, "one mechanical revolution"),
    ):
        fs.add(
            key,
            "fig. 7.3",
            figure(
                _phase_lines(theta, k, x),
                title=f"Normalised back EMF per phase, {span}, {name} (cf. fig. 7.3)",
                x=axis_title(*x),
                y=axis_title("normalised back EMF k_p", EMF[1]),
            ),
        )


def _cogging_figures(fs: FigureSet, tau_cog: np.ndarray, P: int, name: str) -> None:
    """Figs 7.12, 7.13: the cogging over a mechanical revolution and over each
    electrical one."""
    n = tau_cog.size
    n_e = n // P
    cog = {"y_label": "cogging", "y_unit": "Nm"}
    fs.add(
        "cogging_mechanical",
        "fig. 7.12",
        figure(
            [
                line(
                    angle_deg(n),
                    tau_cog,
                    "tau_cog",
                    x_label=XM[0],
                    x_unit=XM[1],
                    **cog,
                    colour="#444",
                )
            ],
            title=f"Cogging torque, one mechanical revolution, {name} (cf. fig. 7.12)",
            x=axis_title(*XM),
            y=axis_title("cogging torque", "Nm"),
        ),
    )
    fs.add(
        "cogging_electrical",
        "fig. 7.13",
        figure(
            [
                line(
                    angle_deg(n_e),
                    tau_cog[r * n_e : (r + 1) * n_e],
                    f"electrical revolution {r + 1}",
                    x_label=XE[0],
                    x_unit=XE[1],
                    **cog,
                )
                for r in range(P)
            ],
            title=f"Cogging torque over each electrical revolution, {name} (cf. fig. 7.13)",
            x=axis_title(*XE),
            y=axis_title("cogging torque", "Nm"),
        ),
    )


def _emf_spectrum(order, amp, orders: str, name: str) -> go.Figure:
    """Fig. 7.10: the back EMF's harmonics per phase, on a log axis."""
    return figure(
        [
            bars(
                order,
                amp[:, p],
                f"k_{ph}",
                x_label=f"{orders} order",
                x_unit="",
                y_label="amplitude",
                y_unit="V·s/rad",
                marker_color=PHASE_COLOURS[p],
            )
            for p, ph in enumerate(PHASES)
        ],
        title=f"Back-EMF harmonics in {orders} orders, {name} (cf. fig. 7.10)",
        x=axis_title(f"{orders} harmonic order", f"× {orders} frequency"),
        y=axis_title("peak amplitude", "V·s/rad"),
        yaxis=log_axis(amp),
        xaxis=orders_axis(order, amp),
        barmode="group",
    )


def _cogging_spectrum(order, amp, orders: str, name: str) -> go.Figure:
    """Fig. 7.16: the cogging's harmonics."""
    return figure(
        [
            bars(
                order,
                amp,
                "tau_cog",
                x_label=f"{orders} order",
                x_unit="",
                y_label="amplitude",
                y_unit="Nm",
                marker_color="#444",
            )
        ],
        title=f"Cogging harmonics in {orders} orders, {name} (cf. fig. 7.16)",
        x=axis_title(f"{orders} harmonic order", f"× {orders} frequency"),
        y=axis_title("peak amplitude", "Nm"),
        xaxis=orders_axis(order, amp, floor=1e-3),
    )


def _spectra(K: np.ndarray, tau_cog: np.ndarray, P: int) -> dict[str, tuple]:
    """The drawn orders and amplitudes of the back EMF and the cogging, electrical and
    mechanical (up to :data:`SPECTRUM_ORDERS` electrical orders)."""
    order_e, amp_k = spectrum(K, P, orders="electrical")
    _, amp_ce = spectrum(tau_cog, P, orders="electrical")
    order_m, amp_cm = spectrum(tau_cog, P, orders="mechanical")
    _, amp_km = spectrum(K, P, orders="mechanical")
    ke = slice(1, min(SPECTRUM_ORDERS + 1, order_e.size))
    km = slice(1, min(SPECTRUM_ORDERS * P + 1, order_m.size))
    return {
        "emf_electrical": (order_e[ke], amp_k[ke]),
        "emf_mechanical": (order_m[km], amp_km[km]),
        "cogging_electrical": (order_e[ke], amp_ce[ke]),
        "cogging_mechanical": (order_m[km], amp_cm[km]),
        "fundamental": amp_k[1, 0] if amp_k.shape[0] > 1 else None,
    }


def _spectrum_figures(fs: FigureSet, sp: dict[str, tuple], name: str) -> None:
    fs.add("emf_spectrum", "fig. 7.10", _emf_spectrum(*sp["emf_electrical"], "electrical", name))
    fs.add(
        "emf_spectrum_mechanical",
        "fig. 7.10",
        _emf_spectrum(*sp["emf_mechanical"], "mechanical", name),
    )
    fs.add(
        "cogging_spectrum",
        "fig. 7.16",
        _cogging_spectrum(*sp["cogging_electrical"], "electrical", name),
    )
    fs.add(
        "cogging_spectrum_mechanical",
        "fig. 7.16",
        _cogging_spectrum(*sp["cogging_mechanical"], "mechanical", name),
    )


def motor_figures(P: int, K: np.ndarray, tau_cog: np.ndarray, *, name: str = "motor") -> FigureSet:
    """Back EMF per phase and cogging against electrical and mechanical angle, and their
    spectra in electrical and mechanical orders.

    Parameters
    ----------
    P : int
        Pole pairs (eq. 2.4: ``theta_e = P theta``).
    K : ndarray, shape (n_enc, 3)
        Normalised back EMF (V·s/rad).
    tau_cog : ndarray, shape (n_enc,)
        Cogging torque (Nm).
    name : str
        The motor's name, for the titles.
    """
    K = np.asarray(K, dtype=float)
    tau_cog = np.asarray(tau_cog, dtype=float)
    n = K.shape[0]
    if K.ndim != 2 or K.shape[1] != 3 or tau_cog.shape != (n,):
        raise ValueError(
            f"K must be (n_enc, 3) and tau_cog (n_enc,), got {K.shape}, {tau_cog.shape}"
        )
    if P < 1 or n % P:
        raise ValueError(f"pole pairs {P} must divide the {n} encoder states")
    fs = FigureSet()
    _emf_figures(fs, K, P, name)
    _cogging_figures(fs, tau_cog, P, name)
    sp = _spectra(K, tau_cog, P)
    _spectrum_figures(fs, sp, name)
    fundamental = sp["fundamental"]
    fs.table(
        "motor",
        f"Motor {name}",
        "§2.1.2",
        ["quantity", "value", "unit"],
        [
            ["pole pairs P", int(P), ""],
            ["encoder states", int(n), ""],
            ["peak back EMF, phase a", float(np.max(np.abs(K[:, 0]))), "V·s/rad"],
            [
                "back-EMF fundamental, phase a",
                None if fundamental is None else float(fundamental),
                "V·s/rad",
            ],
            ["cogging RMS", float(np.sqrt(np.mean(tau_cog**2))), "Nm"],
            ["cogging peak", float(np.max(np.abs(tau_cog))), "Nm"],
        ],
    )
    return fs
