"""The brief test run a production line gives each motor, and its measurement (§8.2.2)."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..plain import plain as _plain
from .setup import Configuration


@dataclass(frozen=True, kw_only=True, slots=True)
class ProductionSettings:
    """The brief test run and the measurement of each motor.

    Parameters
    ----------
    revs : int
        R: revolutions logged at each PTD set-point.
    setpoints : int
        S: torque set-points of the PTD run, evenly over ``torque_range`` (at least 2:
        the decoupling needs two torques, §5.3).
    torque_range : (float, float)
        Lowest and highest PTD set-point (Nm), §7.5.2's 1–5 Nm.
    f_hz : float
        Speed of every powered run (Hz), the top of §7.5.2's range.
    configuration : str
        The PRCW configuration calibrated (``"TDM"``, the thesis's best, §8.3).
    oc_speeds_hz : tuple of float
        Speeds of the open-circuit test (§7.4.3 compares two or more).
    oc_revs : int
        Revolutions per speed of the open-circuit test.
    injection_tau : float
        Set-point of the harmonic injection (Nm), §7.5.1.
    injection_tables, injection_revs : int
        Tables with independent phases, revolutions logged per table.
    injection_amplitude : float
        Peak of each injected harmonic (Nm).
    eval_torques : tuple of float
        Set-points the pulsating torque is measured at, before and after (Nm).
    eval_revs : int
        Revolutions logged per evaluation set-point.
    seed : int
        The line's seed: motor k draws from ``default_rng([seed, k])``.
    parallel : bool
        Spread each batch of runs over the cores.
    """

    revs: int = 1
    setpoints: int = 3
    torque_range: tuple[float, float] = (1.0, 5.0)
    f_hz: float = 1.0
    configuration: str = "TDM"
    oc_speeds_hz: tuple[float, ...] = (0.8, 1.0)
    oc_revs: int = 1
    injection_tau: float = 3.0
    injection_tables: int = 2
    injection_revs: int = 1
    injection_amplitude: float = 0.05
    eval_torques: tuple[float, ...] = (1.0, 3.0, 5.0)
    eval_revs: int = 1
    seed: int = 0
    parallel: bool = True

    def __post_init__(self) -> None:
        for name in ("revs", "oc_revs", "injection_tables", "injection_revs", "eval_revs"):
            _positive_int(name, getattr(self, name))
        _positive_int("setpoints", self.setpoints)
        if self.setpoints < 2:
            raise ValueError("ProductionSettings.setpoints: PTD decoupling needs at least 2")
        if isinstance(self.seed, bool) or int(self.seed) != self.seed or self.seed < 0:
            raise ValueError(f"ProductionSettings.seed must be >= 0, got {self.seed!r}")
        lo, hi = (float(x) for x in self.torque_range)
        if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
            raise ValueError(
                f"ProductionSettings.torque_range must be 0 < low < high, got {(lo, hi)}"
            )
        object.__setattr__(self, "torque_range", (lo, hi))
        object.__setattr__(self, "eval_torques", tuple(float(t) for t in self.eval_torques))
        object.__setattr__(self, "oc_speeds_hz", tuple(float(f) for f in self.oc_speeds_hz))
        if not self.eval_torques:
            raise ValueError("ProductionSettings.eval_torques: at least one set-point is needed")
        if len(self.oc_speeds_hz) < 2:
            raise ValueError("ProductionSettings.oc_speeds_hz: the open-circuit test needs two")
        if self.injection_tables * self.injection_revs < 2:
            raise ValueError("ProductionSettings: the injection needs two revolutions or more")
        cfg = Configuration.parse(self.configuration)
        if not cfg.compensates_cogging:
            raise ValueError("ProductionSettings.configuration: calibrate a PRCW method, not SIN")
        object.__setattr__(self, "configuration", cfg.name)

    @property
    def torques(self) -> np.ndarray:
        """The PTD set-points (Nm)."""
        return np.linspace(*self.torque_range, self.setpoints)

    @property
    def test_revs(self) -> int:
        """Revolutions of the PTD run, R × S."""
        return self.revs * self.setpoints

    def replace(self, **changes) -> ProductionSettings:
        import dataclasses

        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        return {f.name: _plain(getattr(self, f.name)) for f in fields(self)}


def _positive_int(name: str, v) -> None:
    if isinstance(v, bool) or int(v) != v or v < 1:
        raise ValueError(f"ProductionSettings.{name} must be a positive integer, got {v!r}")
