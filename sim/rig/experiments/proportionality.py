"""Torque proportional to current: injected torque harmonics measured (§7.1.2, fig. 7.5)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...methods import reference_current
from ...motor import Motor
from ..params import Rig
from ..results import OperatingPoint
from ..run import run_many
from ._result import _defaults, _Result

INJECTED_ORDERS = (5, 11, 19, 29, 37, 45, 53, 67, 83, 101, 123, 149, 179, 211, 251, 277)
"""Mechanical orders injected for fig. 7.5: none a multiple of 8 (no electrical harmonic,
where cogging and current imbalance live, cf. fig. 7.18), all below 140 Hz at 0.5 Hz."""


@dataclass(frozen=True, kw_only=True, slots=True)
class ProportionalityResult(_Result):
    """Measured torque harmonics against injected ones (fig. 7.5).

    Parameters
    ----------
    orders : ndarray
        Injected mechanical orders.
    scales : ndarray
        Multipliers of the injection (1..5: "the current magnitude is increased five
        times").
    x : ndarray (n_scales, n_orders)
        Size of each injected electromagnetic torque harmonic (Nm).
    y : ndarray (n_scales, n_orders)
        Size of the same harmonic in the measured torque (Nm).
    slope, intercept : float
        Least-squares line ``y = slope x + intercept`` (thesis: 0.82, -0.00047).
    residual : ndarray
        ``y - (slope x + intercept)`` (Nm).
    residual_max : float
    gain_per_scale : ndarray
        Mean ``y / x`` at each scale: constant when torque is proportional to current.
    """

    orders: np.ndarray
    scales: np.ndarray
    x: np.ndarray
    y: np.ndarray
    slope: float
    intercept: float
    residual: np.ndarray
    residual_max: float
    gain_per_scale: np.ndarray

    _scalars = ("slope", "intercept", "residual_max", "gain_per_scale")
    _prefix = ("proportionality",)


def torque_proportionality(
    motor: Motor | None = None,
    rig: Rig | None = None,
    *,
    tau_ref: float = 3.0,
    f_hz: float = 0.5,
    amplitude: float = 0.01,
    scales: Sequence[float] = (1, 2, 3, 4, 5),
    orders: Sequence[int] = INJECTED_ORDERS,
    revs: int = 2,
    seed: int = 0,
) -> ProportionalityResult:
    """Inject torque harmonics through the reference current and measure them (§7.1.2).

    The TDM reference asks for ``tau_ref`` plus harmonics of ``scale * amplitude`` at
    ``orders`` (and cancels the cogging), as §5.4.2 injects harmonics with a PRCW method.
    """
    motor, rig = _defaults(motor, rig)
    orders = np.asarray(orders, dtype=int)
    if np.any(orders % motor.P == 0):
        raise ValueError("orders: injected mechanical orders must not be multiples of P")
    scales = np.asarray(scales, dtype=float)
    rng = np.random.default_rng(seed)
    phases = rng.uniform(0, 2 * np.pi, orders.size)
    th = motor.theta
    unit = np.sum(amplitude * np.sin(orders[None, :] * th[:, None] + phases[None, :]), axis=1)
    ops = [OperatingPoint(tau_ref=tau_ref, f_hz=f_hz)] * scales.size
    # tau_ref(θ) = tau_ref - tau_cog*(θ) + injection (§2.6.3 with a modified cogging)
    I_refs = [
        reference_current(motor, "tdm", tau_ref, tau_cog=motor.tau_cog - s * unit) for s in scales
    ]
    runs = run_many(motor, I_refs, ops, rig, revs=revs, seeds=seed)
    x = scales[:, None] * amplitude * np.ones(orders.size)[None, :]
    y = np.empty_like(x)
    for k, r in enumerate(runs):
        spec = np.abs(np.fft.rfft(r.tau_meas_avg)) * 2.0 / motor.n_enc
        y[k] = spec[orders]
    A = np.stack([x.ravel(), np.ones(x.size)], axis=1)
    (slope, intercept), *_ = np.linalg.lstsq(A, y.ravel(), rcond=None)
    res = y - (slope * x + intercept)
    return ProportionalityResult(
        orders=orders,
        scales=scales,
        x=x,
        y=y,
        slope=float(slope),
        intercept=float(intercept),
        residual=res,
        residual_max=float(np.max(np.abs(res))),
        gain_per_scale=np.mean(y / x, axis=1),
    )
