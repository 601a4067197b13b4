"""What every experiment's result offers, and the motor and rig an experiment defaults to.

Each result is a frozen dataclass of arrays (for the figures) and scalars (for the
comparison with the thesis); :meth:`_Result.summary` gives the scalars, with the
thesis's values they are compared with (:data:`sim.thesis.RIG`), as a JSON-ready dict.
"""

from __future__ import annotations

from dataclasses import fields

from ...motor import Motor, cdu_motor
from ...plain import plain as _plain
from ...thesis import RIG as THESIS  # the numbers the experiments are compared with
from ..params import Rig, rig_for


class _Result:
    __slots__ = ()
    _scalars: tuple[str, ...] = ()  # the fields summary() reports
    _prefix: tuple[str, ...] = ()  # the THESIS keys (by first word) it is compared with

    def summary(self) -> dict:
        """The scalar results (and the thesis's values) as a JSON-ready dict."""
        out = {name: _plain(getattr(self, name)) for name in self._scalars}
        out["thesis"] = {k: v for k, v in THESIS.items() if k.split("_")[0] in self._prefix}
        return out

    def to_dict(self) -> dict:
        """Every field, arrays as lists."""
        return {f.name: _plain(getattr(self, f.name)) for f in fields(self)}


def _defaults(motor: Motor | None, rig: Rig | None) -> tuple[Motor, Rig]:
    motor = cdu_motor() if motor is None else motor
    return motor, (rig_for(motor) if rig is None else rig)
