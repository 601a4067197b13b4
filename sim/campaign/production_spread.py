"""The manufacturing spread of the motors off a production line (§8.2.2, §4.3.3).

Each motor is the cdu preset (:func:`sim.motor.cdu_preset`, the series of
:func:`sim.motor.cdu_motor`, 4096 states, P = 8) with its own back-EMF amplitude,
harmonic content, per-phase scale and shift (§4.3.3); its own cogging amplitude and the
amplitude and phase of each cogging harmonic (magnet placement); its drive's current
chain drawn within the parts' datasheets (:class:`~sim.rig.tolerance.PartTolerances`,
with the winding that chain identifies as eq. 7.1's 46.3 A); and the test bench's torque
sensor gain (§7.5.1: the share of the housing torque the piezos carry).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, fields

import numpy as np

from ..motor import CduPreset, Motor, cdu_preset, cogging_from_harmonics, emf_from_harmonics
from ..plain import plain as _plain
from ..rig import Rig
from ..rig.tolerance import PartTolerances, with_chain

N_ENC = 4096
"""Encoder states of a motor off the line (the cdu preset's)."""


@functools.lru_cache(maxsize=1)
def _nominal() -> CduPreset:
    """The line's nominal motor: the cdu preset's series, built once per process."""
    return cdu_preset()


def _zero_parts() -> PartTolerances:
    return PartTolerances(
        lem_gain=0.0,
        lem_offset_V=0.0,
        resistor=0.0,
        adc_gain_lsb=0.0,
        adc_offset_lsb=0.0,
        channel_gain_lsb=0.0,
        channel_offset_lsb=0.0,
    )


@dataclass(frozen=True, kw_only=True, slots=True)
class ProductionSpread:
    """Manufacturing spread of the motors off the line (docs/production.md justifies each).

    Relative spreads and angles are standard deviations of normal draws; the current
    chain's parts are drawn uniformly within their datasheet limits
    (:meth:`~sim.rig.tolerance.PartTolerances.draw`).

    Parameters
    ----------
    k_amplitude : float
        Back-EMF amplitude, common to all harmonics and phases (relative): magnet
        remanence and air gap.
    k_harmonics : float
        Each back-EMF harmonic above the fundamental (relative to its own amplitude):
        magnet shape and magnetisation.
    k_scale : float
        Each phase's back-EMF scale (relative), §4.3.3 "magnitude variation".
    k_shift_deg : float
        Each phase's back-EMF shift (electrical degrees), §4.3.3 "phase variation".
    cog_amplitude : float
        Cogging amplitude, common to its harmonics (relative).
    cog_harmonics : float
        Each cogging harmonic's amplitude (relative to its own): magnet placement.
    cog_phase_deg : float
        Each cogging harmonic's phase (degrees of its own period): magnet placement.
    sensor_gain : float
        The bench's torque sensor gain (relative): the share of the housing torque the
        piezos carry (§6.5.2, §7.5.1), set again each time a motor is clamped.
    parts : PartTolerances
        Datasheet limits of the drive's current chain (§6.4.2, §7.4.1).
    """

    k_amplitude: float = 0.015
    k_harmonics: float = 0.10
    k_scale: float = 0.005
    k_shift_deg: float = 0.3
    cog_amplitude: float = 0.15
    cog_harmonics: float = 0.10
    cog_phase_deg: float = 10.0
    sensor_gain: float = 0.025
    parts: PartTolerances = PartTolerances()

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "parts":
                if not isinstance(self.parts, PartTolerances):
                    raise ValueError("ProductionSpread.parts must be a PartTolerances")
                continue
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
                raise ValueError(f"ProductionSpread.{f.name} must be a finite number, got {v!r}")
            if v < 0:
                raise ValueError(f"ProductionSpread.{f.name} must be >= 0, got {v!r}")
        for name in ("k_amplitude", "k_harmonics", "k_scale", "cog_amplitude", "cog_harmonics"):
            if getattr(self, name) > 0.5:
                raise ValueError(f"ProductionSpread.{name}: a relative spread above 0.5")
        if self.sensor_gain > 0.2:
            raise ValueError("ProductionSpread.sensor_gain: a relative spread above 0.2")
        if self.k_shift_deg > 10 or self.cog_phase_deg > 90:
            raise ValueError("ProductionSpread: shifts beyond 10° (back EMF) or 90° (cogging)")

    @classmethod
    def none(cls) -> ProductionSpread:
        """No spread at all: every motor is the nominal cdu motor on the nominal chain."""
        return cls(
            k_amplitude=0.0,
            k_harmonics=0.0,
            k_scale=0.0,
            k_shift_deg=0.0,
            cog_amplitude=0.0,
            cog_harmonics=0.0,
            cog_phase_deg=0.0,
            sensor_gain=0.0,
            parts=_zero_parts(),
        )

    def to_dict(self) -> dict:
        """Plain dict (the parts as their own dict)."""
        out = {f.name: _plain(getattr(self, f.name)) for f in fields(self) if f.name != "parts"}
        out["parts"] = {f.name: _plain(getattr(self.parts, f.name)) for f in fields(self.parts)}
        return out

    def draw(self, rng: np.random.Generator, rig: Rig) -> tuple[Motor, Rig]:
        """One motor off the line and the bench rig it is tested on (its drive's chain).

        Parameters
        ----------
        rng : numpy.random.Generator
            The motor's own generator.
        rig : Rig
            The nominal bench and drive.

        Returns
        -------
        (Motor, Rig)
        """
        pre = _nominal()
        emf = pre.emf
        a = 1.0 + self.k_amplitude * rng.standard_normal()
        h = 1.0 + self.k_harmonics * rng.standard_normal(len(emf))
        h[0] = 1.0  # the fundamental carries only the common amplitude
        harmonics = [(n, A * a * h[j], ph) for j, (n, A, ph) in enumerate(emf)]
        scale = np.asarray(pre.scale) * (1.0 + self.k_scale * rng.standard_normal(3))
        shift = np.asarray(pre.shift_deg) + self.k_shift_deg * rng.standard_normal(3)
        K = emf_from_harmonics(  # §4.3.3: per-phase scale and shift
            P=pre.P, harmonics=harmonics, n_enc=N_ENC, scale=scale, shift_deg=shift
        )
        cog = pre.cogging
        c = 1.0 + self.cog_amplitude * rng.standard_normal()
        ch = 1.0 + self.cog_harmonics * rng.standard_normal(len(cog))
        cph = self.cog_phase_deg * rng.standard_normal(len(cog))
        cogging = [(n, A * c * ch[j], ph + cph[j]) for j, (n, A, ph) in enumerate(cog)]
        tau_cog = cogging_from_harmonics(P=pre.P, harmonics=cogging, n_enc=N_ENC)
        motor = Motor(P=pre.P, K=K, tau_cog=tau_cog, name="line motor")
        cs = self.parts.draw(rng, base=rig.current_sensor)
        g = 1.0 + self.sensor_gain * rng.standard_normal()
        ts = rig.torque_sensor
        bench = with_chain(rig, cs).replace(torque_sensor=ts.replace(share=ts.share * g))
        return motor, bench
