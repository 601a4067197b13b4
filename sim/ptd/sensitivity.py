"""Theoretical sensitivity of the pulsating torque to calibration errors (§5.5, fig. 5.4,
appendix C.1).

The motor torque of eq. 5.5 is evaluated with a table compensated with mismatched
estimates (eq. 5.15):

    tau(θ) = sum_p (alpha_p i_p + beta_p) k_p + tau_cog,
    i = (I_tau_ref - I_cog(c tau_cog) - beta*) / alpha*

Errors, each relative to a plant whose estimates are otherwise exact:

- ``alpha_a``: the plant's current gain of phase a relative to the estimate, with phases
  b and c changed the other way so that the product stays one — ``alpha = (a, a^-1/2,
  a^-1/2)``, as Table 7.1's induced 0.8 / 1.118 / 1.118 (§5.5: "alpha_a is increased while
  alpha_b and alpha_c are decreased"; ``alpha_a / alpha_b,c = a^{3/2}``).
- ``beta_a``: the plant's current offset in phase a (A).
- ``cog_scale``: the cogging estimate as a factor of the true cogging.
- ``epsilon``: the system-gain estimate as a factor of the true gain. A dynamic sensor
  determines alpha up to its common mode, which epsilon fixes (eq. 5.27), so an epsilon
  error scales the estimated alphas of all phases together: ``alpha* = e`` here.

The pulsating torque is the RMS about the mean in % of ``T_max`` (eq. 2.45, 5 Nm),
averaged over the operating range (1–5 Nm). Every method's table is linear in its torque
reference, so ``I(tau_ref, c) = tau_ref I_1 + c I_c`` is computed once per method.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..evaluate import T_MAX_RIG
from ..methods import reference_current
from ..motor import Motor, cdu_motor

PARAMETERS = ("alpha_a", "beta_a", "cog_scale", "epsilon")
NOMINAL = {"alpha_a": 1.0, "beta_a": 0.0, "cog_scale": 1.0, "epsilon": 1.0}
RANGES = {
    # the axes of figs 7.28–7.31 and C.1
    "alpha_a": (0.8, 1.2),
    "beta_a": (-1.0, 1.0),
    "cog_scale": (0.7, 1.3),
    "epsilon": (0.6, 1.4),
}
THESIS_BANDS = {
    # §5.5 and §7.7: the tolerance that keeps the ripple below 1 %
    "alpha_a": "within 5 %",
    "beta_a": "within 0.2 A",
    "cog_scale": "within 10 %",
    "epsilon": "weakly sensitive (20 % gives a small increase)",
}
C1_GRIDS = (
    # fig. C.1: (x, y, fixed parameter, its three values)
    ("beta_a", "cog_scale", "alpha_a", (0.8, 1.0, 1.2)),
    ("alpha_a", "cog_scale", "beta_a", (-1.0, 0.0, 1.0)),
    ("beta_a", "alpha_a", "cog_scale", (0.65, 1.0, 1.35)),
)


@dataclass(frozen=True, kw_only=True, slots=True)
class Curve:
    """Ripple against one parameter's error, the others exact (figs 7.28–7.31).

    Parameters
    ----------
    parameter : str
    values : ndarray
        The parameter's values.
    ripple_pct : ndarray
        RMS pulsating torque in % of full scale, averaged over the set-points.
    ripple_pct_by_torque : ndarray, shape (n_values, n_setpoints)
    band : tuple of float or None
        The interval around the nominal value where the ripple stays below the threshold
        (None when the nominal already exceeds it); an end at the range's edge means the
        band reaches at least that far.
    """

    parameter: str
    values: np.ndarray
    ripple_pct: np.ndarray
    ripple_pct_by_torque: np.ndarray
    band: tuple[float, float] | None


@dataclass(frozen=True, kw_only=True, slots=True)
class Grid:
    """Ripple over two parameters with a third fixed (fig. C.1).

    Parameters
    ----------
    x, y : str
        Parameter names of the axes.
    fixed : dict
        The fixed parameter and its value.
    x_values, y_values : ndarray
    ripple_pct : ndarray, shape (n_y, n_x)
    """

    x: str
    y: str
    fixed: dict
    x_values: np.ndarray
    y_values: np.ndarray
    ripple_pct: np.ndarray


@dataclass(frozen=True, kw_only=True, slots=True)
class Sensitivity:
    """The theoretical sensitivity study (§5.5, appendix C.1).

    Parameters
    ----------
    method : str
    star : bool
    tau_ref : tuple of float
        Set-points averaged (Nm).
    full_scale : float
        Nm (T_max).
    threshold_pct : float
    nominal_pct : float
        Ripple with every estimate exact.
    curves : dict of str -> Curve
    grids : tuple of Grid
    """

    method: str
    star: bool
    tau_ref: tuple[float, ...]
    full_scale: float
    threshold_pct: float
    nominal_pct: float
    curves: dict
    grids: tuple

    def bands(self) -> dict:
        """Tolerance bands next to the thesis's."""
        out = {}
        for name, c in self.curves.items():
            lo, hi = RANGES[name]
            out[name] = {
                "band": None if c.band is None else list(c.band),
                "open_low": c.band is not None and c.band[0] <= lo,
                "open_high": c.band is not None and c.band[1] >= hi,
                "thesis": THESIS_BANDS[name],
            }
        return out

    def summary(self) -> dict:
        """Plain dict (JSON-ready): bands and curves."""
        return {
            "method": self.method,
            "star": self.star,
            "tau_ref": list(self.tau_ref),
            "full_scale": self.full_scale,
            "threshold_pct": self.threshold_pct,
            "nominal_pct": self.nominal_pct,
            "bands": self.bands(),
            "curves": {
                k: {"values": c.values.tolist(), "ripple_pct": c.ripple_pct.tolist()}
                for k, c in self.curves.items()
            },
            "grids": [
                {
                    "x": g.x,
                    "y": g.y,
                    "fixed": g.fixed,
                    "x_values": g.x_values.tolist(),
                    "y_values": g.y_values.tolist(),
                    "ripple_pct": g.ripple_pct.tolist(),
                }
                for g in self.grids
            ],
        }


class _Model:
    """Pre-computed per-phase torque terms of a linear method on a motor."""

    def __init__(
        self, motor: Motor, method: str, tau_ref: Sequence[float], star: bool, full_scale: float
    ):
        I1 = reference_current(motor, method, 1.0, star=star, cogging=False)
        Ic = reference_current(motor, method, 0.0, star=star, tau_cog=motor.tau_cog)
        self.U = I1 * motor.K  # per-phase torque of 1 Nm reference, (n, 3)
        self.C = Ic * motor.K  # per-phase torque cancelling the cogging, (n, 3)
        self.K = motor.K
        self.cog = motor.tau_cog
        self.tau = np.asarray(tau_ref, dtype=float)
        self.fs = float(full_scale)

    def ripple(self, alpha_a, beta_a, cog_scale, epsilon) -> np.ndarray:
        """Ripple (% of full scale) per set-point; arguments broadcast together."""
        a, b, c, e = np.broadcast_arrays(
            *(np.asarray(v, dtype=float) for v in (alpha_a, beta_a, cog_scale, epsilon))
        )
        shape = a.shape
        a, b, c, e = (v.reshape(-1, 1, 1) for v in (a, b, c, e))
        alpha = np.concatenate([a, a**-0.5, a**-0.5], axis=-1)  # (m, 1, 3)
        gain = alpha / e  # plant gain over the estimated gain (eq. 5.15 then eq. 5.5)
        R = np.einsum("mzp,np->mn", gain, self.U)  # torque per 1 Nm of reference
        Q = (
            np.einsum("mzp,np->mn", gain * c, self.C)  # cogging compensation
            + b[:, 0] * self.K[None, :, 0]  # beta_a k_a
            + self.cog[None, :]
        )  # eq. 5.5: tau = tau_ref R + Q
        R = R - R.mean(axis=-1, keepdims=True)
        Q = Q - Q.mean(axis=-1, keepdims=True)
        vRR, vRQ, vQQ = (np.mean(R * R, -1), np.mean(R * Q, -1), np.mean(Q * Q, -1))
        t = self.tau[None, :]
        var = t * t * vRR[:, None] + 2.0 * t * vRQ[:, None] + vQQ[:, None]
        rms = np.sqrt(np.maximum(var, 0.0))
        return (100.0 * rms / self.fs).reshape(*shape, self.tau.size)


def tolerance_band(values: np.ndarray, ripple: np.ndarray, nominal: float, thr: float):
    """Interval about the nominal value where the ripple stays below ``thr`` (linear
    crossings); None when the nominal point is already above it."""
    i0 = int(np.argmin(np.abs(values - nominal)))
    if ripple[i0] >= thr:
        return None

    def edge(step: int) -> float:
        i = i0
        while 0 <= i + step < values.size and ripple[i + step] < thr:
            i += step
        j = i + step
        if not 0 <= j < values.size:
            return float(values[i])
        f = (thr - ripple[i]) / (ripple[j] - ripple[i])  # linear crossing
        return float(values[i] + f * (values[j] - values[i]))

    return edge(-1), edge(+1)


def ripple_with_errors(
    motor: Motor | None = None,
    *,
    method: str = "tdm",
    star: bool = False,
    tau_ref: Sequence[float] = (1.0, 2.0, 3.0, 4.0, 5.0),
    alpha_a: float = 1.0,
    beta_a: float = 0.0,
    cog_scale: float = 1.0,
    epsilon: float = 1.0,
    full_scale: float = T_MAX_RIG,
) -> float:
    """RMS pulsating torque (% of full scale, mean over set-points) for given errors."""
    model = _Model(cdu_motor() if motor is None else motor, method, tau_ref, star, full_scale)
    return float(np.mean(model.ripple(alpha_a, beta_a, cog_scale, epsilon)))


def sensitivity(
    motor: Motor | None = None,
    *,
    method: str = "tdm",
    star: bool = False,
    tau_ref: Sequence[float] = (1.0, 2.0, 3.0, 4.0, 5.0),
    threshold_pct: float = 1.0,
    full_scale: float = T_MAX_RIG,
    n_points: int = 161,
    grid_points: int = 25,
    grids: bool = True,
) -> Sensitivity:
    """Ripple against errors in alpha, beta, cogging scale and epsilon (§5.5, C.1).

    Parameters
    ----------
    motor : Motor, optional
        The true motor (default :func:`sim.motor.cdu_motor`).
    method, star
        The PRCW method compensating (default TDM, as fig. 7.25's best).
    tau_ref : floats
        Set-points averaged (Nm), the operating range 1–5 Nm.
    threshold_pct : float
        Ripple bound of the bands (1 %, fig. 5.4).
    """
    motor = cdu_motor() if motor is None else motor
    model = _Model(motor, method, tau_ref, star, full_scale)
    nominal = float(np.mean(model.ripple(1.0, 0.0, 1.0, 1.0)))
    curves = {}
    for name in PARAMETERS:
        lo, hi = RANGES[name]
        v = np.linspace(lo, hi, int(n_points))
        args = dict(NOMINAL)
        args[name] = v
        by = model.ripple(**args)
        mean = by.mean(axis=-1)
        curves[name] = Curve(
            parameter=name,
            values=v,
            ripple_pct=mean,
            ripple_pct_by_torque=by,
            band=tolerance_band(v, mean, NOMINAL[name], threshold_pct),
        )
    out_grids = []
    if grids:
        for x, y, f, fixed_values in C1_GRIDS:
            xv = np.linspace(*RANGES[x], int(grid_points))
            yv = np.linspace(*RANGES[y], int(grid_points))
            for fv in fixed_values:
                args = dict(NOMINAL)
                args[f] = fv
                args[x] = xv[None, :]
                args[y] = yv[:, None]
                r = model.ripple(**args).mean(axis=-1)
                out_grids.append(
                    Grid(x=x, y=y, fixed={f: fv}, x_values=xv, y_values=yv, ripple_pct=r)
                )
    return Sensitivity(
        method=str(method),
        star=bool(star),
        tau_ref=tuple(float(t) for t in tau_ref),
        full_scale=float(full_scale),
        threshold_pct=float(threshold_pct),
        nominal_pct=nominal,
        curves=curves,
        grids=tuple(out_grids),
    )
