"""The observers of the pulsating torque at the motor, on-line, one revolution at a time.

- :class:`SensorObserver` — from the piezo torque sensor (§6.5.2) through its identified
  dynamics: the system gain's frequency response ``H`` measured by harmonic injection
  (§5.4, eqs 5.29–5.30, fig. 7.18) at mechanical orders ``h`` of the injection speed,
  taken as a function of frequency ``h f_inj``. A revolution at speed ``f`` is corrected
  order by order to the flat gain ``epsilon``: ``tau_h epsilon / H(h f)``, ``H``
  interpolated between the identified frequencies whose coherence is at least
  :data:`MIN_COHERENCE`. Above the highest of them the sensor's response is not known
  (its 756 Hz mode is there, §6.3.2): :meth:`SensorObserver.max_order` is the band the
  estimator may use. Its output is in the sensor's units (``epsilon`` times the true
  torque), as the batch PTD's input is.
- :class:`EncoderObserver` — from the encoder alone: a disturbance observer on the
  shaft's model, ``tau = J dw/dt + (b + c_brake) w + T_c`` (§6.3.1, eq. B.1), the speed
  and acceleration from the encoder's edge times as the 100 kHz controller sees them
  (each edge at the first control sample after it), differentiated over the states
  (``dw/dt = w dw/dtheta``) and kept to the electrical orders up to
  :data:`MAX_ELECTRICAL_ORDER`. The edge times' quantisation (up to one 10 µs sample) is
  white in time, and the acceleration is its second difference over the states: its
  noise grows with the order as ``h^2``, so that it is small below the cut and large
  above it, where the motor's torque has little. Its output is in true units. This is
  what a production motor in the field has.

Each gives one value per encoder state for one logged revolution of a
:class:`~sim.rig.RigRun`.
"""

from __future__ import annotations

import math

import numpy as np

from ..ptd.gain import SystemGain
from ..rig import Rig

MIN_COHERENCE = 0.9
"""Identified frequencies of ``H`` used (coherence, eq. 5.30)."""
MAX_ELECTRICAL_ORDER = 12
"""Electrical orders the encoder observer keeps: the cogging's first two (the cdu motor's
6th and 12th, mechanical orders 48 and 96) and the offsets' and the back EMF's below."""


class SensorObserver:
    """The torque at the motor from the torque sensor's reading (module notes)."""

    name = "sensor"

    def __init__(self, gain: SystemGain, f_inj: float) -> None:
        ok = np.asarray(gain.coherence_all) >= MIN_COHERENCE
        self.epsilon = float(gain.epsilon)
        self.f = np.asarray(gain.order_all, dtype=float)[ok] * float(f_inj)
        self.H = np.asarray(gain.H_all)[ok]
        if self.f.size < 2:
            raise ValueError(
                "the injection identified the sensor's response at fewer than two "
                f"frequencies with coherence >= {MIN_COHERENCE}: no band to observe in"
            )

    def max_order(self, f_hz: float, n: int) -> int:
        """The highest mechanical order inside the identified band at ``f_hz``: above it
        the sensor's dynamics are not known (its 756 Hz mode among them, §6.3.2)."""
        return int(min(n // 2, np.floor(self.f[-1] / f_hz)))

    def correction(self, n: int, f_hz: float) -> np.ndarray:
        """``epsilon / H(h f)`` at each order ``h`` of an rfft of ``n`` states (kept for
        the last ``(n, f_hz)`` asked)."""
        key = (n, round(float(f_hz), 6))
        if getattr(self, "_cached", (None,))[0] != key:
            self._cached = (key, self._correction(n, f_hz))
        return self._cached[1]

    def _correction(self, n: int, f_hz: float) -> np.ndarray:
        h = np.arange(n // 2 + 1)
        fr = h * f_hz
        c = np.ones(h.size, dtype=complex)
        if self.f.size >= 2:
            inside = (fr >= self.f[0]) & (fr <= self.f[-1])
            mag = np.interp(fr[inside], self.f, np.abs(self.H))
            ph = np.interp(fr[inside], self.f, np.unwrap(np.angle(self.H)))
            c[inside] = self.epsilon / (mag * np.exp(1j * ph))
        return c

    def observe(self, run, rev: int, *, cut: bool = True) -> np.ndarray:
        """The sensor's torque of revolution ``rev`` corrected to the flat gain epsilon
        (``cut`` is the encoder observer's; the sensor's correction keeps every order)."""
        del cut
        tau = np.asarray(run.tau_meas[rev], dtype=float)
        Z = np.fft.rfft(tau) * self.correction(tau.size, run.f_hz_mean)
        return np.fft.irfft(Z, n=tau.size)


class EncoderObserver:
    """The torque at the motor from the encoder's edge times alone (module notes)."""

    name = "encoder"
    epsilon = 1.0

    def __init__(self, rig: Rig, P: int) -> None:
        self.order_cut = MAX_ELECTRICAL_ORDER * int(P)
        self.ts = rig.controller.ts
        self.J = rig.mechanics.J
        self.b = rig.mechanics.b
        self.T_c = rig.mechanics.T_c
        self.c = rig.brake.c

    def max_order(self, f_hz: float, n: int) -> int:
        """The highest mechanical order it keeps, whatever the speed."""
        del f_hz
        return int(min(n // 2, self.order_cut))

    def observe(self, run, rev: int, *, cut: bool = True) -> np.ndarray:
        """The motor's torque over revolution ``rev`` from its edge times (seen at the
        control sample after each edge), one value per encoder state; without ``cut``
        its orders above :meth:`max_order` are left in (for an estimator that cuts them
        itself, :class:`~.estimator.OnlinePTD`)."""
        n = run.n_enc
        flat = np.asarray(run.t, dtype=float).reshape(-1)
        lo, hi = max(rev * n - 1, 0), min((rev + 1) * n + 1, flat.size)
        t = np.ceil(flat[lo:hi] / self.ts) * self.ts  # each edge at the sample after it
        dth = 2.0 * math.pi / n
        dt = np.diff(t)
        dt = np.where(dt > 0, dt, self.ts)  # two edges in one sample
        w_mid = dth / dt  # speed between consecutive edges
        # speed and acceleration at each edge of the revolution from the two intervals
        # around it (at the run's first and last edge, one interval: no acceleration)
        kk = np.arange(rev * n, (rev + 1) * n) - lo
        k = np.clip(kk, 1, t.size - 2)
        w = 0.5 * (w_mid[k - 1] + w_mid[k])
        dwdth = np.where(kk == k, (w_mid[k] - w_mid[k - 1]) / dth, 0.0)  # none at the ends
        acc = w * dwdth
        tau = self.J * acc + (self.b + run.strength * self.c) * w + self.T_c
        if not cut:
            return tau
        return cut_orders(tau, self.order_cut)


def cut_orders(tau: np.ndarray, max_order: int) -> np.ndarray:
    """``tau`` over one revolution without its orders above ``max_order``."""
    Z = np.fft.rfft(tau)
    Z[max_order + 1 :] = 0.0
    return np.fft.irfft(Z, n=tau.size)


def observer_error_pct(
    observed: np.ndarray, epsilon: float, tau_true: np.ndarray, t_max: float
) -> float:
    """RMS of the observed pulsating torque (in true units) less the true one over a
    revolution, % of ``t_max``."""
    o = observed / epsilon
    d = (o - o.mean()) - (tau_true - tau_true.mean())
    return float(100.0 * np.sqrt(np.mean(d**2)) / t_max)
