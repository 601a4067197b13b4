"""What the rig can measure with a given motor: the checks a request passes before it runs.

The rig simulates whatever it is given within its hard limits (one encoder state per
control sample, the brake's torque, the ADC's range: :mod:`sim.rig.checks`,
:mod:`sim.rig.startup`). A request for a rig run or a campaign is also refused when its
numbers would not mean what they say. Each refusal names the request's field, the
reason (with its thesis section) and what to change:

- **Speed against the housing's resonance** (§6.3.2). The torque sensor's gain is
  linear within 5 % only at frequencies at least five times below the first natural
  frequency of the housing on its piezos (McConnell and Varoto, as the thesis cites
  them: 756 Hz / 5 = 151 Hz with appendix B.2's 756 Hz). The pulsating torque of a
  balanced three-phase motor lies at multiples of the 6th electrical harmonic (Table 2.1;
  the thesis motor's cogging too, §7.4.3), at ``6 P f`` Hz in the sensor's signal
  (eq. 6.1's "frequencies produced by the motor are the product of the motor velocity
  and the motor harmonics"). A speed that puts that first order above ``f_n / 5`` is
  refused: ``f <= f_n / (5 · 6 P)`` (3.15 Hz for the thesis's P = 8). The thesis's own
  design limit takes every order up to the torque's harmonic limit, twice the back EMF's
  9th electrical (eqs 6.1–6.3: 0.97 Hz with its 140 Hz); :func:`harmonic_limit_hz`
  gives it for reports.
- **Speed against the encoder** (§6.5.1): the kernel takes one state change per control
  sample, ``f n_enc t_s < 1``; and at most :data:`~sim.rig.checks.F_HZ_MAX`.
- **Torque against the brake** (§7.3, eq. B.1): the set-point must exceed the bearing
  friction at the speed and be within what the brake at full strength plus friction
  holds there.
- **Encoder against the pole count** (§2.1.2, §6.3.2): the pole pairs must divide the
  states (every electrical revolution the same number of states), and an electrical
  revolution must hold more than ``4 L`` states (``L = 9``, §7.4.2): the torque's
  harmonic limit ``2 L`` (§6.3.2) must lie below the table's Nyquist order, or the
  methods' tables and the PTD's decoupling cannot represent the orders they work on.
- **Back EMF against the PTD** (a campaign, §5.2): a current offset common to the three
  phases makes the torque ``beta sum_p k_p`` (eq. 2.3), so the decoupling (eqs 5.7–5.10)
  sees it only through the back EMF's triplen content. When ``sum_p k_p`` is below
  :data:`TRIPLEN_MIN` of a phase's back EMF (RMS over the revolution) the campaign is
  refused. Measured on the 10-pole example's campaign (2 speeds × 2 torques, 1 rev): the
  common offset came out within 0.03 A of the truth at 1 % triplen content, 1.2 A off
  at 0.15 %, and 60 A off (the calibrated series then stalls) with none.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from ..thesis import FDM_L
from .checks import F_HZ_MAX
from .params import Rig, cdu_rig
from .sensors import ENCODER_STATES_MAX

RESONANCE_FACTOR = 5.0
"""§6.3.2: measure at least five times below the first natural frequency (linearity
error < 5 %)."""

PULSATING_ORDER = 6
"""Lowest electrical order of a balanced three-phase motor's pulsating torque (Table 2.1)."""

TORQUE_ORDER_LIMIT = 2 * FDM_L
"""Torque harmonic limit in electrical orders, twice the back EMF's (§6.3.2, §7.4.2)."""


@dataclass(frozen=True, slots=True)
class Refusal:
    """Why a request cannot run on the rig, and what to change.

    Parameters
    ----------
    field : str
        ``"speed"``, ``"torque"`` or ``"motor"``: the part of the request at fault.
    reason : str
        What is wrong, with the thesis section.
    fix : str
        What to change.
    """

    field: str
    reason: str
    fix: str

    def message(self, names: Mapping[str, str] | None = None) -> str:
        """``"<field>: <reason>; <fix>"``, the field named as the caller calls it."""
        name = (names or {}).get(self.field, self.field)
        return f"{name}: {self.reason}; {self.fix}"


def resonance_speed_hz(pole_pairs: int, rig: Rig | None = None) -> float:
    """Highest speed (Hz) whose first pulsating order ``6 P f`` stays at or below
    ``f_n / 5`` (§6.3.2)."""
    rig = cdu_rig() if rig is None else rig
    return rig.torque_sensor.f_n / (RESONANCE_FACTOR * PULSATING_ORDER * pole_pairs)


def harmonic_limit_hz(pole_pairs: int, rig: Rig | None = None) -> float:
    """The thesis's design speed limit (eqs 6.1–6.3): ``f_n / 5`` over the torque's
    harmonic limit ``2 L P`` mechanical: 1.05 Hz for P = 8 with 756 Hz (the thesis's
    700 Hz design target, 140 Hz, gives its 0.97 Hz)."""
    rig = cdu_rig() if rig is None else rig
    return rig.torque_sensor.f_n / (RESONANCE_FACTOR * TORQUE_ORDER_LIMIT * pole_pairs)


def min_encoder_states(pole_pairs: int) -> int:
    """Fewest states per revolution the rig takes for ``pole_pairs``: more than ``4 L``
    per electrical revolution, a multiple of the pole pairs."""
    return (2 * TORQUE_ORDER_LIMIT + 1) * pole_pairs


def motor_refusals(pole_pairs: int, n_enc: int) -> list[Refusal]:
    """Refusals of a motor (pole pairs and table length) for the rig."""
    P, n = int(pole_pairs), int(n_enc)
    out = []
    if n > ENCODER_STATES_MAX:
        out.append(
            Refusal(
                "motor",
                f"{n} encoder states are more than the rig's encoder takes",
                f"give at most {ENCODER_STATES_MAX} states",
            )
        )
    if n % P:
        lo, hi = (n // P) * P, (n // P + 1) * P
        out.append(
            Refusal(
                "motor",
                f"{n} encoder states are not divisible by the {P} pole pairs, so the "
                "electrical revolutions would not have the same number of states (§2.1.2)",
                f"give a multiple of {P} states, e.g. {max(lo, P)} or {hi}",
            )
        )
    elif n // P <= 2 * TORQUE_ORDER_LIMIT:
        out.append(
            Refusal(
                "motor",
                f"{n} encoder states give {n // P} per electrical revolution: too coarse "
                f"for the torque harmonics up to the {TORQUE_ORDER_LIMIT}th electrical "
                "(twice the back EMF's 9th, §6.3.2, §7.4.2), which need more than "
                f"{2 * TORQUE_ORDER_LIMIT}",
                f"give at least {min_encoder_states(P)} states",
            )
        )
    return out


def speed_refusals(pole_pairs: int, n_enc: int, f_hz: float, rig: Rig | None = None):
    """Refusals of a speed for a motor of ``pole_pairs`` on ``n_enc`` states."""
    rig = cdu_rig() if rig is None else rig
    f = float(f_hz)
    out = []
    if not (math.isfinite(f) and f > 0):
        return [Refusal("speed", f"{f_hz!r} Hz is not a positive speed", "give a speed > 0")]
    if f > F_HZ_MAX:
        out.append(
            Refusal(
                "speed",
                f"{f:g} Hz is above the rig's {F_HZ_MAX:g} Hz",
                f"run at {F_HZ_MAX:g} Hz or less",
            )
        )
    per_sample = f * n_enc * rig.controller.ts
    if per_sample >= 1.0:
        f_max = 1.0 / (n_enc * rig.controller.ts)
        out.append(
            Refusal(
                "speed",
                f"{f:g} Hz moves the {n_enc}-state encoder {per_sample:.2f} states per "
                "control sample; the rig logs one state at a time (§6.5.1)",
                f"run below {f_max:.3g} Hz or give the motor fewer states",
            )
        )
    f_res = resonance_speed_hz(pole_pairs, rig)
    if f > f_res:
        fn = rig.torque_sensor.f_n
        out.append(
            Refusal(
                "speed",
                f"at {f:g} Hz the pulsating torque's first order (the {PULSATING_ORDER}th "
                f"electrical harmonic, {PULSATING_ORDER * pole_pairs}th mechanical) is at "
                f"{PULSATING_ORDER * pole_pairs * f:.0f} Hz, above {fn / RESONANCE_FACTOR:.0f} "
                f"Hz, a fifth of the torque sensor's {fn:g} Hz resonance, where its gain "
                "stops being linear (§6.3.2)",
                f"run at {math.floor(f_res * 1000) / 1000:g} Hz or less",
            )
        )
    return out


def torque_refusals(tau_ref: float, f_hz: float, rig: Rig | None = None) -> list[Refusal]:
    """Refusals of a torque set-point at a speed: the brake's range (§7.3, eq. B.1)."""
    rig = cdu_rig() if rig is None else rig
    t, f = float(tau_ref), float(f_hz)
    w = 2.0 * math.pi * f
    t_max = rig.max_torque(f)
    fric = rig.mechanics.friction(w)
    c, mech = rig.brake.c, rig.mechanics
    if t > t_max:
        f_need = (t - mech.T_c) / (c + mech.b) / (2.0 * math.pi)  # eq. B.1 plus friction
        return [
            Refusal(
                "torque",
                f"{t:g} Nm at {f:g} Hz is beyond the brake: at full strength it holds "
                f"{t_max:.3f} Nm there with the bearing friction (eq. B.1, §7.3)",
                f"lower the set-point to {math.floor(t_max * 1000) / 1000:g} Nm or run at "
                f"{math.ceil(f_need * 1000) / 1000:g} Hz or faster",
            )
        ]
    if t <= fric:
        return [
            Refusal(
                "torque",
                f"{t:g} Nm does not exceed the bearing friction at {f:g} Hz "
                f"({fric:.3f} Nm): the brake cannot set the speed (§7.3)",
                f"give a set-point above {fric:.3f} Nm",
            )
        ]
    return []


TRIPLEN_MIN = 0.01
"""Least RMS of ``sum_p k_p`` relative to a phase's RMS back EMF for a PTD campaign."""


def triplen_content(K) -> float:
    """RMS of ``sum_p k_p`` over the RMS of one phase's back EMF (0 for a balanced back
    EMF without triplen harmonics)."""
    import numpy as np

    K = np.asarray(K, dtype=float)
    return float(np.sqrt(np.mean(K.sum(axis=1) ** 2) / max(np.mean(K**2), 1e-300)))


def ptd_refusals(K) -> list[Refusal]:
    """Refusals of a motor's back EMF for the PTD calibration of a campaign."""
    c = triplen_content(K)
    if c >= TRIPLEN_MIN:
        return []
    return [
        Refusal(
            "motor",
            f"the back EMF's phases sum to {100 * c:.3f} % of a phase (RMS): with no "
            "triplen harmonics the PTD cannot see a current offset common to the phases "
            "(its torque is beta times sum_p k_p, eqs 2.3, 5.7–5.10)",
            f"give a back EMF whose three phases sum to at least {100 * TRIPLEN_MIN:g} % "
            "of a phase, e.g. a 3rd harmonic of 1 % of the fundamental or more",
        )
    ]


def rig_refusals(
    *,
    pole_pairs: int,
    n_enc: int,
    speeds_hz: Iterable[float] = (),
    torques: Iterable[float] = (),
    rig: Rig | None = None,
    K=None,
) -> list[Refusal]:
    """Every refusal of a request: the motor, each speed, each torque at each speed; with
    the back EMF table ``K`` (a campaign), also :func:`ptd_refusals`."""
    rig = cdu_rig() if rig is None else rig
    out = motor_refusals(pole_pairs, n_enc)
    if K is not None:
        out += ptd_refusals(K)
    speeds, torques = list(speeds_hz), list(torques)
    for f in speeds:
        out += speed_refusals(pole_pairs, n_enc, f, rig)
    if not out:
        for f in speeds:
            for t in torques:
                out += torque_refusals(t, f, rig)
    return out


def check_rig_request(
    *,
    pole_pairs: int,
    n_enc: int,
    speeds_hz: Iterable[float] = (),
    torques: Iterable[float] = (),
    rig: Rig | None = None,
    K=None,
    names: Mapping[str, str] | None = None,
) -> None:
    """Raise ValueError with the first refusal's :meth:`Refusal.message` (the field named
    by ``names``, e.g. ``{"speed": "--speed-hz"}``), if any (see :func:`rig_refusals`)."""
    out = rig_refusals(
        pole_pairs=pole_pairs, n_enc=n_enc, speeds_hz=speeds_hz, torques=torques, rig=rig, K=K
    )
    if out:
        raise ValueError(out[0].message(names))
