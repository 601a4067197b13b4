"""What a rig run returns: the operating point it ran at, its position-based logs and,
on request, its 100 kHz trace (§6.5.1)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..evaluate import T_MAX_RIG, pulsating_pct


@dataclass(frozen=True, kw_only=True, slots=True)
class OperatingPoint:
    """An operating point set as on the rig: a torque set-point and a speed (§7.3).

    The brake strength that holds ``f_hz`` at ``tau_ref`` is derived from the brake's
    model (eq. B.1); the speed then settles by itself where the motor's actual mean
    torque meets the brake and the friction.

    Parameters
    ----------
    tau_ref : float
        Torque set-point (Nm).
    f_hz : float
        Set speed (Hz, mechanical revolutions per second).
    """

    tau_ref: float
    f_hz: float

    def __post_init__(self) -> None:
        if not math.isfinite(self.tau_ref):
            raise ValueError(f"tau_ref must be finite, got {self.tau_ref!r}")
        if not (math.isfinite(self.f_hz) and self.f_hz > 0):
            raise ValueError(f"f_hz (speed) must be positive, got {self.f_hz!r}")

    @property
    def omega(self) -> float:
        """Set speed (rad/s)."""
        return 2.0 * math.pi * self.f_hz


@dataclass(frozen=True, kw_only=True, slots=True)
class Trace:
    """The 100 kHz trace of a run, returned only when asked for.

    Parameters
    ----------
    t : ndarray (n,)
        Time of each sample (s).
    i_true, i_fb, duty : ndarray (n, 3)
        True current (A), current as the controller reads it (A), duty command.
    omega : ndarray (n,)
        Speed (rad/s).
    tau_sens : ndarray (n,)
        Torque sensor output through the datasheet gain, noise-free (Nm).
    tau_h : ndarray (n,)
        True reaction torque on the housing (Nm).
    """

    t: np.ndarray
    i_true: np.ndarray
    i_fb: np.ndarray
    duty: np.ndarray
    omega: np.ndarray
    tau_sens: np.ndarray
    tau_h: np.ndarray


@dataclass(frozen=True, kw_only=True, slots=True)
class RigRun:
    """Position-based logs of one run: one row per encoder state change (§6.5.1).

    Arrays are shaped ``(revs, n_enc)`` or ``(revs, n_enc, 3)`` and indexed
    ``[revolution, encoder state, phase]``.

    Parameters
    ----------
    op : OperatingPoint or None
        The operating point (None for open-circuit runs).
    mode : str
        ``"powered"`` or ``"open-circuit"``.
    t : ndarray
        Time of each encoder edge (s).
    omega : ndarray
        True speed at the edge (rad/s).
    tau_meas : ndarray
        Torque measured by the reaction torque sensor through its datasheet gain (Nm).
    tau_true : ndarray
        True motor torque, electromagnetic plus cogging, averaged over the state (Nm).
    i_ref, i_fb, i_true : ndarray
        Reference and feedback currents as the controller holds them (A, datasheet
        scaling), and the true currents (A).
    duty : ndarray
        Duty per phase averaged over the state (the PWM pulse width as a fraction of the
        bus voltage).
    v : ndarray
        Phase voltage (V): the bridge's average output over the state when powered, the
        measured back EMF at the edge in open circuit.
    strength : float
        Brake strength (0–1).
    omega_settle : float
        Predicted steady speed (rad/s).
    n_samples : int
        Control samples simulated (settling prefix included).
    duty_max : float
        Largest duty magnitude of any single PWM period (the proportional path kicks at
        every step of the reference staircase; ``duty`` holds the state averages).
    n_saturated : int
        Phase-samples at the duty limit.
    energy_emf, energy_mech : float
        Energy into the back EMFs and mechanical work of the electromagnetic torque (J).
    seed : int
    trace : Trace or None
    """

    op: OperatingPoint | None
    mode: str
    t: np.ndarray
    omega: np.ndarray
    tau_meas: np.ndarray
    tau_true: np.ndarray
    i_ref: np.ndarray
    i_fb: np.ndarray
    i_true: np.ndarray
    duty: np.ndarray
    v: np.ndarray
    strength: float
    omega_settle: float
    n_samples: int
    duty_max: float
    n_saturated: int
    energy_emf: float
    energy_mech: float
    seed: int
    trace: Trace | None = None

    @property
    def revs(self) -> int:
        """Logged revolutions."""
        return self.t.shape[0]

    @property
    def n_enc(self) -> int:
        """Encoder states per revolution."""
        return self.t.shape[1]

    @property
    def omega_mean(self) -> float:
        """Mean speed over the logged revolutions, from the edge times (rad/s)."""
        t = self.t.reshape(-1)
        return 2.0 * math.pi / self.n_enc * (t.size - 1) / (t[-1] - t[0])

    @property
    def f_hz_mean(self) -> float:
        """Mean speed (Hz)."""
        return self.omega_mean / (2.0 * math.pi)

    def omega_measured(self) -> np.ndarray:
        """Instantaneous speed at each edge from the edge times, central differences
        (rad/s), shape ``(revs, n_enc)``: what the rig's counter-timer gives."""
        t = self.t.reshape(-1)
        dth = 2.0 * math.pi / self.n_enc
        w = np.empty_like(t)
        w[1:-1] = 2.0 * dth / (t[2:] - t[:-2])
        w[0] = dth / (t[1] - t[0])
        w[-1] = dth / (t[-1] - t[-2])
        return w.reshape(self.t.shape)

    @property
    def tau_meas_avg(self) -> np.ndarray:
        """Measured torque averaged over the revolutions, per state (Nm)."""
        return self.tau_meas.mean(axis=0)

    @property
    def pulsating_pct(self) -> float:
        """RMS pulsating torque as measured, in % of ``T_max`` (eq. 2.45), revolution-
        synchronous average."""
        return pulsating_pct(self.tau_meas_avg, T_MAX_RIG)

    @property
    def pulsating_pct_true(self) -> float:
        """RMS pulsating of the true motor torque in % of ``T_max`` (eq. 2.45)."""
        return pulsating_pct(self.tau_true.mean(axis=0), T_MAX_RIG)

    @property
    def rms_current(self) -> float:
        """Total RMS of the true phase currents (A), ``sqrt(mean(sum_p i_p^2))``."""
        sq = [self.i_true[..., p] ** 2 for p in range(3)]  # one log column each
        return float(np.sqrt(np.mean((sq[0] + sq[1]) + sq[2])))  # np.sum(axis=-1)'s order

    @property
    def tracking_error_pct(self) -> float:
        """Largest ``|i_fb - i_ref|`` in % of the reference's peak (figs 7.8, 7.9)."""
        peak = float(np.max(np.abs(self.i_ref)))
        if peak == 0.0:
            return 0.0
        return 100.0 * float(np.max(np.abs(self.i_fb - self.i_ref))) / peak

    def metrics(self) -> dict:
        """Scalar metrics as a plain dict."""
        out = {
            "mode": self.mode,
            "revs": self.revs,
            "f_hz_mean": self.f_hz_mean,
            "omega_mean": self.omega_mean,
            "pulsating_pct": self.pulsating_pct,
            "pulsating_pct_true": self.pulsating_pct_true,
            "rms_current": self.rms_current,
            "tracking_error_pct": self.tracking_error_pct,
            "duty_max": self.duty_max,
            "duty_max_state": float(np.max(np.abs(self.duty))),
            "n_saturated": self.n_saturated,
            "brake_strength": self.strength,
            "n_samples": self.n_samples,
            "seed": self.seed,
        }
        if self.op is not None:
            out["tau_ref"] = self.op.tau_ref
            out["f_hz_set"] = self.op.f_hz
        return out


def trace_from_records(tr: np.ndarray, ts: float) -> Trace:
    """The :class:`Trace` of a run's :data:`~sim.rig.records.TRACE` records."""
    return Trace(
        t=np.arange(tr.shape[0]) * ts,
        i_true=tr["i_true"],
        i_fb=tr["i_fb"],
        duty=tr["duty"],
        omega=tr["omega"],
        tau_sens=tr["tau_sens"],
        tau_h=tr["tau_h"],
    )


def run_from_records(
    log: np.ndarray,
    st: np.void,
    revs: int,
    *,
    op: OperatingPoint | None,
    mode: str,
    strength: float,
    omega_settle: float,
    seed: int,
    trace: Trace | None = None,
) -> RigRun:
    """The :class:`RigRun` of a run's :data:`~sim.rig.records.LOG` rows and
    :data:`~sim.rig.records.STATS` record; raises RuntimeError if it did not log every
    state of its ``revs`` revolutions."""
    n = log.shape[0] // revs
    if not st["done"]:
        raise RuntimeError(
            f"rig run did not complete its {revs} revolution(s) ({int(st['n_logged'])} of "
            f"{revs * n} states logged in {int(st['n_samples'])} samples): the rotor "
            "slowed down or stalled"
        )
    L = log.reshape(revs, n)
    return RigRun(
        op=op,
        mode=mode,
        t=L["t"],
        omega=L["omega"],
        tau_meas=L["tau_meas"],
        tau_true=L["tau_true"],
        i_ref=L["i_ref"],
        i_fb=L["i_fb"],
        i_true=L["i_true"],
        duty=L["duty"],
        v=L["v"],
        strength=float(strength),
        omega_settle=float(omega_settle),
        n_samples=int(st["n_samples"]),
        duty_max=float(st["duty_max"]),
        n_saturated=int(st["n_saturated"]),
        energy_emf=float(st["e_emf"]),
        energy_mech=float(st["e_mech"]),
        seed=int(seed),
        trace=trace,
    )
