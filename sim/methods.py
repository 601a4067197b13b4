"""Programmed reference current waveform (PRCW) methods, chapter 2 and §4.2.1.

Every method maps a motor *estimate* (the back-EMF table ``K*`` and, when cogging is to
be compensated, a cogging table ``tau_cog*``), a reference torque and the star flag to a
reference-current table ``I_ref`` of shape ``(n_enc, 3)`` in A, indexed ``[enc, phase]``:

- ``sin``: sinusoidal current aligned with the back-EMF fundamental (the usual baseline).
- ``mcm``: current of the same shape as the back EMF, the minimum-current method (§4.2.1).
- ``fdm``: frequency domain method (§2.5, eqs 2.5–2.18).
- ``tdm``: time domain method (§2.6, eq. 2.27; eq. 2.39 with the star constraint).
- ``plm``: 'Park-like' method (§2.7, eqs 2.40–2.44), star by construction.

The controller is built from estimates, never from the plant: pass the estimate motor
here and evaluate the result on the true motor (``sim.evaluate``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .harmonic_limits import electrical_coefficients, fdm_limits
from .memo import Memo, content_key
from .motor import PHASE_SHIFT, Motor

# ----------------------------------------------------------------------------------------
# Electrical alignment shared by SIN, PLM and FDM


@dataclass(frozen=True, kw_only=True, slots=True)
class Alignment:
    """Orientation of the back EMF's positive-sequence fundamental.

    Parameters
    ----------
    phi : float
        Electrical angle (rad) such that the fundamental of phase p is
        ``A cos(theta_e - s_p - phi)``.
    sequence : int
        +1 when phase b lags phase a by 120° (the thesis's order), -1 for the reverse.
    amplitude : float
        ``A``, the fundamental's peak (V·s/rad).
    """

    phi: float
    sequence: int
    amplitude: float

    @property
    def shifts(self) -> np.ndarray:
        """Electrical lag ``s_p`` of each phase (rad)."""
        return self.sequence * PHASE_SHIFT


def alignment(motor: Motor) -> Alignment:
    """Find the back EMF's positive-sequence fundamental (phase, order, amplitude).

    A pure function of the back-EMF table: a process finds it once per table (keyed by
    its content, :mod:`sim.memo`) for every method and set-point that needs it.
    """
    return _ALIGNMENT.get(content_key(motor.P, motor.K), lambda: _alignment(motor))


def _alignment(motor: Motor) -> Alignment:
    c = np.fft.rfft(motor.K, axis=0)[motor.P] / motor.n_enc  # electrical fundamental, (3,)
    best = None
    for seq in (1, -1):
        # k_p = A cos(theta_e - s_p - phi)  =>  c_p = A/2 exp(-j (s_p + phi))
        z = np.mean(c * np.exp(1j * seq * PHASE_SHIFT))
        if best is None or abs(z) > abs(best[1]):
            best = (seq, z)
    seq, z = best
    if abs(z) <= 1e-12 * max(1.0, float(np.max(np.abs(motor.K)))):
        raise ValueError("K: the back EMF has no electrical fundamental to align a current to")
    return Alignment(phi=float(-np.angle(z)), sequence=seq, amplitude=float(2.0 * abs(z)))


_ALIGNMENT: Memo[Alignment] = Memo("methods.alignment", 16)
_Q_FRAME: Memo[tuple[np.ndarray, np.ndarray]] = Memo("methods q axis and k_q", 16)


def _q_frame(motor: Motor) -> tuple[np.ndarray, np.ndarray]:
    """The unit q-axis currents (:func:`q_axis`) and the back EMF's q component ``k_q``
    (:func:`park`, eq. 2.41) of the motor's own alignment, read-only and kept per
    back-EMF table: SIN and PLM need both at every set-point (eqs 2.42–2.44)."""

    def compute() -> tuple[np.ndarray, np.ndarray]:
        al = alignment(motor)
        u = q_axis(motor, al)
        k_q = park(motor, motor.K, al)[:, 1]
        u.flags.writeable = False
        k_q.flags.writeable = False
        return u, k_q

    return _Q_FRAME.get(content_key(motor.P, motor.K), compute)


def q_axis(motor: Motor, al: Alignment | None = None) -> np.ndarray:
    """Unit currents ``cos(theta_e - s_p - phi)``, shape (n_enc, 3): the q axis of eq. 2.41."""
    al = alignment(motor) if al is None else al
    return np.cos(motor.theta_e[:, None] - al.shifts[None, :] - al.phi)


def park(motor: Motor, x: np.ndarray, al: Alignment | None = None) -> np.ndarray:
    """Park-like transform of eqs 2.40–2.41 (d, q, 0) of a per-phase table (n_enc, 3).

    The rotating frame is referred to the back EMF's positive-sequence fundamental so that
    q carries the torque-producing component whatever the encoder's zero (a choice:
    eq. 2.41 is written with θ itself, which assumes the encoder zero at the d axis).
    """
    al = alignment(motor) if al is None else al
    ang = motor.theta_e[:, None] - al.shifts[None, :] - al.phi
    d = (2.0 / 3.0) * np.sum(np.sin(ang) * x, axis=1)
    q = (2.0 / 3.0) * np.sum(np.cos(ang) * x, axis=1)
    z = (1.0 / 3.0) * np.sum(x, axis=1)
    return np.stack([d, q, z], axis=1)


# ----------------------------------------------------------------------------------------
# Torque reference


def torque_reference(tau_ref: float, n_enc: int, tau_cog: np.ndarray | None) -> np.ndarray:
    """Electromagnetic torque to command at each state: ``tau_ref - tau_cog*`` (§2.6.3)."""
    ref = np.full(n_enc, float(tau_ref))
    if tau_cog is not None:
        ref = ref - tau_cog
    return ref


def _mean_em_torque(tau_ref: float, tau_cog: np.ndarray | None) -> float:
    return float(tau_ref) - (0.0 if tau_cog is None else float(np.mean(tau_cog)))


# ----------------------------------------------------------------------------------------
# Methods


def torque_constant(motor: Motor) -> float:
    """Torque per ampere of q current (Nm/A, amplitude-invariant): ``3/2 mean(k_q)``
    (eq. 2.42), the constant a drive's field-oriented control divides its torque command
    by; :func:`sin_current` is ``tau / torque_constant`` on the unit q-axis currents."""
    _, k_q = _q_frame(motor)
    return 1.5 * float(np.mean(k_q))


def sin_current(
    motor: Motor, tau_ref: float, *, star: bool = False, tau_cog: np.ndarray | None = None
) -> np.ndarray:
    """Sinusoidal current aligned with the back-EMF fundamental (baseline, §4.2.1).

    ``i_p = I cos(theta_e - s_p - phi)`` scaled so that the *average* electromagnetic
    torque equals ``tau_ref - mean(tau_cog*)``: with eq. 2.42 the torque is
    ``3/2 k_q I``, so ``I = 2/3 tau / mean(k_q)``. Balanced, so it always meets the star
    constraint; it cannot cancel cogging.
    """
    del star  # a balanced sinusoid sums to zero at every state
    u, k_q = _q_frame(motor)
    I = (2.0 / 3.0) * _mean_em_torque(tau_ref, tau_cog) / np.mean(k_q)
    return I * u


def mcm_current(
    motor: Motor, tau_ref: float, *, star: bool = False, tau_cog: np.ndarray | None = None
) -> np.ndarray:
    """Minimum-current method: current of the same shape as the back EMF (§4.2.1).

    ``i_p = c k_p`` with ``c`` set so that the average torque is ``tau_ref`` (by
    Cauchy–Schwarz the least RMS current for that average torque). With ``star`` the
    zero-sequence part of K is removed first (least current for the average torque
    under the star constraint). It does not cancel ripple or cogging.
    """
    K = np.asarray(motor.K)
    shape = K - K.mean(axis=1, keepdims=True) if star else K
    den = np.mean(np.sum(shape * K, axis=1))
    if not den > 1e-300:
        raise ValueError(
            "K: the MCM needs a back EMF that makes torque"
            + (" under the star constraint (phases not all equal)" if star else "")
        )
    return (_mean_em_torque(tau_ref, tau_cog) / den) * shape


def tdm_current(
    motor: Motor, tau_ref: float, *, star: bool = False, tau_cog: np.ndarray | None = None
) -> np.ndarray:
    """Time domain method (§2.6, Wu and Chapman).

    Without the star constraint, eq. 2.27: ``i_p = tau_ref(θ) k_p / sum_p k_p^2``.
    With it, eq. 2.39: ``i_p = tau_ref(θ) (3 k_p - sum k) / (3 sum k^2 - (sum k)^2)``.
    ``tau_ref(θ) = tau_ref - tau_cog*(θ)`` compensates cogging (§2.6.3). At every state it
    is the least-norm current that gives exactly the reference torque.
    """
    K = np.asarray(motor.K)
    ref = torque_reference(tau_ref, motor.n_enc, tau_cog)
    # phase by phase (numpy is slow on a last axis of three); the sums over the phases in
    # np.sum(axis=1)'s order, (a + b) + c, so the same numbers as on (n_enc, 3) arrays
    k = [K[:, p] for p in range(3)]
    s2 = (k[0] * k[0] + k[1] * k[1]) + k[2] * k[2]
    out = np.empty(K.shape)
    if star:
        s1 = (k[0] + k[1]) + k[2]
        den = 3.0 * s2 - s1 * s1  # eq. 2.37's denominator
        if np.min(den) <= 1e-12 * max(np.max(den), 1e-300):
            raise ValueError(
                "K: under the star constraint eq. 2.39 needs back EMFs that are not all "
                "equal at any state; they are (zero differential back EMF)"
            )
        for p in range(3):
            out[:, p] = ref * (3.0 * k[p] - s1) / den  # eq. 2.39
        return out
    if np.min(s2) <= 1e-12 * max(np.max(s2), 1e-300):
        raise ValueError("K: eq. 2.27 needs a back EMF that is non-zero at every state")
    for p in range(3):
        out[:, p] = ref * k[p] / s2  # eq. 2.27
    return out


def plm_current(
    motor: Motor, tau_ref: float, *, star: bool = True, tau_cog: np.ndarray | None = None
) -> np.ndarray:
    """'Park-like' method (§2.7, Park et al.).

    The back EMF is transformed to the rotating frame (eqs 2.40–2.41), ``i_d = i_0 = 0``
    and ``i_q = 2/3 tau_ref(θ) / k_q`` (eq. 2.43); back to phase currents by ``C^-1``
    (eq. 2.44). The torque is then ``3/2 k_q i_q = tau_ref(θ)`` exactly (eq. 2.42), and
    ``i_0 = 0`` is the star constraint (§2.7.4), whatever ``star`` says.
    """
    del star
    u, k_q = _q_frame(motor)
    scale = np.max(np.abs(k_q))
    if np.min(k_q) <= 1e-3 * scale:
        i = int(np.argmin(k_q))
        raise ValueError(
            "K: the PLM needs a back EMF whose q-component never reaches zero (§2.7.2); "
            f"k_q falls to {k_q[i]:.4g} V·s/rad at encoder state {i} "
            f"(peak {scale:.4g} V·s/rad)"
        )
    ref = torque_reference(tau_ref, motor.n_enc, tau_cog)
    i_q = (2.0 / 3.0) * ref / k_q  # eq. 2.43
    return i_q[:, None] * u  # eq. 2.44 with i_d = i_0 = 0


# ----------------------------------------------------------------------------------------
# Frequency domain method (its harmonic limits: sim.harmonic_limits)


def fdm_current(
    motor: Motor,
    tau_ref: float,
    *,
    star: bool = False,
    tau_cog: np.ndarray | None = None,
    L: int | None = None,
    N: int | None = None,
) -> np.ndarray:
    """Frequency domain method (§2.5, Hung and Ding).

    Phase a's back EMF as an exponential Fourier series in electrical orders up to L
    (eqs 2.5–2.6); the current up to N (eq. 2.7); the total torque's harmonics are
    ``T_m = 3 sum_n K_{m-n} I_n`` for m a multiple of 3 (eq. 2.16), up to M = N + L.
    The targets are ``T_0 = tau_ref`` and ``T_m = -tau_cog*_m`` (§2.5.4); the current
    coefficients are the minimum-norm solution (eq. 2.18, least squares where a target
    cannot be reached). The star constraint drops the triplen current harmonics
    (§2.5.5). Phases b and c are phase a shifted by ∓120° (assumption 1 of §2.5.1).
    """
    L, N, M = fdm_limits(L, N, motor)
    P, n_enc = motor.P, motor.n_enc
    Kc = electrical_coefficients(motor.K[:, 0], P)

    def khat(q: np.ndarray) -> np.ndarray:
        q = np.asarray(q)
        a = np.abs(q)
        v = Kc[np.minimum(a, L)]  # L < n_enc / 2P is checked by fdm_limits
        v = np.where(q < 0, np.conj(v), v)
        return np.where(a <= L, v, 0.0)

    n = np.arange(-N, N + 1)
    if star:
        n = n[n % 3 != 0]  # §2.5.5
    m = np.arange(-(M // 3) * 3, M + 1, 3)
    A = 3.0 * khat(m[:, None] - n[None, :])  # eq. 2.16 as the matrix of eq. 2.17
    T = np.zeros(m.shape, dtype=complex)
    T[m == 0] = tau_ref
    if tau_cog is not None:
        Cc = electrical_coefficients(np.asarray(tau_cog, dtype=float), P)
        idx = np.abs(m)
        cm = np.where(idx < Cc.shape[0], Cc[np.minimum(idx, Cc.shape[0] - 1)], 0.0)
        cm = np.where(m < 0, np.conj(cm), cm)
        T = T - cm  # §2.5.4: cancel the cogging harmonics the FDM can reach
    I_hat, *_ = np.linalg.lstsq(A, T, rcond=1e-10)  # minimum norm, eq. 2.18
    al = alignment(motor)
    out = np.empty((n_enc, 3))
    for p in range(3):
        spec = np.zeros(n_enc, dtype=complex)
        coeff = I_hat * np.exp(-1j * n * al.shifts[p])  # i_p(θe) = i_a(θe - s_p)
        np.add.at(spec, (n * P) % n_enc, coeff)
        out[:, p] = np.real(np.fft.ifft(spec)) * n_enc
    return out


# ----------------------------------------------------------------------------------------
# Registry


@dataclass(frozen=True, kw_only=True, slots=True)
class MethodInfo:
    """A PRCW method in the registry."""

    name: str
    title: str
    section: str
    func: Callable[..., np.ndarray]
    zero_ripple: bool
    """Whether the method aims at zero ripple (SIN and MCM are baselines)."""
    always_star: bool = False
    """Balanced by construction: the phase currents sum to zero without the star
    constraint (SIN, PLM); such a method's label carries no ``*``."""


METHODS: dict[str, MethodInfo] = {
    "sin": MethodInfo(
        name="sin",
        title="Sinusoidal current",
        section="§4.2.1",
        func=sin_current,
        zero_ripple=False,
        always_star=True,
    ),
    "mcm": MethodInfo(
        name="mcm",
        title="Minimum current method",
        section="§4.2.1",
        func=mcm_current,
        zero_ripple=False,
    ),
    "fdm": MethodInfo(
        name="fdm",
        title="Frequency domain method",
        section="§2.5",
        func=fdm_current,
        zero_ripple=True,
    ),
    "tdm": MethodInfo(
        name="tdm",
        title="Time domain method",
        section="§2.6",
        func=tdm_current,
        zero_ripple=True,
    ),
    "plm": MethodInfo(
        name="plm",
        title="'Park-like' method",
        section="§2.7",
        func=plm_current,
        zero_ripple=True,
        always_star=True,
    ),
}


def get_method(name: str) -> MethodInfo:
    """Look a method up by name (``sin``, ``mcm``, ``fdm``, ``tdm``, ``plm``)."""
    key = str(name).lower().rstrip("*")
    if key not in METHODS:
        raise ValueError(f"method: unknown method {name!r}; choose one of {sorted(METHODS)}")
    return METHODS[key]


def label(method: str, star: bool = False) -> str:
    """A method's label: ``TDM*`` only when the star constraint (eq. 2.28) is imposed.

    SIN and PLM are balanced by construction (their phase currents sum to zero without a
    constraint), so they never carry the ``*``: ``SIN``, ``PLM`` (as in fig. 7.23).
    """
    info = get_method(method)
    star = bool(star or str(method).endswith("*"))
    return info.name.upper() + ("*" if star and not info.always_star else "")


def describe(method: str, star: bool = False) -> str:
    """The label with what it means for the phase currents' sum.

    ``"TDM* (star constraint imposed, eq. 2.28)"``, ``"PLM (balanced by construction)"``,
    ``"TDM"``.
    """
    info = get_method(method)
    text = label(method, star)
    if info.always_star:
        return f"{text} (balanced by construction)"
    if text.endswith("*"):
        return f"{text} (star constraint imposed, eq. 2.28)"
    return text


def reference_current(
    motor: Motor,
    method: str,
    tau_ref: float,
    *,
    star: bool = False,
    cogging: bool = True,
    tau_cog: np.ndarray | None = None,
    **options,
) -> np.ndarray:
    """Reference current table ``I_ref`` (n_enc, 3) in A.

    Parameters
    ----------
    motor : Motor
        The controller's *estimate* of the motor (back EMF, and cogging to compensate).
    method : str
        ``sin``, ``mcm``, ``fdm``, ``tdm`` or ``plm``; a trailing ``*`` means star.
    tau_ref : float
        Reference (average) torque (Nm).
    star : bool
        Impose the star constraint ``sum_p i_p = 0`` (eq. 2.28).
    cogging : bool
        Compensate the cogging table (``tau_cog`` if given, else ``motor.tau_cog``).
    **options
        Method options (FDM: ``L``, ``N``).
    """
    info = get_method(method)
    if str(method).endswith("*"):
        star = True
    if (
        isinstance(tau_ref, bool)
        or not isinstance(tau_ref, int | float | np.integer | np.floating)
        or not np.isfinite(tau_ref)
    ):
        raise ValueError(f"tau_ref must be a finite number (Nm), got {tau_ref!r}")
    comp = None
    if cogging:
        try:
            comp = motor.tau_cog if tau_cog is None else np.asarray(tau_cog, dtype=float)
        except (TypeError, ValueError):
            raise ValueError("tau_cog must be an array of numbers (Nm)") from None
        if comp.shape != (motor.n_enc,):
            raise ValueError(f"tau_cog must have shape ({motor.n_enc},), got {comp.shape}")
        if not np.all(np.isfinite(comp)):
            raise ValueError("tau_cog: NaN or infinite values")
    known = {"L", "N"} if info.name == "fdm" else set()
    if set(options) - known:
        raise ValueError(
            f"options {sorted(set(options) - known)} are not known to method {info.name!r}"
        )
    return info.func(motor, float(tau_ref), star=bool(star), tau_cog=comp, **options)
