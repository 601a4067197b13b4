"""What the campaign of chapter 7 runs: configurations, operating range, the thesis's numbers.

- the six PRCW configurations of fig. 7.23 (SIN, FDM, TDM, PLM and the star-constrained
  FDM* and TDM*), each run uncalibrated (§7.4) and PTD-calibrated (§7.5);
- the operating range of §7.5.2: 0.5–1.0 Hz in six speeds × 1–5 Nm in five torques;
- the FDM's current harmonic limit N for a back-EMF limit L = 9 (§7.4.2), by the rule of
  :func:`fdm_harmonic_limit`;
- the thesis's results the campaign is compared with (:data:`THESIS`, which with the
  operating range and L lives in :mod:`sim.thesis`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..harmonic_limits import fdm_limits
from ..memo import Memo, content_key
from ..methods import reference_current
from ..motor import Motor
from ..thesis import CAMPAIGN as THESIS  # noqa: F401  (sim.campaign.THESIS)
from ..thesis import FDM_L as FDM_L
from ..thesis import SPEEDS_HZ as SPEEDS_HZ
from ..thesis import TORQUES_NM as TORQUES_NM


@dataclass(frozen=True, kw_only=True, slots=True)
class Configuration:
    """One PRCW configuration of fig. 7.23.

    Parameters
    ----------
    method : str
        ``sin``, ``fdm``, ``tdm`` or ``plm``.
    star : bool
        Star-connection constraint ``sum_p i_p = 0`` (eq. 2.28); the thesis's ``*``.
    """

    method: str
    star: bool = False

    @property
    def name(self) -> str:
        """Label as in fig. 7.23 (``TDM*`` for the star-constrained TDM)."""
        return self.method.upper() + ("*" if self.star else "")

    @property
    def compensates_cogging(self) -> bool:
        """SIN cannot cancel cogging (§4.2.1); the PRCW methods can."""
        return self.method != "sin"

    @classmethod
    def parse(cls, label: str) -> Configuration:
        """``"tdm*"`` -> Configuration(method="tdm", star=True)."""
        s = str(label).strip().lower()
        star = s.endswith("*")
        method = s.rstrip("*")
        if method not in ("sin", "fdm", "tdm", "plm"):
            raise ValueError(
                f"configuration {label!r}: the campaign runs sin, fdm, tdm, plm (* for star)"
            )
        return cls(method=method, star=star)


CONFIGURATIONS = tuple(Configuration.parse(s) for s in ("SIN", "FDM", "TDM", "PLM", "FDM*", "TDM*"))
"""The six configurations of fig. 7.23 in its order."""


def fdm_harmonic_limit(
    estimate: Motor,
    *,
    L: int = FDM_L,
    tau_max: float = TORQUES_NM[-1],
    margin: float = 1.1,
    n_max: int = 8,
) -> int:
    """The FDM's current harmonic limit N for a back-EMF limit L: the smallest that works.

    The FDM's targets (eq. 2.16) are solved in the minimum-norm sense (eq. 2.18). Cogging
    harmonics the back EMF can reach only through its small high harmonics (Table 2.1:
    the 18th electrical through the 9th) make that solution ill-conditioned for some N,
    and the current then grows far beyond what the torque needs (tens to thousands of A
    on the thesis-like motor, against the 25 A the LEM LTS 25-NP is rated for, §6.4.2).
    The rule: the smallest valid N >= L for which the FDM and FDM* tables at ``tau_max``
    peak at no more than ``margin`` times the TDM's (and TDM*'s) peak — the FDM then uses
    about the current of the other methods, as the thesis found (Table 7.2).

    Parameters
    ----------
    estimate : Motor
        The controller's estimate (back EMF and the cogging estimate to cancel).
    L : int
        Back-EMF harmonic limit (9, §7.4.2).
    tau_max : float
        Largest torque set-point (Nm).
    margin : float
        Allowed ratio of the FDM's peak current to the TDM's.
    n_max : int
        Largest N - L tried.

    Returns
    -------
    int

    A pure function of the estimate's tables and these arguments: a process finds each
    limit once (a tolerance study's uncalibrated estimate is the same on every rig).
    """
    key = content_key(estimate.P, estimate.K, estimate.tau_cog, L, tau_max, margin, n_max)
    return _LIMITS.get(key, lambda: _fdm_harmonic_limit(estimate, L, tau_max, margin, n_max))


_LIMITS: Memo[int] = Memo("fdm_harmonic_limit", 16)


def _fdm_harmonic_limit(estimate: Motor, L: int, tau_max: float, margin: float, n_max: int) -> int:
    i_tdm = max(
        float(np.max(np.abs(reference_current(estimate, "tdm", tau_max, star=s))))
        for s in (False, True)
    )
    tried = []
    for N in range(L, L + int(n_max) + 1):
        try:
            fdm_limits(L, N, estimate)
        except ValueError:
            continue
        peak = max(
            float(np.max(np.abs(reference_current(estimate, "fdm", tau_max, star=s, L=L, N=N))))
            for s in (False, True)
        )
        tried.append(f"N={N}: {peak:.4g} A")
        if peak <= margin * i_tdm:
            return N
    raise ValueError(
        f"fdm_harmonic_limit: no N in {L}..{L + n_max} keeps the FDM's current within "
        f"{margin:g} x the TDM's {i_tdm:.3g} A at {tau_max:g} Nm ({'; '.join(tried)})"
    )


def grid(speeds_hz: Sequence[float], torques: Sequence[float]) -> list[tuple[float, float]]:
    """The set-points, speed-major: ``[(f_hz, tau_ref), ...]`` (index ``i_f * n_t + i_t``)."""
    return [(float(f), float(t)) for f in speeds_hz for t in torques]
