"""Motor page: back EMF and cogging of a motor's tables against electrical and mechanical
angle, and their spectra (§2.1.2, figs 7.3, 7.10, 7.12, 7.13, 7.16).

The input is what ``GET /motors/{id}/table`` returns: the pole pairs ``P``, the normalised
back EMF ``K`` (n_enc, 3) in V·s/rad (eq. 2.2) and the cogging torque ``tau_cog`` (n_enc,)
in Nm (eq. 2.3), indexed by mechanical encoder state.
"""

from __future__ import annotations

import numpy as np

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
    theta = angle_deg(n)
    n_e = n // P
    theta_e = angle_deg(n_e)
    xm = ("mechanical angle", "deg")
    xe = ("electrical angle", "deg")
    emf = ("k", "V·s/rad")

    fs.add(
        "emf_electrical",
        "fig. 7.3",
        figure(
            [
                line(
                    theta_e,
                    K[:n_e, p],
                    f"k_{ph}",
                    x_label=xe[0],
                    x_unit=xe[1],
                    y_label=emf[0],
                    y_unit=emf[1],
                    colour=PHASE_COLOURS[p],
                )
                for p, ph in enumerate(PHASES)
            ],
            title=f"Normalised back EMF per phase, first electrical revolution, {name} "
            "(cf. fig. 7.3)",
            x=axis_title(*xe),
            y=axis_title("normalised back EMF k_p", emf[1]),
        ),
    )
    fs.add(
        "emf_mechanical",
        "fig. 7.3",
        figure(
            [
                line(
                    theta,
                    K[:, p],
                    f"k_{ph}",
                    x_label=xm[0],
                    x_unit=xm[1],
                    y_label=emf[0],
                    y_unit=emf[1],
                    colour=PHASE_COLOURS[p],
                )
                for p, ph in enumerate(PHASES)
            ],
            title=f"Normalised back EMF per phase, one mechanical revolution, {name} "
            "(cf. fig. 7.3)",
            x=axis_title(*xm),
            y=axis_title("normalised back EMF k_p", emf[1]),
        ),
    )
    fs.add(
        "cogging_mechanical",
        "fig. 7.12",
        figure(
            [
                line(
                    theta,
                    tau_cog,
                    "tau_cog",
                    x_label=xm[0],
                    x_unit=xm[1],
                    y_label="cogging",
                    y_unit="Nm",
                    colour="#444",
                )
            ],
            title=f"Cogging torque, one mechanical revolution, {name} (cf. fig. 7.12)",
            x=axis_title(*xm),
            y=axis_title("cogging torque", "Nm"),
        ),
    )
    fs.add(
        "cogging_electrical",
        "fig. 7.13",
        figure(
            [
                line(
                    theta_e,
                    tau_cog[r * n_e : (r + 1) * n_e],
                    f"electrical revolution {r + 1}",
                    x_label=xe[0],
                    x_unit=xe[1],
                    y_label="cogging",
                    y_unit="Nm",
                )
                for r in range(P)
            ],
            title=f"Cogging torque over each electrical revolution, {name} (cf. fig. 7.13)",
            x=axis_title(*xe),
            y=axis_title("cogging torque", "Nm"),
        ),
    )
    order_e, amp_k = spectrum(K, P, orders="electrical")
    _, amp_ce = spectrum(tau_cog, P, orders="electrical")
    order_m, amp_cm = spectrum(tau_cog, P, orders="mechanical")
    _, amp_km = spectrum(K, P, orders="mechanical")
    ke = slice(1, min(SPECTRUM_ORDERS + 1, order_e.size))
    km = slice(1, min(SPECTRUM_ORDERS * P + 1, order_m.size))
    fs.add(
        "emf_spectrum",
        "fig. 7.10",
        figure(
            [
                bars(
                    order_e[ke],
                    amp_k[ke, p],
                    f"k_{ph}",
                    x_label="electrical order",
                    x_unit="",
                    y_label="amplitude",
                    y_unit="V·s/rad",
                    marker_color=PHASE_COLOURS[p],
                )
                for p, ph in enumerate(PHASES)
            ],
            title=f"Back-EMF harmonics in electrical orders, {name} (cf. fig. 7.10)",
            x=axis_title("electrical harmonic order", "× electrical frequency"),
            y=axis_title("peak amplitude", "V·s/rad"),
            yaxis=log_axis(amp_k[ke]),
            xaxis=orders_axis(order_e[ke], amp_k[ke]),
            barmode="group",
        ),
    )
    fs.add(
        "emf_spectrum_mechanical",
        "fig. 7.10",
        figure(
            [
                bars(
                    order_m[km],
                    amp_km[km, p],
                    f"k_{ph}",
                    x_label="mechanical order",
                    x_unit="",
                    y_label="amplitude",
                    y_unit="V·s/rad",
                    marker_color=PHASE_COLOURS[p],
                )
                for p, ph in enumerate(PHASES)
            ],
            title=f"Back-EMF harmonics in mechanical orders, {name} (cf. fig. 7.10)",
            x=axis_title("mechanical harmonic order", "× mechanical frequency"),
            y=axis_title("peak amplitude", "V·s/rad"),
            yaxis=log_axis(amp_km[km]),
            xaxis=orders_axis(order_m[km], amp_km[km]),
            barmode="group",
        ),
    )
    fs.add(
        "cogging_spectrum",
        "fig. 7.16",
        figure(
            [
                bars(
                    order_e[ke],
                    amp_ce[ke],
                    "tau_cog",
                    x_label="electrical order",
                    x_unit="",
                    y_label="amplitude",
                    y_unit="Nm",
                    marker_color="#444",
                )
            ],
            title=f"Cogging harmonics in electrical orders, {name} (cf. fig. 7.16)",
            x=axis_title("electrical harmonic order", "× electrical frequency"),
            y=axis_title("peak amplitude", "Nm"),
            xaxis=orders_axis(order_e[ke], amp_ce[ke], floor=1e-3),
        ),
    )
    fs.add(
        "cogging_spectrum_mechanical",
        "fig. 7.16",
        figure(
            [
                bars(
                    order_m[km],
                    amp_cm[km],
                    "tau_cog",
                    x_label="mechanical order",
                    x_unit="",
                    y_label="amplitude",
                    y_unit="Nm",
                    marker_color="#444",
                )
            ],
            title=f"Cogging harmonics in mechanical orders, {name} (cf. fig. 7.16)",
            x=axis_title("mechanical harmonic order", "× mechanical frequency"),
            y=axis_title("peak amplitude", "Nm"),
            xaxis=orders_axis(order_m[km], amp_cm[km], floor=1e-3),
        ),
    )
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
                float(amp_k[1, 0]) if amp_k.shape[0] > 1 else None,
                "V·s/rad",
            ],
            ["cogging RMS", float(np.sqrt(np.mean(tau_cog**2))), "Nm"],
            ["cogging peak", float(np.max(np.abs(tau_cog))), "Nm"],
        ],
    )
    return fs
