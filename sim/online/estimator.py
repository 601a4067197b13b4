"""On-line PTD: the decoupling of §5.2–5.3 as a recursive estimator with forgetting.

PTD's shared model (:func:`sim.ptd.decouple`, ``model="shared"``, dynamic sensor) fits,
over runs ``r`` of one revolution each (one row per encoder state),

    tau_r = X_r y + g + c_r,    X_r = [I_r • K, K],  y = [alpha; beta]     (eqs 5.7, 5.11)

with one cogging table ``g`` for every run, orthogonal to ``{1, K}`` (which identifies
beta), an unknown offset ``c_r`` per run (the sensor drops the average, §5.3) and the
common mode of alpha fixed by the system gain, ``sum_p w_p alpha_p = epsilon`` (eq. 5.27).
Its least squares only needs, per run, ``X_r' M X_r`` and ``X_r' M tau_r`` (6 × 6 and 6,
``M`` the projector that keeps what a run says about ``y`` once ``g`` and ``c_r`` are
free: off ``span{1, K}``, plus the ``K`` directions less their mean) and the runs' sums
``sum X_r`` and ``sum tau_r`` (the shared cogging is their mean):

    A = sum_r w_r X_r' M X_r - W Xbar' P Xbar,   b = sum_r w_r X_r' M tau_r - W Xbar' P taubar

(``P`` the projector off ``span{1, K}``, ``Xbar``, ``taubar`` the weighted means, ``W``
the weights' sum). :class:`OnlinePTD` keeps exactly these sums, each revolution's added
and the older ones multiplied by the forgetting factor ``lambda`` (weights
``lambda^age``): recursive least squares with exponential forgetting on the regressors of
eq. 5.11, its cogging the cogging orders of ``taubar - Xbar y`` (§7.5.2). With
``lambda = 1`` it gives the batch decoupling's alpha, beta and cogging of the same runs
(tested). The sums are kept in the angle's frequency domain (an inner product over the
states is one over the rfft bins, Parseval), cut to the orders the observer can be
trusted at (``max_order``): an update is one FFT of the revolution's four new columns
(``I_ref • K`` and the torque; ``K``'s is kept) and sums over the kept bins, a solve a
5 × 5 system and one inverse FFT.

Why this estimator, and not iterative learning on the tables: it estimates the thesis's
parameters (alpha, beta, the cogging), so the tables of any set-point follow from one
estimate (eq. 5.15) and a profile that changes its torque every revolution is calibrated
at every torque it visits; a learning law on each table would learn each set-point's
ripple separately and learn nothing of a set-point it has not visited. It needs runs at
two torques or more within its memory (``1 / (1 - lambda)`` revolutions) to separate
alpha from the cogging, as the batch model does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..ptd.cogging import COGGING_STEP, cogging_orders_mask
from ..ptd.lstsq import orth

MIN_SPREAD = 0.25
"""The least spread of commanded torque (Nm, weighted standard deviation over the
estimator's memory) with which alpha is estimated; below it, beta and the cogging only."""


@dataclass(frozen=True, slots=True)
class Estimate:
    """One solve of :class:`OnlinePTD`: alpha, beta (A), the cogging estimate (Nm, in the
    observer's units) and the number of revolutions it has seen."""

    alpha: np.ndarray
    beta: np.ndarray
    tau_cog: np.ndarray
    epsilon: float
    revolutions: int

    @property
    def cogging_rms(self) -> float:
        return float(np.sqrt(np.mean(self.tau_cog**2)))


class OnlinePTD:
    """The shared-model decoupling of a dynamic sensor, recursively (module notes).

    Parameters
    ----------
    K : ndarray (n_enc, 3)
        The back EMF estimate (V·s/rad), taken as known (§5.1.1).
    P : int
        Pole pairs (the cogging orders).
    epsilon : float
        The observer's gain: the torque sensor's system gain (§5.4) for its reading, 1
        for an observer in true units.
    forgetting : float
        ``lambda`` in (0, 1]: the weight of a revolution falls by it with each newer one.
    max_order : int, optional
        The highest mechanical order the observer's torque can be trusted at: the
        regressors and the torque are both cut there (order by order the model is the
        same), and so is the cogging estimate. None: every order, as the batch PTD.
    """

    def __init__(
        self,
        K: np.ndarray,
        *,
        P: int,
        epsilon: float,
        forgetting: float,
        max_order: int | None = None,
    ) -> None:
        K = np.asarray(K, dtype=float)
        if K.ndim != 2 or K.shape[1] != 3:
            raise ValueError(f"K must have shape (n_enc, 3), got {K.shape}")
        if not 0.0 < forgetting <= 1.0:
            raise ValueError(f"forgetting must be in (0, 1], got {forgetting!r}")
        if not (np.isfinite(epsilon) and epsilon > 0):
            raise ValueError(f"epsilon must be a positive number, got {epsilon!r}")
        self.K, self.P, self.epsilon, self.lam = K, int(P), float(epsilon), float(forgetting)
        n = self.n = K.shape[0]
        self.max_order = n // 2 if max_order is None else int(min(max_order, n // 2))
        nb = self.max_order + 1
        # Parseval's weights of the kept rfft bins: sum_theta x y = sum_h w_h Re(X_h Y_h*)
        w = np.full(nb, 2.0 / n)
        w[0] = 1.0 / n
        if n % 2 == 0 and self.max_order == n // 2:
            w[-1] = 1.0 / n
        self.w = w
        Kb = np.fft.irfft(np.fft.rfft(K, axis=0)[:nb], n=n, axis=0)  # K within the band
        Qv = orth(np.column_stack([np.ones((n, 1)), Kb]))  # span{1, K}: not cogging
        Qk = orth(Kb - Kb.mean(axis=0))  # ... less the average, kept uncentred
        self.Fv = np.fft.rfft(Qv, axis=0)[:nb]
        self.Fk = np.fft.rfft(Qk, axis=0)[:nb]
        self.cog_bins = cogging_orders_mask(n, self.P, COGGING_STEP)[:nb]
        self.FK = np.fft.rfft(K, axis=0)[:nb]  # the K columns of X are the same each time
        self.S_xx = np.zeros((6, 6))
        self.S_xt = np.zeros(6)
        self.S_x = np.zeros((nb, 6), dtype=complex)
        self.S_t = np.zeros(nb, dtype=complex)
        self.S_w = np.zeros(3)  # the commanded torque per phase, for w_p
        self.S_c = 0.0  # the revolutions' mean commanded torque, and its square
        self.S_c2 = 0.0
        self.W = 0.0
        self.n_revs = 0

    def _dot(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """``A' B`` over the states, from their kept rfft bins (Parseval)."""
        return np.real(np.conj(A).T @ (self.w[:, None] * B))

    def update(self, I_ref: np.ndarray, tau: np.ndarray) -> None:
        """Add one revolution: its reference table ``I_ref`` (n_enc, 3) A as the drive
        holds it and the observer's torque ``tau`` (n_enc,) per encoder state."""
        IK = np.asarray(I_ref, dtype=float) * self.K  # the alpha columns of eq. 5.7
        tau = np.asarray(tau, dtype=float)
        if IK.shape != self.K.shape or tau.shape != (self.n,) or not np.all(np.isfinite(tau)):
            raise ValueError("I_ref must be (n_enc, 3) and tau one finite value per state")
        nb = self.max_order + 1
        Z = np.fft.rfft(np.vstack([IK.T, tau]), axis=1)[:, :nb].T  # the kept orders
        Zx = np.concatenate([Z[:, :3], self.FK], axis=1)  # X = [I_ref • K, K]
        Zt = Z[:, 3:]
        # X' M X = X'X - (Qv'X)'(Qv'X) + (Qk'X)'(Qk'X): off span{1, K}, plus K less its mean
        vx, vt = self._dot(self.Fv, Zx), self._dot(self.Fv, Zt)
        kx, kt = self._dot(self.Fk, Zx), self._dot(self.Fk, Zt)
        lam = self.lam
        self.S_xx = lam * self.S_xx + self._dot(Zx, Zx) - vx.T @ vx + kx.T @ kx
        self.S_xt = lam * self.S_xt + (self._dot(Zx, Zt) - vx.T @ vt + kx.T @ kt)[:, 0]
        self.S_x = lam * self.S_x + Zx
        self.S_t = lam * self.S_t + Zt[:, 0]
        dc = np.real(Zx[0, :3])  # the DC bin: each phase's commanded torque summed
        self.S_w = lam * self.S_w + dc
        c = float(dc.sum()) / self.n
        self.S_c = lam * self.S_c + c
        self.S_c2 = lam * self.S_c2 + c * c
        self.W = lam * self.W + 1.0
        self.n_revs += 1

    @property
    def torque_spread(self) -> float:
        """The weighted standard deviation of the revolutions' commanded torque (Nm):
        what separates alpha from the cogging."""
        if self.W == 0.0:
            return 0.0
        m = self.S_c / self.W
        return float(np.sqrt(max(self.S_c2 / self.W - m * m, 0.0)))

    def solve(self, *, fix_alpha: bool = False) -> Estimate:
        """alpha, beta and the cogging from what has been seen (ValueError before any
        revolution, or when the runs cannot separate them: one torque only). With
        ``fix_alpha`` the current scaling is taken as ``epsilon`` in every phase and only
        beta and the cogging are estimated (what one torque set-point can tell)."""
        if self.n_revs == 0:
            raise ValueError("no revolution seen yet")
        Xb, tb = self.S_x / self.W, self.S_t / self.W
        vx, vt = self._dot(self.Fv, Xb), self._dot(self.Fv, tb[:, None])
        A = self.S_xx - self.W * (self._dot(Xb, Xb) - vx.T @ vx)
        b = self.S_xt - self.W * (self._dot(Xb, tb[:, None]) - vx.T @ vt)[:, 0]
        w = self.S_w / float(np.sum(self.S_w))
        # alpha = epsilon 1 + Q u with w·Q = 0: the dynamic sensor's missing common mode
        Q = np.linalg.svd(w[None, :])[2][1:].T
        Tm = np.zeros((6, 5))
        Tm[:3, :2] = Q
        Tm[3:, 2:] = np.eye(3)
        if fix_alpha:
            Tm = Tm[:, 2:]
        y0 = np.concatenate([np.full(3, self.epsilon), np.zeros(3)])
        H = Tm.T @ A @ Tm
        g = Tm.T @ (b - A @ y0)
        s = np.linalg.svd(H, compute_uv=False)
        if not fix_alpha and self.torque_spread < MIN_SPREAD:
            raise ValueError(
                f"the revolutions seen span {self.torque_spread:.3f} Nm of commanded torque "
                f"(under {MIN_SPREAD} Nm): alpha cannot be told from the cogging"
            )
        if not s[-1] > 1e-10 * s[0]:
            raise ValueError(
                "the revolutions seen cannot separate alpha from the cogging: they need "
                "two torque set-points or more within the estimator's memory"
            )
        theta = y0 + Tm @ np.linalg.solve(H, g)
        Zz = np.where(self.cog_bins, tb - Xb @ theta, 0.0)  # the cogging orders (§7.5.2)
        full = np.zeros(self.n // 2 + 1, dtype=complex)
        full[: Zz.size] = Zz
        cog = np.fft.irfft(full, n=self.n)
        return Estimate(
            alpha=theta[:3].copy(),
            beta=theta[3:].copy(),
            tau_cog=cog,
            epsilon=self.epsilon,
            revolutions=self.n_revs,
        )
