"""The cdu preset's cogging identified from Table 7.2 (§7.6.2).

Table 7.2 gives the increase of each PRCW method's RMS current over SIN's, averaged over
the operating range (TDM 2.8 %, PLM 3.6 %, TDM* 3.4 %). Every method is homogeneous of
degree -1 in the back EMF's scale, so the increase measures the cogging against the
torque: :func:`cogging_rms_for_current_increase` finds the cogging RMS that gives it on
the cdu preset's shape (:data:`sim.motor.CDU_COGGING_RMS` is its value for the TDM).
"""

from __future__ import annotations

import numpy as np

from ..methods import reference_current
from ..motor import CDU_COGGING_MINOR, cdu_motor


def cogging_rms_for_current_increase(
    increase_pct: float = 2.8,
    *,
    method: str = "tdm",
    star: bool = False,
    torques: tuple[float, ...] = (1.0, 2.0, 3.0, 4.0, 5.0),
    cog_minor: float = CDU_COGGING_MINOR,
) -> float:
    """The cdu preset's cogging RMS (Nm, true) at which ``method``'s RMS current exceeds
    SIN's by ``increase_pct`` on average over ``torques`` (Table 7.2: TDM 2.8 %)."""
    from scipy.optimize import brentq  # scipy.optimize only when a study runs

    base = cdu_motor(cog_rms=1.0, cog_minor=cog_minor)

    def excess(r: float) -> float:
        m = base.with_cogging(r * base.tau_cog)
        out = []
        for t in torques:
            i_m = reference_current(m, method, t, star=star)
            i_s = reference_current(m, "sin", t)
            out.append(np.sqrt(np.sum(i_m**2) / np.sum(i_s**2)) - 1.0)
        return 100.0 * float(np.mean(out)) - increase_pct

    if excess(0.0) >= 0.0:
        raise ValueError(
            f"{method} already uses {excess(0.0) + increase_pct:.2f} % more current than SIN "
            f"without cogging: no cogging gives {increase_pct} %"
        )
    return float(brentq(excess, 0.0, 5.0, xtol=1e-5))
