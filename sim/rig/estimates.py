"""The controller's and the analyst's estimates of the rig: the datasheet numbers (§7.4.1).

The rig's truth (:mod:`sim.rig.sensors`) and these estimates differ by the parts'
errors: for the current chain the alpha and beta of §5.1.2 (eqs 5.1, 5.2).
"""

from __future__ import annotations

from dataclasses import dataclass

from ._fields import _positive, _Replace


@dataclass(frozen=True, kw_only=True, slots=True)
class Estimates(_Replace):
    """The controller's and the analyst's datasheet estimates (§7.4.1).

    Parameters
    ----------
    G_star : float
        Estimated current chain gain (counts/A), eq. 7.16; ``w* = 1/G_star`` (eq. 7.18).
    o_star : float
        Estimated current chain offset (counts), eq. 7.19.
    u_star : float
        Estimated torque transducer gain (Nm/V), eq. 7.23.
    """

    G_star: float = 22.8  # eq. 7.16
    o_star: float = 2276.0  # eq. 7.19
    u_star: float = 1.10  # eq. 7.23

    def __post_init__(self) -> None:
        _positive(self, "G_star", "o_star", "u_star")

    @property
    def w_star(self) -> float:
        """Estimated current per ADC count (A/count), eqs 7.17–7.18."""
        return 1.0 / self.G_star
