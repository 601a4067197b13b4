"""The decoupling's linear algebra: projections and a least squares that explains its rank.

:func:`project` is ``Q (Q^T A)``, summed in a fixed order; :func:`solve` scales the columns,
solves by the SVD and, when the design is rank deficient, hands a null vector to the
caller's ``explain`` for the message (:func:`describe` names its parameters).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit


def orth(B: np.ndarray) -> np.ndarray:
    """An orthonormal basis of the columns of ``B`` (those of a numerically full rank)."""
    Q, R = np.linalg.qr(B)
    d = np.abs(np.diag(R))
    return Q[:, d > 1e-10 * max(float(d.max()), 1e-300)]


def project(Q: np.ndarray, A: np.ndarray) -> np.ndarray:
    """Projection of the columns of A (..., n, k) onto span(Q), Q (n, q) orthonormal.

    ``Q (Q^T A)``: numpy's einsum adds the terms of both sums one after another from
    zero; for ``k > 1`` :func:`_project_sequential` makes the same additions in the same
    order in compiled code (the same numbers, a few times faster); a single column goes
    through einsum, which sums it another way.
    """
    if A.ndim >= 2 and A.shape[-1] > 1 and A.size:
        A3 = np.ascontiguousarray(A, dtype=float).reshape(-1, *A.shape[-2:])
        return _project_sequential(np.ascontiguousarray(Q, dtype=float), A3).reshape(A.shape)
    return np.einsum("ni,...ik->...nk", Q, np.einsum("ni,...nk->...ik", Q, A))


@njit(cache=True, nogil=True)
def _project_sequential(Q, A):
    """``einsum("ni,rik->rnk", Q, einsum("ni,rnk->rik", Q, A))`` summed term by term."""
    n, q = Q.shape
    r, _, k = A.shape
    c = np.zeros((r, q, k))
    for j in range(r):
        for m in range(n):
            for i in range(q):
                qv = Q[m, i]
                for h in range(k):
                    c[j, i, h] += qv * A[j, m, h]
    out = np.zeros((r, n, k))
    for j in range(r):
        for m in range(n):
            for i in range(q):
                qv = Q[m, i]
                for h in range(k):
                    out[j, m, h] += qv * c[j, i, h]
    return out


def solve(A: np.ndarray, b: np.ndarray, *, explain) -> tuple[np.ndarray, int, float]:
    """Least squares with column scaling and an explained rank check."""
    scale = np.sqrt(np.sum(A * A, axis=0))
    zero = scale <= 1e-300
    scale = np.where(zero, 1.0, scale)
    As = A / scale
    U, s, Vt = np.linalg.svd(As, full_matrices=False)
    tol = 1e-9 * max(float(s[0]), 1e-300)
    rank = int(np.sum(s > tol))
    cond = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
    if rank < A.shape[1] or np.any(zero):
        null = Vt[-1] / scale
        null = null / np.max(np.abs(null))
        raise ValueError(explain(null))
    u = Vt.T @ ((U.T @ b) / s)
    return u / scale, rank, cond


def describe(null: np.ndarray, names: Sequence[str]) -> str:
    """A null vector as the combination of the named parameters it moves together."""
    parts = [f"{v:+.2f}·{n}" for v, n in zip(null, names, strict=True) if abs(v) > 0.05]
    return " ".join(parts)
