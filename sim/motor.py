"""PMAC motor description on mechanical-position tables.

The model is the thesis's general motor equation (§2.1.2): the torque is
``tau = sum_p i_p k_p + tau_cog`` (eq. 2.3), with ``k_p`` the normalised back EMF
of phase p (V·s/rad, eq. 2.2) and ``tau_cog`` the cogging torque, both functions of
the *mechanical* rotor position. Everything here lives on tables indexed by the
mechanical encoder state, shape ``(n_enc, 3)`` for per-phase quantities, so per-phase
imbalance and once-per-revolution variation can be represented — and the frequency
domain method's assumptions (§2.5.1: identical phases 120° apart, identical electrical
revolutions) can be broken on purpose.

Conventions: ``theta`` is the mechanical angle in rad, ``theta_e = P * theta`` the
electrical angle (eq. 2.4). Phase b lags phase a by 120 electrical degrees and phase c
leads it: ``k_b(theta_e) = k_a(theta_e - 2π/3)``, ``k_c(theta_e) = k_a(theta_e + 2π/3)``
(§2.5.2).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .harmonics import Harmonic, check_order, fourier_series, harmonic_terms
from .memo import Memo, content_key

PHASE_SHIFT = np.array([0.0, 2.0 * np.pi / 3.0, -2.0 * np.pi / 3.0])
"""Electrical lag of phases a, b, c relative to phase a (rad), §2.5.2."""


def _as_readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float, copy=True)
    a.flags.writeable = False
    return a


def _check_finite(name: str, a: np.ndarray) -> None:
    if not np.all(np.isfinite(a)):
        bad = int(np.size(a) - np.count_nonzero(np.isfinite(a)))
        raise ValueError(f"{name}: {bad} value(s) are NaN or infinite")


@dataclass(frozen=True, kw_only=True, slots=True)
class Motor:
    """A PMAC motor on mechanical encoder-state tables.

    Parameters
    ----------
    P : int
        Number of pole pairs (eq. 2.4: ``theta_e = P theta``).
    K : ndarray, shape (n_enc, 3)
        Normalised back EMF ``k_{theta,p}`` per phase (V·s/rad), indexed ``[enc, phase]``
        by mechanical encoder state (eq. 2.2).
    tau_cog : ndarray, shape (n_enc,), optional
        Cogging torque ``tau^cog_theta`` (Nm); zeros when omitted (eq. 2.3).
    name : str
        A label for reports.
    """

    P: int
    K: np.ndarray
    tau_cog: np.ndarray = field(default=None)  # type: ignore[assignment]
    name: str = "motor"

    def __post_init__(self) -> None:
        if isinstance(self.P, bool) or not isinstance(self.P, int | np.integer):
            raise ValueError(f"P (pole pairs) must be an integer, got {self.P!r}")
        if self.P <= 0:
            raise ValueError(f"P (pole pairs) must be positive, got {self.P}")
        K = np.asarray(self.K, dtype=float)
        if K.ndim != 2 or K.shape[1] != 3:
            raise ValueError(f"K must have shape (n_enc, 3), got {K.shape}")
        n_enc = K.shape[0]
        if n_enc < 8:
            raise ValueError(f"K: at least 8 encoder states are needed, got {n_enc}")
        if n_enc % self.P != 0:
            raise ValueError(
                f"K: encoder states per revolution ({n_enc}) must be divisible by the "
                f"pole pairs ({self.P}) so that every electrical revolution has the same "
                "number of states"
            )
        _check_finite("K", K)
        if self.tau_cog is None:
            tau_cog = np.zeros(n_enc)
        else:
            tau_cog = np.asarray(self.tau_cog, dtype=float)
            if tau_cog.shape != (n_enc,):
                raise ValueError(
                    f"tau_cog must have shape ({n_enc},) to match K, got {tau_cog.shape}"
                )
            _check_finite("tau_cog", tau_cog)
        object.__setattr__(self, "P", int(self.P))
        object.__setattr__(self, "K", _as_readonly(K))
        object.__setattr__(self, "tau_cog", _as_readonly(tau_cog))

    @property
    def n_enc(self) -> int:
        """Encoder states per mechanical revolution."""
        return self.K.shape[0]

    @property
    def theta(self) -> np.ndarray:
        """Mechanical angle of each encoder state (rad)."""
        return encoder_angle(self.n_enc)

    @property
    def theta_e(self) -> np.ndarray:
        """Electrical angle of each encoder state (rad), eq. 2.4."""
        return self.P * self.theta

    def replace(self, **changes) -> Motor:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def with_cogging(self, tau_cog: np.ndarray | None) -> Motor:
        """The same back EMF with another cogging table (``None``: none)."""
        return self.replace(tau_cog=tau_cog)


def encoder_angle(n_enc: int) -> np.ndarray:
    """Mechanical angle (rad) of the encoder states ``0 .. n_enc-1``."""
    return 2.0 * np.pi * np.arange(n_enc) / n_enc


# ----------------------------------------------------------------------------------------
# Tables synthesised from harmonics (sim.harmonics reads and sums the series)


def _per_phase(value, name: str, default: float) -> np.ndarray:
    if value is None:
        return np.full(3, default)
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numbers, one per phase, got {value!r}") from None
    if v.shape == ():
        v = np.full(3, float(v))
    if v.shape != (3,):
        raise ValueError(f"{name} must be one value per phase (3), got shape {v.shape}")
    _check_finite(name, v)
    return v


def emf_from_harmonics(
    *,
    P: int,
    harmonics: Iterable[Harmonic | Sequence[float] | dict],
    n_enc: int = 4096,
    scale: Sequence[float] | None = None,
    shift_deg: Sequence[float] | None = None,
) -> np.ndarray:
    """Back-EMF table from electrical harmonics, with per-phase imbalance (§4.3.3).

    ``k_p(theta_e) = scale_p * sum_n A_n sin(n (theta_e - s_p + shift_p) + phi_n)`` with
    ``s_p`` the nominal 0, +120°, -120° lag of phase p.

    Parameters
    ----------
    P : int
        Pole pairs.
    harmonics : iterable
        ``(order, amplitude V·s/rad, phase_deg)`` in electrical orders.
    n_enc : int
        Encoder states per mechanical revolution.
    scale : 3 floats, optional
        Per-phase magnitude factor (fig. 4.3 scales phase b by 0.97–1.03).
    shift_deg : 3 floats, optional
        Per-phase phase shift in electrical degrees, positive = leading (fig. 4.4).

    Returns
    -------
    ndarray, shape (n_enc, 3)
    """
    terms = harmonic_terms(harmonics, "harmonics")
    if check_order(P, "P (pole pairs)") <= 0:
        raise ValueError(f"P (pole pairs) must be a positive integer, got {P!r}")
    if check_order(n_enc, "n_enc") < 8:
        raise ValueError(f"n_enc must be an integer of at least 8, got {n_enc!r}")
    P, n_enc = int(P), int(n_enc)
    nyq = n_enc // (2 * P)
    too_high = [h.order for h in terms if h.order >= nyq]
    if too_high:
        raise ValueError(
            f"harmonics: electrical orders {too_high[:5]} are at or above the encoder's limit "
            f"{nyq} (n_enc / 2P)"
        )
    sc = _per_phase(scale, "scale", 1.0)
    sh = np.deg2rad(_per_phase(shift_deg, "shift_deg", 0.0))
    theta_e = P * encoder_angle(int(n_enc))
    K = np.empty((int(n_enc), 3))
    for p in range(3):
        K[:, p] = sc[p] * fourier_series(theta_e - PHASE_SHIFT[p] + sh[p], terms)
    return K


def trapezoid_harmonics(
    *, k_peak: float = 1.0, rise_deg: float = 30.0, n_max: int = 17
) -> list[Harmonic]:
    """Odd sine harmonics of a half-wave symmetric trapezoid (§4.3.2).

    The ideal wave rises linearly from 0 to ``k_peak`` over ``rise_deg`` electrical
    degrees, stays flat, and falls symmetrically (the thesis: rise 0–30°, fall 150–180°).
    Its Fourier series has only odd sine terms, ``b_n = 4 k_peak sin(n a) / (pi n^2 a)``
    with ``a`` the rise angle in rad; the series is cut after ``n_max``.
    """
    if not 0.01 <= rise_deg <= 90.0:
        raise ValueError(f"rise_deg must be in [0.01, 90] electrical degrees, got {rise_deg}")
    if not 1 <= check_order(n_max, "n_max") <= 199:
        raise ValueError(f"n_max must be an integer in 1..199, got {n_max!r}")
    a = np.deg2rad(rise_deg)
    return [
        Harmonic(order=n, amplitude=4.0 * k_peak * np.sin(n * a) / (np.pi * n**2 * a))
        for n in range(1, n_max + 1, 2)
    ]


def ideal_trapezoid(theta_e: np.ndarray, *, k_peak: float = 1.0, rise_deg: float = 30.0):
    """The ideal (untruncated) trapezoid of §4.3.2, for truncation-error checks."""
    a = np.deg2rad(rise_deg)
    x = np.mod(theta_e, 2 * np.pi)
    half = np.where(x < np.pi, 1.0, -1.0)
    y = np.mod(x, np.pi)
    ramp = np.minimum(np.minimum(y, np.pi - y) / a, 1.0)
    return k_peak * half * ramp


def cogging_from_harmonics(
    *,
    P: int,
    harmonics: Iterable[Harmonic | Sequence[float] | dict],
    n_enc: int = 4096,
    orders: str = "electrical",
) -> np.ndarray:
    """Cogging-torque table from harmonics (Nm) in electrical or mechanical orders.

    With ``orders="electrical"`` the term of order n has ``n P`` periods per mechanical
    revolution (§3.2.1: the test motor's fundamental is the 6th electrical, 48th mechanical).
    """
    terms = harmonic_terms(harmonics, "cogging harmonics")
    if check_order(P, "P (pole pairs)") <= 0:
        raise ValueError(f"P (pole pairs) must be a positive integer, got {P!r}")
    if orders not in ("electrical", "mechanical"):
        raise ValueError(f"orders must be 'electrical' or 'mechanical', got {orders!r}")
    angle = encoder_angle(int(n_enc)) * (P if orders == "electrical" else 1)
    limit = n_enc // (2 * P) if orders == "electrical" else n_enc // 2
    too_high = [h.order for h in terms if h.order >= limit]
    if too_high:
        raise ValueError(
            f"cogging harmonics: {orders} orders {too_high[:5]} are at or above the encoder's "
            f"limit {limit}"
        )
    return fourier_series(angle, terms)


# ----------------------------------------------------------------------------------------
# Constructors


def sinusoidal(
    *, P: int, k_peak: float, n_enc: int = 4096, tau_cog=None, name: str = "sinusoidal"
) -> Motor:
    """Balanced sinusoidal back EMF of peak ``k_peak`` (V·s/rad), §4.3.1."""
    K = emf_from_harmonics(P=P, harmonics=[(1, k_peak, 0.0)], n_enc=n_enc)
    return Motor(P=P, K=K, tau_cog=tau_cog, name=name)


def trapezoidal(
    *,
    P: int,
    k_peak: float = 1.0,
    rise_deg: float = 30.0,
    n_max: int = 17,
    n_enc: int = 4096,
    scale=None,
    shift_deg=None,
    tau_cog=None,
    name: str = "trapezoidal",
) -> Motor:
    """Trapezoidal back EMF as odd harmonics up to ``n_max`` (§4.3.2: 30°, 17th)."""
    K = emf_from_harmonics(
        P=P,
        harmonics=trapezoid_harmonics(k_peak=k_peak, rise_deg=rise_deg, n_max=n_max),
        n_enc=n_enc,
        scale=scale,
        shift_deg=shift_deg,
    )
    return Motor(P=P, K=K, tau_cog=tau_cog, name=name)


def from_harmonics(
    *,
    P: int,
    harmonics,
    n_enc: int = 4096,
    scale=None,
    shift_deg=None,
    cogging=None,
    cogging_orders: str = "electrical",
    name: str = "harmonic",
) -> Motor:
    """Motor from back-EMF harmonics (electrical) and optional cogging harmonics."""
    K = emf_from_harmonics(P=P, harmonics=harmonics, n_enc=n_enc, scale=scale, shift_deg=shift_deg)
    tau_cog = (
        None
        if not cogging
        else cogging_from_harmonics(P=P, harmonics=cogging, n_enc=n_enc, orders=cogging_orders)
    )
    return Motor(P=P, K=K, tau_cog=tau_cog, name=name)


def resample_periodic(x: np.ndarray, n_out: int) -> np.ndarray:
    """Band-limited resampling of one period of a periodic table to ``n_out`` states."""
    from scipy.signal import resample

    x = np.asarray(x, dtype=float)
    if x.shape[0] == n_out:
        return x.copy()
    return resample(x, n_out, axis=0)


# ----------------------------------------------------------------------------------------
# The thesis's test motor (chapters 6 and 7)

CDU_EMF_HARMONICS = (
    # (electrical order, relative amplitude, phase_deg): odd harmonics of a shape between a
    # sinusoid and a trapezoid, significant up to the 9th, ~0.2 % RMS beyond (figs 7.10, 7.11).
    (1, 1.0, 0.0),
    (3, 0.09, 0.0),
    (5, 0.03, 180.0),
    (7, 0.012, 0.0),
    (9, 0.008, 180.0),
    (11, 0.0017, 0.0),
    (13, 0.0009, 180.0),
)
CDU_COGGING_HARMONICS = (
    # (electrical order, relative amplitude, phase_deg): dominated by the multiples of the
    # 6th electrical (48 slots / 8 pole pairs, §3.2.1, §7.4.3, fig. 7.16), with smaller
    # multiples of the 2nd. The 18th stays small: with the back EMF cut after the 9th
    # (§7.4.2) the FDM can only cancel it through the 9th current and back-EMF harmonics
    # (Table 2.1), and the thesis's FDM currents stayed inside the 25 A sensor range (§6.4.2).
    (6, 1.0, 0.0),
    (12, 0.18, 40.0),
    (18, 0.015, 90.0),
    (2, 0.08, 70.0),
    (4, 0.06, -30.0),
    (8, 0.05, 15.0),
    (10, 0.03, -60.0),
)


CDU_COGGING_RMS = 0.474
"""True RMS of the cdu preset's cogging (Nm), identified from Table 7.2: the RMS at which
the TDM's RMS current exceeds SIN's by the thesis's 2.8 %, as the mean of the per-set-point
increases over 1–5 Nm (fig. 7.27 plots them per set-point), with the tables delivering the
set-point as true torque and compensating the true cogging (this project's calibrated
tables, eq. 5.15 at epsilon tau_ref). Every method is homogeneous of degree -1 in the back
EMF's scale, so the increase does not depend on it; it depends on the cogging against the
torque and, by about -0.3 % (TDM without cogging uses that much less than SIN), on the
back EMF's shape. PLM's and TDM*'s increases (3.6 and 3.4 %) give the same RMS within 6 %.

Two other readings of Table 7.2 need more cogging: eq. 5.15 taken literally (the tables
deliver 1/epsilon of the set-point, so the cogging current is the cogging *as measured*
against the torque) gives 0.59 Nm true; the ratio of the operating range's average RMS
currents gives 0.66 Nm. Either puts the measured cogging's peak (0.75 Nm or more) well
outside fig. 7.12's ±0.6 Nm axis, which this reading alone respects.
:func:`sim.studies.cogging_rms_for_current_increase` recomputes it (0.4744, rounded down)."""
CDU_COGGING_MINOR = 0.68
"""Common scale of the preset's harmonics other than the 6th (in steps of 0.01): the
largest that keeps the cogging as measured (0.8 of the truth, §7.5.1) inside fig. 7.12's
±0.6 Nm at the identified RMS."""


@dataclass(frozen=True, kw_only=True, slots=True)
class CduPreset:
    """The cdu preset's series in physical units: what :func:`cdu_motor` synthesises and
    what a production line varies motor by motor (:mod:`sim.campaign.production_spread`).

    Parameters
    ----------
    P : int
        Pole pairs (8).
    emf : tuple of (int, float, float)
        Back-EMF harmonics ``(electrical order, V·s/rad, phase_deg)`` of peak ``k_peak``.
    scale, shift_deg : tuple of 3 floats
        The winding's per-phase imbalance (§4.3.3): magnitude factor and shift
        (electrical degrees).
    cogging_shape : tuple of (int, float, float)
        Cogging harmonics ``(electrical order, relative amplitude, phase_deg)``, those
        other than the 6th scaled by ``cog_minor``.
    cogging_gain : float
        Nm per unit of ``cogging_shape``: the true RMS ``cog_rms``.
    """

    P: int
    emf: tuple[tuple[int, float, float], ...]
    scale: tuple[float, float, float]
    shift_deg: tuple[float, float, float]
    cogging_shape: tuple[tuple[int, float, float], ...]
    cogging_gain: float

    @property
    def cogging(self) -> tuple[tuple[int, float, float], ...]:
        """Cogging harmonics ``(electrical order, Nm, phase_deg)``."""
        return tuple((n, float(a * self.cogging_gain), ph) for n, a, ph in self.cogging_shape)


def cdu_preset(
    *,
    k_peak: float = 0.13,
    cog_rms: float = CDU_COGGING_RMS,
    cog_minor: float = CDU_COGGING_MINOR,
) -> CduPreset:
    """The cdu preset's series (:func:`cdu_motor` describes them), their peak and RMS
    found on a fixed fine grid of 8192 states, so every resolution has the same motor."""
    P, fine = 8, 8192
    raw = emf_from_harmonics(P=P, harmonics=CDU_EMF_HARMONICS, n_enc=fine)
    amp = k_peak / np.max(np.abs(raw[:, 0]))
    if not (math.isfinite(cog_rms) and cog_rms >= 0 and math.isfinite(cog_minor)):
        raise ValueError(f"cdu_motor: cog_rms must be >= 0 and finite, got {cog_rms!r}")
    ch = tuple((n, a if n == 6 else cog_minor * a, ph) for n, a, ph in CDU_COGGING_HARMONICS)
    fine_cog = cogging_from_harmonics(P=P, harmonics=ch, n_enc=fine)
    return CduPreset(
        P=P,
        emf=tuple((n, float(a * amp), ph) for n, a, ph in CDU_EMF_HARMONICS),
        scale=(1.0, 0.996, 1.003),
        shift_deg=(0.0, 0.25, -0.15),
        cogging_shape=ch,
        cogging_gain=float(cog_rms / np.std(fine_cog)),
    )


def cdu_motor(
    *,
    n_enc: int = 4096,
    k_peak: float = 0.13,
    cog_rms: float = CDU_COGGING_RMS,
    cog_minor: float = CDU_COGGING_MINOR,
) -> Motor:
    """A motor resembling the thesis's test motor (§6.1, §7.4.2, §7.4.3).

    16 poles (P = 8), 48 slots, a 4096-state encoder; normalised back EMF of peak about
    0.13 V·s/rad (fig. 7.3) made of odd harmonics significant up to the 9th electrical
    (figs 7.10, 7.11), with a small per-phase imbalance that a real winding has; cogging
    dominated by the 6th electrical harmonic with smaller multiples of the 2nd (figs 7.12,
    7.16), of true RMS ``cog_rms`` (Table 7.2, :data:`CDU_COGGING_RMS`): 0.75 Nm peak, just
    inside fig. 7.12's ±0.6 Nm axis as the 0.8 torque sensor measures it. ``cog_minor``
    scales the harmonics other than the 6th
    (:data:`CDU_COGGING_MINOR`). ``k_peak`` (V·s/rad) sets the back EMF's peak
    (:func:`cdu_preset` gives the series).

    A Motor is immutable (read-only tables), so each process builds each preset once and
    hands out the same object.
    """
    key = content_key(n_enc, k_peak, cog_rms, cog_minor)
    return _CDU.get(key, lambda: _cdu_motor(n_enc, k_peak, cog_rms, cog_minor))


_CDU: Memo[Motor] = Memo("cdu_motor", 8)


def _cdu_motor(n_enc: int, k_peak: float, cog_rms: float, cog_minor: float) -> Motor:
    pre = cdu_preset(k_peak=k_peak, cog_rms=cog_rms, cog_minor=cog_minor)
    K = emf_from_harmonics(
        P=pre.P, harmonics=pre.emf, n_enc=n_enc, scale=pre.scale, shift_deg=pre.shift_deg
    )
    tau_cog = cogging_from_harmonics(P=pre.P, harmonics=pre.cogging_shape, n_enc=n_enc)
    tau_cog *= pre.cogging_gain
    return Motor(P=pre.P, K=K, tau_cog=tau_cog, name="cdu")


PRESETS = {
    "cdu": cdu_motor,
}
