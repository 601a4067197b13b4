"""The induced-error check of Table 7.1 (§7.5.2): does the PTD find errors put in on purpose?

Two series over the operating range: one with a scaling error induced in the commanded
current (``alpha = 0.8, 1.118, 1.118``: phase a down, b and c up so that the product stays
one, §5.5), one with an offset error (``beta = 1, -0.5, -0.5`` A). The rig's controller is
given the modified tables; the decoupling is given the current the unmodified tables were
meant to deliver and the epsilon measured before (§7.5.1). The values found are referred
to the current (divided by epsilon, the torque sensor's part of eqs 5.1–5.2) and compared
with the induced ones (the thesis's columns 2 and 3) and with what the rig really had.

The campaign induces the errors on top of the PTD-calibrated TDM tables, whose intended
current is ``(alpha* I_ref + beta*) / epsilon`` (eq. 5.15 inverted): the calibration has
taken out the rig's own current-chain errors, so what the decoupling finds should be the
induced errors alone (calculated ≈ induced, as Table 7.1 reads). That is an inference:
§7.5.2 does not say which tables the errors were induced on. Had it been the uncalibrated
ones, the thesis's small beta errors would bound its rig's own offsets to about 0.1 A,
against an ampere on the default rig here (an uncalibrated F2812 ADC). On the uncalibrated
tables (this function's default) the rig's own errors are found on top of the induced ones.

With a dynamic sensor the common mode of alpha is epsilon's (eq. 5.27), so the calculated
alpha has a torque-weighted mean of one: of the induced ``(0.8, 1.118, 1.118)``, whose
mean is 1.012 (their product is one), about 1.2 % shows as a common error in column 3, as
the thesis's −3.5 / −1.3 / −2.6 % share a common −2.5 %.

Column 3 of Table 7.1 is each found value's error against the induced one. For alpha it
is signed, ``calculated / induced - 1`` (−3.5, −1.3, −2.6 %). For beta the thesis prints
the error's size as a share of the induced offset, ``|calculated - induced| / |induced|``:
0.1, 1.6 and 24.1 % for 0.9994 against 1.0, −0.5078 and −0.6205 against −0.5 (the signed
shares are −0.06, −1.6 and −24.1 %). That share is undefined for a zero induced offset
(NaN here); the error in amperes, ``calculated - induced``, is defined for every phase and
is what the ripple column uses.

The last column of Table 7.1 is the ripple each estimate error would leave if the
estimate were used ("the resulting pulsating torque expected if the incorrect estimate
was used", §7.5.2): eq. 5.5 on the true motor with a TDM table compensated (eq. 5.15)
with that one phase's error, the others exact, RMS about the mean in % of T_max, averaged
over the check's own operating points.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields

import numpy as np

from ..evaluate import T_MAX_RIG, pulsating_pct
from ..methods import reference_current
from ..motor import Motor
from ..plain import plain as _plain
from ..ptd import decouple
from ..ptd.decouple import Decoupling
from ..rig import OperatingPoint, Rig, run_many
from ..torque import motor_torque
from .setup import THESIS

INDUCED_ALPHA = THESIS["table_7_1"]["induced_alpha"]
INDUCED_BETA = THESIS["table_7_1"]["induced_beta"]


@dataclass(frozen=True, kw_only=True, slots=True)
class InducedCheck:
    """The induced-error check of Table 7.1 (§7.5.2).

    Parameters
    ----------
    induced_alpha, induced_beta : ndarray (3,)
        Errors induced in the commanded current (beta in A).
    calculated_alpha, calculated_beta : ndarray (3,)
        What the PTD decoupling found, referred to the current (alpha / epsilon,
        beta / epsilon in A), as the thesis's column 2.
    expected_alpha, expected_beta : ndarray (3,)
        What the rig really delivered against the current the tables were meant to give
        (the induced errors and whatever of the rig's own errors the tables left), alpha
        about its torque-weighted mean (whose level a dynamic sensor leaves to epsilon,
        eq. 5.27) and beta referred to epsilon as the calculated one is.
    alpha_error_pct : ndarray (3,)
        ``calculated / induced - 1`` in % (the thesis's column 3 for alpha).
    beta_error_pct : ndarray (3,)
        ``|calculated - induced| / |induced|`` in % (the thesis's column 3 for beta, which
        it prints unsigned); NaN for a phase with no induced offset.
    beta_error_A : ndarray (3,)
        ``calculated - induced`` (A), defined for every phase.
    alpha_error_true_pct, beta_error_true_A : ndarray (3,)
        The decoupling's own error, against the expected values.
    alpha_ripple_pct, beta_ripple_pct : ndarray (3,)
        RMS pulsating torque (% of T_max, mean over the check's operating points) that
        each phase's estimate error would leave if used (eq. 5.5 with eq. 5.15; column 4).
    """

    induced_alpha: np.ndarray
    induced_beta: np.ndarray
    calculated_alpha: np.ndarray
    calculated_beta: np.ndarray
    expected_alpha: np.ndarray
    expected_beta: np.ndarray
    alpha_error_pct: np.ndarray
    beta_error_pct: np.ndarray
    beta_error_A: np.ndarray
    alpha_error_true_pct: np.ndarray
    beta_error_true_A: np.ndarray
    alpha_ripple_pct: np.ndarray
    beta_ripple_pct: np.ndarray

    def to_dict(self) -> dict:
        out = {f.name: _plain(getattr(self, f.name)) for f in fields(self)}
        out["thesis"] = THESIS["table_7_1"]
        return out


def estimate_error_ripple(
    motor: Motor,
    *,
    phase: int,
    alpha_error: float = 0.0,
    beta_error: float = 0.0,
    torques: Sequence[float] = (1.0, 2.0, 3.0, 4.0, 5.0),
    method: str = "tdm",
    full_scale: float = T_MAX_RIG,
) -> float:
    """Ripple (% of full scale, mean over torques) that one phase's estimate error leaves.

    With the estimate ``alpha* = alpha (1 + alpha_error)`` the compensated current of eq.
    5.15 gives ``i_p / (1 + alpha_error)`` of the intended; with ``beta* = beta +
    beta_error`` (A) it gives ``-beta_error`` more current (eq. 5.5). Cogging is cancelled
    exactly, every other estimate exact.
    """
    out = []
    for t in torques:
        I = reference_current(motor, method, t)
        I[:, phase] = I[:, phase] / (1.0 + alpha_error) - beta_error
        tau = motor_torque(I, motor.K, motor.tau_cog)  # eq. 5.5: the torque delivered
        out.append(pulsating_pct(tau, full_scale))
    return float(np.mean(out))


def _delivered_vs_intended(rig: Rig, held, intended) -> tuple[np.ndarray, np.ndarray]:
    """Per phase, the affine map ``a i + b`` from the intended current to the current the
    rig delivers for the tables it held (``rig.alpha held + rig.beta``, eqs 5.1–5.2),
    by least squares over every state and set-point."""
    H = np.concatenate([np.asarray(h, dtype=float) for h in held])
    X = np.concatenate([np.asarray(x, dtype=float) for x in intended])
    actual = np.asarray(rig.alpha) * H + np.asarray(rig.beta)
    a, b = np.zeros(3), np.zeros(3)
    for p in range(3):
        A = np.column_stack([X[:, p], np.ones(len(X))])
        (a[p], b[p]), *_ = np.linalg.lstsq(A, actual[:, p], rcond=None)
    return a, b


def _share_pct(error: np.ndarray, induced: np.ndarray) -> np.ndarray:
    """``100 |error| / |induced|``, NaN where nothing was induced (Table 7.1, column 3)."""
    size = np.abs(induced)
    out = np.full(size.shape, np.nan)
    np.divide(100.0 * np.abs(error), size, out=out, where=size > 0)
    return out


def _half(progress: Callable[[float, str], None], k: int) -> Callable[[float, str], None]:
    """Series ``k`` (0 or 1) of the check as the ``k``-th half of its progress."""
    return lambda f, m="": progress((k + f) / 2.0, m)


def induced_error_check(
    motor: Motor,
    rig: Rig,
    *,
    estimate: Motor,
    epsilon: float,
    ops: Sequence[OperatingPoint],
    alpha: Sequence[float] = INDUCED_ALPHA,
    beta: Sequence[float] = INDUCED_BETA,
    revs: int = 2,
    seed: int = 0,
    parallel: bool = True,
    method: str = "tdm",
    tables: Sequence[np.ndarray] | None = None,
    intended: Sequence[np.ndarray] | None = None,
    progress: Callable[[float, str], None] | None = None,
) -> InducedCheck:
    """Induce Table 7.1's errors on the rig and decouple them (§7.5.2).

    Parameters
    ----------
    motor, rig
        The true motor and the rig.
    estimate : Motor
        The uncalibrated estimate the tables are computed from (§7.4).
    epsilon : float
        The system gain measured before (§7.5.1).
    ops : OperatingPoints
        The operating range.
    alpha, beta : 3 floats
        Induced scaling (1) and offset (A) errors.
    tables : list of ndarray (n_enc, 3), optional
        The tables the errors are induced on, one per operating point (default: the
        uncalibrated ``method`` on ``estimate``).
    intended : list of ndarray (n_enc, 3), optional
        The current those tables are meant to deliver, which the decoupling is given
        (default: the tables themselves).
    progress : callable, optional
        ``progress(fraction, message)`` over the check's two series of runs.

    Returns
    -------
    InducedCheck
    """
    a_ind = np.asarray(alpha, dtype=float)
    b_ind = np.asarray(beta, dtype=float)
    ops = list(ops)
    I0, I_x = _held_and_intended(estimate, ops, method, tables, intended)
    found, expected = _induced_series(
        motor,
        rig,
        {"alpha": [I * a_ind for I in I0], "beta": [I + b_ind for I in I0]},
        I_x,
        ops,
        estimate=estimate,
        epsilon=epsilon,
        revs=revs,
        seed=seed,
        parallel=parallel,
        progress=progress,
    )
    torques = [o.tau_ref for o in ops]  # column 4 over the check's own set-points
    return _found_vs_induced(motor, rig, found, expected, a_ind, b_ind, epsilon, torques)


def _found_vs_induced(
    motor: Motor,
    rig: Rig,
    found: dict[str, Decoupling],
    expected: dict[str, tuple[np.ndarray, np.ndarray]],
    a_ind: np.ndarray,
    b_ind: np.ndarray,
    epsilon: float,
    torques: list[float],
) -> InducedCheck:
    """Table 7.1's columns from the two series' decouplings (``found``) and what the rig
    really delivered (``expected``): calculated against induced, and the ripple each
    estimate error would leave."""
    calc_a = found["alpha"].alpha / epsilon  # referred to the current (eq. 5.1)
    calc_b = found["beta"].beta / epsilon  # A (eq. 5.2)
    # A dynamic sensor sees the current's common gain only through epsilon: eq. 5.27 fixes
    # the common mode of alpha with it, sum_p w_p alpha_p = epsilon (w_p the phases' torque
    # shares), so calculated alpha / epsilon has sum_p w_p = 1 whatever the rig did. What
    # the decoupling can find is the delivered gain about that same common level; the
    # offsets are found in amperes referred to epsilon, i.e. divided by epsilon / u.
    w_a = found["alpha"].weights
    exp_a = expected["alpha"][0] / float(np.sum(w_a * expected["alpha"][0]))
    exp_b = expected["beta"][1] * float(rig.torque_gain) / epsilon
    a_err = 100.0 * (calc_a / a_ind - 1.0)  # Table 7.1, column 3 for alpha (signed)
    b_err_A = calc_b - b_ind
    b_err = _share_pct(b_err_A, b_ind)  # Table 7.1, column 3 for beta (unsigned)
    a_rip, b_rip = _ripple_columns(motor, a_err, b_err_A, torques)
    return InducedCheck(
        induced_alpha=a_ind,
        induced_beta=b_ind,
        calculated_alpha=calc_a,
        calculated_beta=calc_b,
        expected_alpha=exp_a,
        expected_beta=exp_b,
        alpha_error_pct=a_err,
        beta_error_pct=b_err,
        beta_error_A=b_err_A,
        alpha_error_true_pct=100.0 * (calc_a / exp_a - 1.0),
        beta_error_true_A=calc_b - exp_b,
        alpha_ripple_pct=a_rip,
        beta_ripple_pct=b_rip,
    )


def _held_and_intended(
    estimate: Motor,
    ops: list[OperatingPoint],
    method: str,
    tables: Sequence[np.ndarray] | None,
    intended: Sequence[np.ndarray] | None,
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The tables the errors are induced on and the current they are meant to deliver,
    one of each per operating point (:func:`induced_error_check`'s defaults)."""
    if tables is None:
        I0 = [reference_current(estimate, method, o.tau_ref) for o in ops]
    else:
        I0 = [np.asarray(t, dtype=float) for t in tables]
    I_x = I0 if intended is None else [np.asarray(t, dtype=float) for t in intended]
    if len(I0) != len(ops) or len(I_x) != len(ops):
        raise ValueError(
            "induced_error_check: one table (and intended current) per operating point"
        )
    return I0, I_x


def _induced_series(
    motor: Motor,
    rig: Rig,
    commanded: dict[str, list[np.ndarray]],
    intended: list[np.ndarray],
    ops: list[OperatingPoint],
    *,
    estimate: Motor,
    epsilon: float,
    revs: int,
    seed: int,
    parallel: bool,
    progress: Callable[[float, str], None] | None,
) -> tuple[dict[str, Decoupling], dict[str, tuple[np.ndarray, np.ndarray]]]:
    """The series with an induced error, one per entry of ``commanded`` (series k seeded
    ``seed + 1000 k``): the rig runs the commanded tables, the decoupling is given the
    ``intended`` current (dynamic sensor, the measured epsilon, §7.5.2). Per series, the
    decoupling and what the rig really delivered against the intended current."""
    found, expected = {}, {}
    for k, (name, cmd) in enumerate(commanded.items()):
        runs = run_many(
            motor,
            cmd,
            ops,
            rig,
            revs=revs,
            seeds=seed + 1000 * k,
            parallel=parallel,
            progress=None if progress is None else _half(progress, k),
        )
        T = np.stack([r.tau_meas_avg for r in runs])
        found[name] = decouple(
            np.stack(intended), T, estimate.K, P=motor.P, sensor="dynamic", epsilon=epsilon
        )
        expected[name] = _delivered_vs_intended(rig, [r.i_ref[0] for r in runs], intended)
    return found, expected


def _ripple_columns(
    motor: Motor, a_err: np.ndarray, b_err_A: np.ndarray, torques: list[float]
) -> tuple[np.ndarray, np.ndarray]:
    """Table 7.1's column 4 over the check's own set-points: the ripple each phase's alpha
    and beta estimate errors would leave (:func:`estimate_error_ripple`)."""
    a_rip = np.array(
        [
            estimate_error_ripple(motor, phase=p, alpha_error=a_err[p] / 100.0, torques=torques)
            for p in range(3)
        ]
    )
    b_rip = np.array(
        [
            estimate_error_ripple(motor, phase=p, beta_error=b_err_A[p], torques=torques)
            for p in range(3)
        ]
    )
    return a_rip, b_rip
