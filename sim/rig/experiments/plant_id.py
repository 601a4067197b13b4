"""Plant identification and the PI's tuning from it (§7.2.1, §7.2.2; figs 7.6, 7.7).

With the rotor locked, random duty is injected open loop and the current read through
the ADC; the frequency response is fitted with a first-order lag and a delay (eqs
7.1–7.3), and the PI follows by Ziegler–Nichols (eqs 7.4–7.11).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..controller import CurrentController
from ..params import Rig, cdu_rig
from ..run import run_locked
from ._result import _Result


@dataclass(frozen=True, kw_only=True, slots=True)
class PlantIdResult(_Result):
    """Plant identification, step response and tuning (figs 7.6, 7.7; eqs 7.1–7.11).

    Parameters
    ----------
    f_hz : ndarray
        Frequencies of the estimate (Hz).
    H : ndarray (complex)
        Frequency response duty → current (A per unit duty), ``Pxy / Pxx`` as MATLAB's
        tfestimate (Welch's method).
    coherence : ndarray
        Magnitude-squared coherence.
    Ko, nu_o, tau_o : float
        First-order-plus-delay fit: gain (A), 63 % rise time and delay (s).
    delay_samples : float
        ``tau_o`` in control samples.
    delay_int : int
        The best of the whole-sample delays 0..5 (the thesis's "approx (nT delay)").
    phase_rms_deg : ndarray
        RMS phase misfit of the fit with each whole-sample delay (degrees).
    t_step : ndarray
        Time of the step responses (s).
    i_step_model : ndarray
        Step response of the identified model to a unit duty (A), fig. 7.7.
    i_step_rig : ndarray
        The rig's own response to a duty step, scaled to unit duty (A).
    rise_time_63 : float
        63 % rise time read from the model's step response after the delay (s).
    Kp, Ti : float
        Ziegler–Nichols PI from the identified numbers (eqs 7.4–7.7).
    Kp_dsp, Ki_dsp : int
        Its fixed-point form (eqs 7.8–7.11).
    """

    f_hz: np.ndarray
    H: np.ndarray
    coherence: np.ndarray
    Ko: float
    nu_o: float
    tau_o: float
    delay_samples: float
    delay_int: int
    phase_rms_deg: np.ndarray
    t_step: np.ndarray
    i_step_model: np.ndarray
    i_step_rig: np.ndarray
    rise_time_63: float
    Kp: float
    Ti: float
    Kp_dsp: int
    Ki_dsp: int

    _scalars = (
        "Ko",
        "nu_o",
        "tau_o",
        "delay_samples",
        "delay_int",
        "rise_time_63",
        "Kp",
        "Ti",
        "Kp_dsp",
        "Ki_dsp",
    )
    _prefix = ("plant", "Kp", "Ti", "Ki")

    def to_dict(self) -> dict:
        d = _Result.to_dict(self)
        d["H"] = {"re": self.H.real.tolist(), "im": self.H.imag.tolist()}
        return d


def _fopdt(f: np.ndarray, K: float, nu: float, tau: float) -> np.ndarray:
    s = 2j * np.pi * f
    return K * np.exp(-s * tau) / (1.0 + s * nu)  # eqs 7.1-7.3


def plant_identification(
    rig: Rig | None = None,
    *,
    n_samples: int = 2**18,
    duty_bias: float = 0.3,
    duty_rms: float = 0.15,
    n_skip: int = 1000,
    nperseg: int = 8192,
    f_fit_hz: float = 5e3,
    phase: int = 0,
    seed: int = 0,
) -> PlantIdResult:
    """Identify the winding as the thesis did (§7.2.1) and tune the PI from it (§7.2.2).

    With the rotor locked, random duty about a bias (so the current never crosses zero
    and the dead time stays out of the way) is injected open loop and the current read
    through the ADC with the datasheet scaling. The frequency response is
    ``csd(x, y) / welch(x)`` (MATLAB's tfestimate), fitted below ``f_fit_hz`` with a
    first-order lag and a delay (eqs 7.1–7.3); the delay is also compared in whole
    samples as in fig. 7.6. The first ``n_skip`` samples, while the current rises from
    rest to its bias, are left out. Fig. 7.7 is the step response of the fitted model. The PI
    follows by Ziegler–Nichols (eqs 7.4–7.11).
    """
    rig = cdu_rig() if rig is None else rig
    if phase not in (0, 1, 2):
        raise ValueError(f"phase must be 0, 1 or 2, got {phase!r}")
    fs = rig.controller.f_s
    ts = 1.0 / fs
    duty = _injected_duty(n_samples + n_skip, duty_bias, duty_rms, seed)
    f, H, Cxy = _frequency_response(rig, duty, n_skip, nperseg, phase, seed)
    sel = (f > 0) & (f <= f_fit_hz)
    K, nu, tau, rms = _fit(f[sel], H[sel], float(np.abs(H[1])), ts)
    delay_int = int(np.argmin(rms))
    t, i_model, i_rig, rise = _step_responses(rig, K, nu, tau, phase, seed)
    zn = CurrentController.ziegler_nichols(Ko=K, tau_o=delay_int * ts, nu_o=nu, f_s=fs)
    return PlantIdResult(
        f_hz=f,
        H=H,
        coherence=Cxy,
        Ko=K,
        nu_o=nu,
        tau_o=tau,
        delay_samples=tau / ts,
        delay_int=delay_int,
        phase_rms_deg=np.array(rms),
        t_step=t,
        i_step_model=i_model,
        i_step_rig=i_rig,
        rise_time_63=rise,
        Kp=zn.Kp,
        Ti=zn.Ti,
        Kp_dsp=zn.Kp_dsp,
        Ki_dsp=zn.Ki_dsp,
    )


def _injected_duty(n: int, duty_bias: float, duty_rms: float, seed: int) -> np.ndarray:
    """``n`` samples of random duty about ``duty_bias`` for each phase (§7.2.1)."""
    rng = np.random.default_rng(seed)
    return duty_bias + duty_rms * rng.standard_normal((n, 3))


def _frequency_response(
    rig: Rig, duty: np.ndarray, n_skip: int, nperseg: int, phase: int, seed: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inject ``duty`` into the locked rotor's windings open loop and estimate the response
    duty → current of ``phase`` from the samples after ``n_skip``: frequencies (Hz),
    ``H`` (A per unit duty) and the coherence."""
    from scipy.signal import coherence, csd, welch

    fs = rig.controller.f_s
    tr = run_locked(rig, n_samples=duty.shape[0], duty=duty, seed=seed)
    x = duty[n_skip:, phase]  # the first n_skip samples: the current rising from rest
    y = tr.i_fb[n_skip:, phase]
    f, Pxx = welch(x, fs=fs, nperseg=nperseg)
    _, Pxy = csd(x, y, fs=fs, nperseg=nperseg)
    _, Cxy = coherence(x, y, fs=fs, nperseg=nperseg)
    return f, Pxy / Pxx, Cxy  # H1 estimator, eq. 5.29


def _fit(
    fs_: np.ndarray, Hs: np.ndarray, K0: float, ts: float
) -> tuple[float, float, float, list[float]]:
    """First-order-plus-delay fit of the response ``Hs`` at the frequencies ``fs_`` (eqs
    7.1–7.3) from the gain ``K0``: ``(K, nu, tau)``, and the RMS phase misfit (degrees)
    of the fits with each whole-sample delay 0..5 (fig. 7.6)."""
    from scipy.optimize import least_squares

    wgt = 1.0 / np.sqrt(fs_)  # uniform weight per decade, as a Bode plot reads

    def resid(q, tau=None):
        K, nu = q[0], q[1]
        t = q[2] if tau is None else tau
        e = wgt * (_fopdt(fs_, K, nu, t) - Hs) / np.abs(Hs)
        return np.r_[e.real, e.imag]

    fit = least_squares(resid, [K0, 1e-3, 2 * ts], bounds=([0, 1e-6, 0], [np.inf, 1.0, 20 * ts]))
    K, nu, tau = (float(v) for v in fit.x)
    rms = []
    for n_del in range(6):  # fig. 7.6: approx (no delay) ... (3T delay)
        fn = least_squares(
            lambda q, t=n_del * ts: resid(q, t), [K, nu], bounds=([0, 1e-6], [np.inf, 1.0])
        )
        dph = np.angle(_fopdt(fs_, fn.x[0], fn.x[1], n_del * ts) / Hs, deg=True)
        rms.append(float(np.sqrt(np.sum(wgt**2 * dph**2) / np.sum(wgt**2))))
    return K, nu, tau, rms


def _step_responses(
    rig: Rig, K: float, nu: float, tau: float, phase: int, seed: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Fig. 7.7: the fitted model's response to a unit duty step and the rig's own
    (scaled to unit duty) over 7 ms, and the model's 63 % rise time after its delay."""
    ts = 1.0 / rig.controller.f_s
    t = np.arange(0, 7e-3, ts)  # fig. 7.7's 7 ms
    i_model = np.where(t > tau, K * (1.0 - np.exp(-(t - tau) / nu)), 0.0)
    step = 0.5
    rig_step = run_locked(rig, n_samples=t.size, duty=np.full(t.size, step), seed=seed)
    i_rig = rig_step.i_true[:, phase] / step
    k63 = np.argmax(i_model >= (1.0 - math.exp(-1.0)) * K)
    return t, i_model, i_rig, float(t[k63] - tau)
