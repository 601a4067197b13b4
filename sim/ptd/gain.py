"""System gain epsilon by harmonic injection (§5.4, §7.5.1, figs 7.17–7.18).

A PRCW method commands an electromagnetic torque with a spectrum of injected harmonics
(§5.4.2); the input A is that commanded torque ``sum_p i_ref,p k_p`` as a position series
over several revolutions, the output B the measured torque. The frequency response is
``H1 = G_AB / G_AA`` (eq. 5.29) from Welch-averaged spectra with one revolution per
segment (MATLAB's tfestimate, §5.4.3), so every bin is a mechanical order; the coherence
is ``|G_AB|^2 / (G_AA G_BB)`` (eq. 5.30). Orders where the pulsating torque from current
imbalance and cogging dominates give peaks (fig. 7.17) and are left out: the thesis
removed "all harmonics that were multiples of 8" — in fig. 7.17's mechanical numbering
for the 8-pole-pair motor these are the electrical harmonics, where cogging (multiples of
the 2nd electrical) and imbalance ripple live; the excluded multiple is a parameter. The
gain is the least-squares real constant through the kept H (fig. 7.18; about 0.8).

With a dynamic sensor ``H = sum_p w_p alpha_p`` (the torque-share-weighted alpha), which is
the epsilon that :func:`sim.ptd.decouple.decouple` needs. Injected phases that change from
table to table decorrelate the uninjected ripple from the input, so coherence then
measures what it should.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import signal

from ..memo import Memo, content_key
from ..methods import reference_current
from ..motor import Motor, encoder_angle
from ..torque import electromagnetic_torque


@dataclass(frozen=True, kw_only=True, slots=True)
class SystemGain:
    """Frequency response of measured to commanded torque (§5.4, fig. 7.18).

    Parameters
    ----------
    order : ndarray of int
        Kept mechanical orders.
    H : ndarray of complex
        ``H1 = G_AB / G_AA`` at the kept orders (eq. 5.29).
    coherence : ndarray
        ``gamma^2`` at the kept orders (eq. 5.30).
    epsilon : float
        Least-squares gain through the kept H (dimensionless).
    order_all, H_all, coherence_all : ndarrays
        The same at every order 1 .. n_enc/2 (fig. 7.17).
    excluded : ndarray of int
        Orders left out (multiples of ``exclude_multiple``).
    fit : str
        ``real`` (least-squares real gain) or ``magnitude``.
    n_segments : int
        Revolutions averaged.
    powered : ndarray of bool or None
        Which of ``order_all`` carry commanded torque (the orders fig. 7.17 draws).
    """

    order: np.ndarray
    H: np.ndarray
    coherence: np.ndarray
    epsilon: float
    order_all: np.ndarray
    H_all: np.ndarray
    coherence_all: np.ndarray
    excluded: np.ndarray
    fit: str
    n_segments: int
    powered: np.ndarray | None = None

    @property
    def magnitude(self) -> np.ndarray:
        """|H| at the kept orders."""
        return np.abs(self.H)

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase of H at the kept orders (degrees; 0 for a pure gain)."""
        return np.rad2deg(np.angle(self.H))

    def summary(self) -> dict:
        """Plain-dict summary."""
        return {
            "epsilon": self.epsilon,
            "orders_kept": int(self.order.size),
            "magnitude_spread": float(np.std(self.magnitude)),
            "max_abs_phase_deg": float(np.max(np.abs(self.phase_deg))),
            "min_coherence": float(np.min(self.coherence)),
            "n_segments": self.n_segments,
        }


def injection_tables(
    estimate: Motor,
    *,
    tau_ref: float = 3.0,
    method: str = "tdm",
    orders: Sequence[int] | None = None,
    amplitude: float = 0.05,
    n_tables: int = 8,
    seed: int = 0,
    cogging: bool = True,
    star: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Reference tables that inject torque harmonics through a PRCW method (§5.4.2).

    ``tau_ref(θ) = tau_ref - tau_cog*(θ) + sum_m a sin(m θ + phi_m)`` with random phases,
    new for each table. The method's own cogging input carries the injection.

    Parameters
    ----------
    estimate : Motor
        The controller's estimate (K, and the cogging estimate if ``cogging``).
    orders : ints, optional
        Mechanical orders to inject (default 1 .. 140, the range of fig. 7.17).
    amplitude : float
        Peak of each injected harmonic (Nm).
    n_tables : int
        Tables with independent phases.

    Returns
    -------
    I_ref : ndarray, shape (n_tables, n_enc, 3)
        Tables (A).
    tau_em : ndarray, shape (n_tables, n_enc)
        The commanded electromagnetic torque ``sum_p i_p k_p`` of each (Nm).
    """
    n = estimate.n_enc
    base = estimate.tau_cog if cogging else np.zeros(n)
    inj = injection_pattern(n, orders=orders, amplitude=amplitude, n_tables=n_tables, seed=seed)
    tables = [
        reference_current(estimate, method, tau_ref, star=star, tau_cog=base - x) for x in inj
    ]
    I = np.stack(tables)
    return I, electromagnetic_torque(I, estimate.K)  # eq. 2.2


def injection_pattern(
    n_enc: int,
    *,
    orders: Sequence[int] | None = None,
    amplitude: float = 0.05,
    n_tables: int = 8,
    seed: int = 0,
) -> np.ndarray:
    """The injected torque of each table of :func:`injection_tables`,
    ``sum_m a sin(m θ + phi_m)`` with the phases of each table drawn in turn from
    ``default_rng(seed)`` (§5.4.2).

    The pattern is the test program, not the motor: it depends on these arguments alone,
    so it is computed once per process for each of them (the same numbers every time) and
    returned read-only.

    Returns
    -------
    ndarray, shape (n_tables, n_enc)
        Injected torque at each encoder state (Nm).
    """
    n = int(n_enc)
    orders = np.arange(1, min(141, n // 2)) if orders is None else np.asarray(orders, int)
    if orders.size == 0 or np.any(orders < 1) or np.any(orders >= n // 2):
        raise ValueError(f"orders must lie in 1 .. {n // 2 - 1}")
    args = (n, orders, amplitude, int(n_tables), seed)
    if not (isinstance(seed, int | np.integer) and not isinstance(seed, bool)):
        return _pattern(*args)  # a generator or a seed sequence: drawn afresh
    key = content_key(n, orders, float(amplitude), int(n_tables), int(seed))
    return _PATTERNS.get(key, lambda: _pattern(*args))


_PATTERNS: Memo[np.ndarray] = Memo("injection_pattern", 8)


def _pattern(n: int, orders: np.ndarray, amplitude: float, n_tables: int, seed) -> np.ndarray:
    orders_a = orders
    rng = np.random.default_rng(seed)
    theta = encoder_angle(n)
    out = np.empty((n_tables, n))
    for j in range(n_tables):
        ph = rng.uniform(0.0, 2.0 * np.pi, orders_a.size)
        out[j] = amplitude * np.sin(orders_a[None, :] * theta[:, None] + ph[None, :]).sum(axis=1)
    out.flags.writeable = False
    return out


def system_gain(
    tau_em,
    tau_meas,
    *,
    n_enc: int,
    P: int,
    exclude_multiple: int | None = None,
    orders: Sequence[int] | None = None,
    min_coherence: float = 0.9,
    fit: str = "real",
) -> SystemGain:
    """Estimate the system gain from commanded and measured torque (§5.4, §7.5.1).

    Parameters
    ----------
    tau_em, tau_meas : arrays
        Commanded electromagnetic torque (input A) and measured torque (output B) as
        position series of whole revolutions, one sample per encoder state: shape
        (n_rev * n_enc,) or (n_rev, n_enc) (Nm).
    n_enc : int
        Encoder states per revolution: the Welch segment length.
    P : int
        Pole pairs; the default excluded multiple (fig. 7.18: multiples of 8).
    exclude_multiple : int, optional
        Leave out the mechanical orders that are its multiples (default P).
    orders : ints, optional
        Orders to consider (default: those where the input has power).
    min_coherence : float
        Kept orders need at least this coherence (fig. 7.17: "very close to 1"; at 0.5 a
        single order dominated by cogging slipped in on the simulated rig and gave
        epsilon = 1.03 instead of 0.80).
    fit : {"real", "magnitude"}
        Least-squares real gain through complex H, or through |H|.
    """
    A = np.asarray(tau_em, dtype=float).reshape(-1)
    B = np.asarray(tau_meas, dtype=float).reshape(-1)
    _check_series(A, B, n_enc, fit)
    order_all, H_all, coh_all, G_aa = _response(A, B, n_enc)
    powered = G_aa > 1e-8 * max(float(np.mean(A * A)), 1e-300) / n_enc  # an injected order
    mult = int(P if exclude_multiple is None else exclude_multiple)
    excluded = order_all[(order_all % mult == 0) & powered] if mult > 0 else np.array([], int)
    keep = _kept_orders(order_all, coh_all, powered, mult, orders, min_coherence)
    H = H_all[keep]
    eps = float(np.mean(H.real)) if fit == "real" else float(np.mean(np.abs(H)))
    return SystemGain(
        order=order_all[keep],
        H=H,
        coherence=coh_all[keep],
        epsilon=eps,
        order_all=order_all,
        H_all=H_all,
        coherence_all=coh_all,
        excluded=excluded,
        fit=fit,
        n_segments=A.size // n_enc,
        powered=powered,
    )


def _check_series(A: np.ndarray, B: np.ndarray, n_enc: int, fit: str) -> None:
    """Refuse input and output series that are not whole, finite revolutions alike."""
    if A.shape != B.shape:
        raise ValueError(f"tau_em and tau_meas differ in length ({A.size} vs {B.size})")
    if A.size < 2 * n_enc or A.size % n_enc:
        raise ValueError(
            f"system gain needs at least two whole revolutions of {n_enc} states "
            f"(got {A.size} samples)"
        )
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise ValueError("tau_em and tau_meas must be finite")
    if fit not in ("real", "magnitude"):
        raise ValueError(f"fit must be 'real' or 'magnitude', got {fit!r}")


def _response(A: np.ndarray, B: np.ndarray, n_enc: int):
    """Mechanical orders 1 .. n_enc/2 with ``H1`` (eq. 5.29), the coherence (eq. 5.30)
    and the input's spectrum ``G_AA``: Welch averages, one revolution per segment."""
    kw = dict(fs=n_enc, window="boxcar", nperseg=n_enc, noverlap=0, detrend="constant")
    f, G_ab = signal.csd(A, B, **kw)  # conj(A) B averaged over revolutions
    _, G_aa = signal.welch(A, **kw)
    _, G_bb = signal.welch(B, **kw)
    order_all = np.rint(f).astype(int)  # fs = n_enc: bin m is mechanical order m
    sel = order_all >= 1
    order_all, G_ab, G_aa, G_bb = order_all[sel], G_ab[sel], G_aa[sel], G_bb[sel]
    with np.errstate(divide="ignore", invalid="ignore"):
        H_all = G_ab / G_aa  # eq. 5.29
        coh_all = np.abs(G_ab) ** 2 / (G_aa * G_bb)  # eq. 5.30
    return order_all, H_all, coh_all, G_aa


def _kept_orders(order_all, coh_all, powered, mult: int, orders, min_coherence: float):
    """Which orders the gain is fitted through: powered, not multiples of ``mult``, among
    ``orders`` if given, coherent; a ValueError says why there are none."""
    keep = powered & ((order_all % mult != 0) if mult > 0 else True)
    if orders is not None:
        keep &= np.isin(order_all, np.asarray(orders, int))
    keep &= np.nan_to_num(coh_all) >= min_coherence
    if not np.any(keep):
        raise ValueError(
            "cannot estimate epsilon: the commanded torque has no power with coherence "
            f">= {min_coherence} at orders that are not multiples of {mult}; measure runs "
            "with injected torque harmonics (§5.4, §7.5.1) or give epsilon, the torque "
            "sensor's system gain (about 0.8 on the thesis's rig)"
        )
    return keep
