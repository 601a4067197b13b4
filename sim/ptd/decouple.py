"""Pulsating torque decoupling: current imbalance and cogging from measured torque (§5.2–5.3).

The measured torque of one operating point is eq. 5.5,

    tau_meas = sum_p (i_p alpha_p + beta_p) k_p + tau_cog*          (eq. 5.5)
             = (I_ref • K) alpha + K beta + tau_cog*                 (eq. 5.6)
             = X y + tau_cog*,   X = [I_ref • K, K],  y = [alpha; beta]   (eqs 5.7–5.9)

with ``alpha`` the current-scaling error and ``beta`` the current-offset error (A) of each
phase (eqs 5.1–5.2) and ``tau_cog*`` the cogging torque as the torque sensor sees it
(eq. 5.3). Runs are position-based: one value per encoder state of one mechanical
revolution (average the revolutions of a run first, :func:`average_revolutions`).

Two models of the cogging are offered.

``model="residual"`` — the thesis (§5.2.1–5.2.2). ``y = X⁺ tau_meas`` (eq. 5.10) with all
operating points stacked into one X, one y for all of them and the cogging of each
set-point defined as its residual (eq. 5.11). The residual is orthogonal to X's columns
by construction, so whatever part of the true cogging lies in the span of the alpha
columns ``(I_ref • K)_p`` is attributed to alpha. Those columns carry even electrical
harmonics (products of the odd back-EMF harmonics) and so does cogging (fig. 7.16):
the estimate is biased by an amount that falls with the torque but does not vanish when
several set-points share one X (with per-set-point residuals the bias is the cogging's
projection weighted by ``sum tau_r / sum tau_r^2``). Table 7.1's alpha errors of 1–3.5 %
are of this size. The beta columns ``K`` carry odd harmonics only, orthogonal to cogging:
beta separates from cogging by orthogonality.

``model="shared"`` (default) — one cogging table for all operating points (§5.2.2
expects it to be independent of the operating point; the thesis checks this only after
the fact, figs 7.21–7.22). The cogging ``g`` is a free table constrained only to be
orthogonal to ``{1, k_a, k_b, k_c}`` (zero mean; no part along the back-EMF shapes, which
identifies beta). alpha then separates from cogging because cogging does not scale with
the current: the alpha columns differ between set-points, ``g`` does not. This needs at
least two set-points at different torques (with one, the imbalance part of alpha is not
separable from a current-independent shape — the design is rank deficient and a
ValueError says so). Solved in closed form: the per-state mean across runs eliminates
``g`` within its subspace; the rows along ``{1, K}`` are kept uncentred.

Dynamic torque sensor (§5.3). The sensor drops the average: eq. 5.22 adds an unknown
``-tau_average`` per run. The thesis replaces it by ``epsilon (I_ref • K) 1`` (eq. 5.24) so
that ``y = [alpha - epsilon 1; beta]`` (eq. 5.27). That is exact only while the commanded
electromagnetic torque ``(I_ref • K) 1`` is constant over the revolution. Once the table
compensates cogging it is ``tau_ref - tau_cog_est(θ)``, and eq. 5.24 adds the pulsating
term ``-epsilon tau_cog_est(θ)`` to the model that the sensor never produced: the least
squares then moves the common mode of alpha to absorb the cogging that remains after
compensation (a 10 % cogging-estimate error appears as a common alpha error instead of a
cogging correction) and the next round's table is wrong — later rounds do not converge.

Here the unknown average is removed properly instead: every run gets its own unknown
offset ``c_r`` (the per-run mean is projected out of each column of X and of tau_meas).
What a dynamic sensor then cannot see is the common mode of alpha — scaling all three
phases together only changes the average torque — and epsilon supplies exactly that:
``sum_p w_p alpha_p = epsilon`` with ``w_p`` the share of the commanded torque carried
by phase p. This is the thesis's normalisation (with a constant command eq. 5.27's
solution satisfies it exactly, and the harmonic-injection gain H of §5.4 measures
``sum_p w_p alpha_p``), without assuming a constant command. The thesis's literal form
is kept as ``average="eq5.24"`` to show the difference.

With ``model="residual"`` and tables that compensate cogging a second trap remains: the
alpha columns then contain the compensation ``-(I_cog • K)_p``, shaped like the cogging,
so the residual loses the cogging. Pass the cogging part of each table (``I_cog``, eq.
5.12) and the residual becomes the cogging *left after compensation*; the commanded
compensation is added back to give the cogging estimate (an incremental form). The shared
model needs neither: the compensation is the same at every set-point and drops out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cogging import COGGING_STEP, split_cogging
from .lstsq import describe, solve
from .lstsq import orth as _orth  # the decoupling's own projections, private to it
from .lstsq import project as _project

SENSORS = ("full", "dynamic")
"""``full``: the sensor measures the average torque too (eqs 5.5–5.11); ``dynamic``: it
does not (eqs 5.22–5.27)."""
MODELS = ("shared", "residual")


@dataclass(frozen=True, kw_only=True, slots=True)
class Decoupling:
    """The result of decoupling measured pulsating torque (§5.2, figs 7.19–7.22).

    Parameters
    ----------
    alpha : ndarray, shape (3,)
        Current-scaling error per phase (eq. 5.1), dimensionless.
    beta : ndarray, shape (3,)
        Current-offset error per phase (eq. 5.2), A.
    epsilon : float
        Overall system gain (§5.4): the value used for a dynamic sensor, else the
        torque-weighted mean ``sum_p w_p alpha_p`` the full sensor measured.
    y : ndarray, shape (6,)
        The least-squares vector: ``[alpha; beta]`` (eq. 5.8) or, for a dynamic sensor,
        ``[alpha - epsilon; beta]`` (eq. 5.27).
    weights : ndarray, shape (3,)
        ``w_p``, the share of the commanded electromagnetic torque carried by phase p.
    z : ndarray, shape (n_runs, n_enc)
        Residual of each run, ``tau_meas - X y - offset`` (eq. 5.11), Nm; with ``I_cog`` the
        commanded cogging compensation is added back.
    tau_cog : ndarray, shape (n_enc,)
        Cogging estimate ``tau_cog*`` (Nm): the cogging orders (multiples of
        ``cogging_step`` electrical) of the runs' mean residual.
    tau_cog_runs : ndarray, shape (n_runs, n_enc)
        Cogging orders of each run's residual: one cogging estimate per set-point (§5.2.2).
    rest : ndarray, shape (n_runs, n_enc)
        What is left of each run's residual outside the cogging orders (fig. 7.19's
        'rest'), Nm.
    offset : ndarray, shape (n_runs,)
        The unknown average removed per run (dynamic sensor), zeros otherwise, Nm.
    sensor, model, average : str
    cogging_step : int or None
    rank : int
        Rank of the (column-scaled) design matrix that was solved.
    condition : float
        Its condition number.
    """

    alpha: np.ndarray
    beta: np.ndarray
    epsilon: float
    y: np.ndarray
    weights: np.ndarray
    z: np.ndarray
    tau_cog: np.ndarray
    tau_cog_runs: np.ndarray
    rest: np.ndarray
    offset: np.ndarray
    sensor: str
    model: str
    average: str
    cogging_step: int | None
    rank: int
    condition: float

    @property
    def rest_rms(self) -> float:
        """RMS of the 'rest' over all runs (Nm)."""
        return float(np.sqrt(np.mean(self.rest**2)))

    @property
    def residual_rms(self) -> float:
        """RMS of what the single cogging estimate leaves of the runs' residuals (Nm)."""
        return float(np.sqrt(np.mean((self.z - self.tau_cog[None, :]) ** 2)))

    def cogging_spread_pct(self) -> float:
        """Largest deviation of a set-point's cogging from their mean, in % of the mean's
        peak (the measure of fig. 7.22)."""
        peak = float(np.max(np.abs(self.tau_cog)))
        if peak == 0.0:
            return 0.0
        return float(100.0 * np.max(np.abs(self.tau_cog_runs - self.tau_cog)) / peak)

    def summary(self) -> dict:
        """Scalars and short vectors as a plain dict (JSON-ready)."""
        return {
            "alpha": self.alpha.tolist(),
            "beta": self.beta.tolist(),
            "epsilon": float(self.epsilon),
            "sensor": self.sensor,
            "model": self.model,
            "average": self.average,
            "cogging_rms": float(np.sqrt(np.mean(self.tau_cog**2))),
            "cogging_peak": float(np.max(np.abs(self.tau_cog))),
            "rest_rms": self.rest_rms,
            "residual_rms": self.residual_rms,
            "cogging_spread_pct": self.cogging_spread_pct(),
            "rank": self.rank,
            "condition": self.condition,
        }


# ----------------------------------------------------------------------------------------
# Helpers


def as_runs(I_ref, tau_meas, K) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Check and stack runs: I_ref (n_runs, n_enc, 3) A, tau_meas (n_runs, n_enc) Nm."""
    K = np.asarray(K, dtype=float)
    if K.ndim != 2 or K.shape[1] != 3:
        raise ValueError(f"K must have shape (n_enc, 3), got {K.shape}")
    n = K.shape[0]
    I = np.asarray(I_ref, dtype=float)
    if I.ndim == 2:
        I = I[None]
    T = np.asarray(tau_meas, dtype=float)
    if T.ndim == 1:
        T = T[None]
    if I.ndim != 3 or I.shape[1:] != (n, 3):
        raise ValueError(f"I_ref must have shape (n_runs, {n}, 3) to match K, got {I.shape}")
    if T.shape != I.shape[:2]:
        raise ValueError(f"tau_meas must have shape {I.shape[:2]}, got {T.shape}")
    for name, a in (("K", K), ("I_ref", I), ("tau_meas", T)):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name}: {int(np.size(a) - np.isfinite(a).sum())} value(s) are NaN")
    return I, T, K


def average_revolutions(x: np.ndarray, n_enc: int) -> np.ndarray:
    """Mean per encoder state of a position series of whole revolutions (axis 0 or last)."""
    x = np.asarray(x, dtype=float)
    if x.shape[0] % n_enc:
        raise ValueError(f"a series of {x.shape[0]} samples is not whole revolutions of {n_enc}")
    return x.reshape(x.shape[0] // n_enc, n_enc, *x.shape[1:]).mean(axis=0)


def design_matrix(I_ref: np.ndarray, K: np.ndarray) -> np.ndarray:
    """``X = [I_ref • K, K]`` of eq. 5.7, shape (..., n_enc, 6)."""
    I = np.asarray(I_ref, dtype=float)
    Kb = np.broadcast_to(K, I.shape)
    return np.concatenate([I * Kb, Kb], axis=-1)  # eq. 5.7


def torque_shares(X: np.ndarray) -> np.ndarray:
    """``w_p``: the share of the commanded torque ``sum_theta (I_ref • K)_p`` per phase."""
    s = np.sum(X[..., :3], axis=tuple(range(X.ndim - 1)))
    total = float(np.sum(s))
    if abs(total) <= 1e-12 * max(float(np.sum(np.abs(s))), 1e-300):
        raise ValueError(
            "the commanded electromagnetic torque averages to zero over the runs, so the "
            "phase shares that tie alpha to epsilon are undefined"
        )
    return s / total


PARAM_NAMES = ("alpha_a", "alpha_b", "alpha_c", "beta_a", "beta_b", "beta_c")


# ----------------------------------------------------------------------------------------
# Decoupling


def decouple(
    I_ref,
    tau_meas,
    K,
    *,
    P: int,
    sensor: str = "full",
    epsilon: float | None = None,
    model: str = "shared",
    I_cog=None,
    average: str = "per_run",
    cogging_step: int | None = COGGING_STEP,
) -> Decoupling:
    """Decouple measured torque into current imbalance and cogging (§5.2, §5.3).

    Parameters
    ----------
    I_ref : array, shape (n_runs, n_enc, 3) or (n_enc, 3)
        Reference current of each run (A), one revolution per run.
    tau_meas : array, shape (n_runs, n_enc) or (n_enc,)
        Measured torque of each run, scaled with the datasheet gain (Nm).
    K : array, shape (n_enc, 3)
        Normalised back EMF (V·s/rad), taken as known (§5.1.1).
    P : int
        Pole pairs (for the cogging orders).
    sensor : {"full", "dynamic"}
        Whether the sensor measures the average torque (eqs 5.5–5.11) or not (5.22–5.27).
    epsilon : float, optional
        System gain (§5.4). A dynamic sensor needs it unless the runs themselves identify
        the common mode of alpha; ignored (must be None) for a full sensor.
    model : {"shared", "residual"}
        One cogging for all runs, or the thesis's residual per set-point (module docstring).
    I_cog : array like I_ref, optional
        The cogging-compensating part of each table, ``I_ref = I_torque - I_cog``
        (eq. 5.12). Only the residual model uses it (incremental form).
    average : {"per_run", "eq5.24"}
        How a dynamic sensor's unknown average is handled: an unknown offset per run
        (default) or the thesis's literal ``epsilon (I_ref • K) 1`` (eq. 5.24, residual
        model only; exact only for a constant commanded torque).
    cogging_step : int or None
        Cogging orders are multiples of this electrical order (2, fig. 7.16).
    """
    I, T, K = as_runs(I_ref, tau_meas, K)
    _check_options(sensor=sensor, model=model, average=average, epsilon=epsilon)
    dynamic = sensor == "dynamic"
    Ic = _cogging_tables(I_cog, I.shape)
    X = design_matrix(I if Ic is None or model == "shared" else I + Ic, K)  # eq. 5.7
    w = torque_shares(X)
    A, b = _system(X, T, K, model=model, dynamic=dynamic, average=average)
    explain = _explainer(X, model=model, dynamic=dynamic, epsilon=epsilon)
    theta, rank, cond = _fit(A, b, w, explain, epsilon=epsilon, dynamic=dynamic, average=average)
    alpha, beta, eps, y = _estimates(theta, w, epsilon, dynamic=dynamic)
    z, offset = _residuals(X, T, theta, y, dynamic=dynamic, average=average)
    if Ic is not None and model == "residual":
        z = z + np.einsum("rnp,np,p->rn", Ic, K, alpha)  # add the commanded compensation back
    cog_runs, rest = split_cogging(z, P, cogging_step)
    tau_cog, _ = split_cogging(z.mean(axis=0), P, cogging_step)
    return Decoupling(
        alpha=alpha,
        beta=beta,
        epsilon=eps,
        y=y,
        weights=w,
        z=z,
        tau_cog=tau_cog,
        tau_cog_runs=cog_runs,
        rest=rest,
        offset=offset,
        sensor=sensor,
        model=model,
        average=average,
        cogging_step=cogging_step,
        rank=rank,
        condition=cond,
    )


def _check_options(*, sensor: str, model: str, average: str, epsilon: float | None) -> None:
    """Refuse options :func:`decouple` does not take, and combinations that do not fit."""
    if sensor not in SENSORS:
        raise ValueError(f"sensor must be one of {SENSORS}, got {sensor!r}")
    if model not in MODELS:
        raise ValueError(f"model must be one of {MODELS}, got {model!r}")
    if average not in ("per_run", "eq5.24"):
        raise ValueError(f"average must be 'per_run' or 'eq5.24', got {average!r}")
    if sensor == "full" and epsilon is not None:
        raise ValueError(
            "epsilon applies only to a dynamic sensor: a sensor that measures the "
            "average torque gives alpha directly (eqs 5.5–5.11)"
        )
    if epsilon is not None and not (np.isfinite(epsilon) and epsilon > 0):
        raise ValueError(f"epsilon must be a positive number, got {epsilon!r}")
    if average == "eq5.24" and (sensor != "dynamic" or model != "residual" or epsilon is None):
        raise ValueError(
            "average='eq5.24' is the thesis's dynamic form: it needs "
            "sensor='dynamic', model='residual' and epsilon"
        )


def _cogging_tables(I_cog, shape: tuple[int, ...]) -> np.ndarray | None:
    """``I_cog`` as runs (n_runs, n_enc, 3) of ``I_ref``'s shape, or None."""
    if I_cog is None:
        return None
    Ic = np.asarray(I_cog, dtype=float)
    if Ic.ndim == 2:
        Ic = Ic[None]
    if Ic.shape != shape:
        raise ValueError(f"I_cog must have the shape of I_ref {shape}, got {Ic.shape}")
    return Ic


def _system(
    X: np.ndarray, T: np.ndarray, K: np.ndarray, *, model: str, dynamic: bool, average: str
) -> tuple[np.ndarray, np.ndarray]:
    """The least-squares system ``A y = b`` of all runs stacked, shapes (n_runs n_enc, 6)
    and (n_runs n_enc,): the shared cogging eliminated, or a dynamic sensor's unknown
    average per run, or eq. 5.10 as it stands."""
    n_runs, n = T.shape
    if model == "shared":
        Qv = _orth(np.column_stack([np.ones((n, 1)), K]))  # span{1, K}: not cogging
        Qk = _orth(K - K.mean(axis=0)) if dynamic else Qv  # rows kept without centring
        Xd, Td = X - X.mean(axis=0), T - T.mean(axis=0)  # eliminates the shared cogging
        A = Xd - _project(Qv, Xd) + _project(Qk, X)
        b = Td - _project(Qv, Td[..., None])[..., 0] + _project(Qk, T[..., None])[..., 0]
    elif dynamic and average == "per_run":
        A = X - X.mean(axis=1, keepdims=True)  # eq. 5.22 with an unknown offset per run
        b = T - T.mean(axis=1, keepdims=True)
    else:
        A, b = X, T  # eq. 5.10 (or eq. 5.26 literally)
    return A.reshape(n_runs * n, 6), b.reshape(n_runs * n)


def _explainer(X: np.ndarray, *, model: str, dynamic: bool, epsilon: float | None):
    """``explain(null) -> str``: why the runs ``X`` cannot separate the parameter
    combination ``null`` (a null vector of the design), and what would."""
    tau_cmd = (X[..., 0] + X[..., 1]) + X[..., 2]  # sum_p (I_ref • K)_p, np.sum's order
    distinct = np.ptp(tau_cmd.mean(axis=-1)) > 1e-6 * np.max(np.abs(tau_cmd))

    def explain(null: np.ndarray) -> str:
        msg = "rank-deficient X: the data cannot separate " + describe(null, PARAM_NAMES)
        common = np.allclose(null[:3], null[0], atol=0.05) and np.all(np.abs(null[3:]) < 0.05)
        if dynamic and epsilon is None and common:
            return (
                msg + " — the common mode of alpha: a dynamic sensor does not see the "
                "average torque, so epsilon (the system gain, §5.4) is needed"
            )
        if model == "shared" and not distinct:
            return (
                msg + " — with one torque set-point a current imbalance is a "
                "current-independent shape like cogging: log at least two set-points "
                "at different torques, or use model='residual' (the thesis's residual "
                "per set-point)"
            )
        return msg + " — a phase without current or back EMF, or runs that are all alike"

    return explain


def _fit(
    A, b, w, explain, *, epsilon, dynamic: bool, average: str
) -> tuple[np.ndarray, int, float]:
    """``[alpha; beta]`` of ``A y = b`` (eq. 5.10), the rank and condition solved; a
    dynamic sensor's missing common mode of alpha is epsilon (``sum_p w_p alpha_p``)."""
    if dynamic and epsilon is not None and average == "per_run":
        # alpha = epsilon 1 + Q u with w·Q = 0: the dynamic sensor's missing common mode
        Q = np.linalg.svd(w[None, :])[2][1:].T  # (3, 2), w·Q = 0
        Tm = np.zeros((6, 5))
        Tm[:3, :2] = Q
        Tm[3:, 2:] = np.eye(3)
        y0 = np.concatenate([np.full(3, float(epsilon)), np.zeros(3)])

        def explain_c(null: np.ndarray) -> str:
            return explain(Tm @ null / np.max(np.abs(Tm @ null)))

        u, rank, cond = solve(A @ Tm, b - A @ y0, explain=explain_c)
        return y0 + Tm @ u, rank + 1, cond
    theta, rank, cond = solve(A, b, explain=explain)  # eq. 5.10
    if average == "eq5.24":
        theta = theta + np.concatenate([np.full(3, float(epsilon)), np.zeros(3)])  # 5.27
    return theta, rank, cond


def _estimates(theta: np.ndarray, w: np.ndarray, epsilon: float | None, *, dynamic: bool):
    """alpha, beta, epsilon and the least-squares vector ``y`` of the solution ``theta``:
    ``[alpha; beta]`` (eq. 5.8), or ``[alpha - epsilon; beta]`` for a dynamic sensor (eq.
    5.27); without a given epsilon, the torque-weighted ``sum_p w_p alpha_p``."""
    alpha, beta = theta[:3].copy(), theta[3:].copy()
    eps = float(epsilon) if epsilon is not None else float(w @ alpha)
    y = theta.copy()
    if dynamic:
        y[:3] -= eps  # eq. 5.27
    return alpha, beta, eps, y


def _residuals(X, T, theta, y, *, dynamic: bool, average: str) -> tuple[np.ndarray, np.ndarray]:
    """Each run's residual (eq. 5.11) and the unknown average removed from it (Nm)."""
    n_runs = T.shape[0]
    if average == "eq5.24":
        return T - np.einsum("rnk,k->rn", X, y), np.zeros(n_runs)  # eq. 5.26's residual
    z = T - np.einsum("rnk,k->rn", X, theta)
    if dynamic:
        offset = z.mean(axis=1)
        return z - offset[:, None], offset
    return z, np.zeros(n_runs)
