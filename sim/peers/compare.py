"""The drives' calibrations beside PTD on the same rig, at the campaign's set-points.

:func:`run_peers` calibrates on the rig as each procedure does it, then applies each
compensation at every set-point (the brake holding the speed, §7.3) and measures the
pulsating torque (eq. 2.45, % of ``T_max``), true and as the torque sensor reads it:

- ``sin``: sinusoidal current on the open-circuit back EMF (§7.4.2), nothing learnt;
- ``sin+odrive``, ``sin+moteus``, ``sin+odrive-online``: the same with each drive's map
  added as its firmware adds it (:meth:`~.maps.LearntMap.per_state`): what a user of the
  drive gets with its field-oriented control. moteus applies its table only in its
  position modes, so its torque command is position mode with ``kp = kd = 0`` and the
  torque as feed-forward;
- ``tdm``: the thesis's time-domain method on the open-circuit estimates (back EMF and
  cogging, §7.4), uncalibrated;
- ``tdm+odrive``: the same method with ODrive's map as its cogging estimate: the drive's
  map on the thesis's method without PTD;
- ``tdm+ptd``: the campaign's PTD calibration (§7.5: epsilon by injection, alpha, beta
  and the cogging decoupled from the uncalibrated TDM series) and its tables (eq. 5.15).

The PTD's cost is the runs it needs: the open-circuit test, the uncalibrated TDM series
over the campaign's range and the injection runs, their logged revolutions and the time
they take at their speeds (a run's settling prefix not counted); the drives' costs are
the whole of their procedures.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..campaign.campaign import decoupling, injection, open_circuit, plan, series
from ..campaign.settings import CampaignSettings
from ..campaign.setup import Configuration
from ..campaign.stages import stage_tables
from ..methods import q_axis, reference_current, torque_constant
from ..motor import Motor, cdu_motor
from ..plain import plain
from ..rig import OperatingPoint, Rig, rig_for, run_many
from ..thesis import SPEEDS_HZ, TORQUES_NM
from .autoanticog import learn_online
from .drives import moteus_servo, odrive_servo
from .maps import Cost, LearntMap, against_cogging
from .moteus import calibrate_moteus
from .odrive import calibrate_odrive

PROCEDURES = (
    "sin",
    "sin+odrive",
    "sin+moteus",
    "sin+odrive-online",
    "tdm",
    "tdm+odrive",
    "tdm+ptd",
)
"""The compensations compared, in their order."""
TABLES = {
    "sin+odrive": "odrive",
    "sin+moteus": "moteus",
    "sin+odrive-online": "odrive-online",
    "tdm+odrive": "odrive",
    "tdm+ptd": "ptd",
}
"""The learnt table each compensation applies."""
TORQUES = (0.25, *TORQUES_NM)
"""Torque set-points compared (Nm): the campaign's and 0.25 Nm."""


@dataclass(frozen=True, kw_only=True, slots=True)
class PeersResult:
    """The comparison (module notes).

    Parameters
    ----------
    speeds_hz, torques : ndarray
        The set-points, every speed at every torque.
    true_pct, measured_pct : ndarray (n_procedures, n_speeds, n_torques)
        RMS pulsating torque, true and as measured, % of ``T_max`` (eq. 2.45).
    costs : dict of str to Cost
        Each learnt table's calibration (``odrive``, ``moteus``, ``odrive-online``, ``ptd``).
    tables : dict of str to ndarray (n_enc,)
        Each learnt table as the rig applies it (Nm at the shaft, per encoder state).
    versus_cogging : dict of str to dict
        Each table against the rig's true cogging (:func:`~.maps.against_cogging`).
    tau_cog : ndarray (n_enc,)
        The motor's true cogging (Nm).
    detail : dict
        What the procedures report beside their tables.
    wall_s : float
    """

    speeds_hz: np.ndarray
    torques: np.ndarray
    true_pct: np.ndarray
    measured_pct: np.ndarray
    costs: dict
    tables: dict
    versus_cogging: dict
    tau_cog: np.ndarray = field(repr=False)
    detail: dict = field(default_factory=dict, repr=False)
    wall_s: float = 0.0

    def results(self, name: str) -> list[dict]:
        """One procedure's rows: ``f_hz``, ``tau_ref``, true and measured %."""
        k = PROCEDURES.index(name)
        return [
            {
                "f_hz": float(f),
                "tau_ref": float(t),
                "pulsating_true_pct": float(self.true_pct[k, i, j]),
                "pulsating_measured_pct": float(self.measured_pct[k, i, j]),
            }
            for i, f in enumerate(self.speeds_hz)
            for j, t in enumerate(self.torques)
        ]

    def to_dict(self) -> dict:
        """JSON-ready: ``{"procedures": {NAME: {"calibration", "results"}}, ...}``."""
        procs = {}
        for name in PROCEDURES:
            table = TABLES.get(name)
            cost = self.costs.get(table) if table else None
            procs[name] = {
                "calibration": cost.to_dict() if cost else None,
                "table": table,
                "results": self.results(name),
            }
        return {
            "procedures": procs,
            "tables": {k: {"versus_cogging": v} for k, v in self.versus_cogging.items()},
            "speeds_hz": self.speeds_hz.tolist(),
            "torques": self.torques.tolist(),
            "detail": plain(self.detail),
            "wall_s": self.wall_s,
        }

    def arrays(self) -> dict[str, np.ndarray]:
        """Named arrays (stored with a job)."""
        out = {
            "speeds_hz": self.speeds_hz,
            "torques": self.torques,
            "true_pct": self.true_pct,
            "measured_pct": self.measured_pct,
            "tau_cog": self.tau_cog,
        }
        for k, v in self.tables.items():
            out[f"table_{k}"] = v
        return out


def _ptd(motor: Motor, rig: Rig, seed: int, parallel: bool):
    """The campaign's PTD calibration (§7.5): the open-circuit estimates, the calibrated
    estimates and the cost of the runs they took."""
    s = CampaignSettings(configurations=("TDM",), induced=False, seed=seed, parallel=parallel)
    t0 = time.perf_counter()
    p = plan(motor, rig, s, None)
    oc = open_circuit(p)
    runs_u = series(p, oc.estimates, p.seed + 10_000)
    gain = injection(p, oc.estimate)
    dec = decoupling(p, oc, runs_u, gain.epsilon)
    wall = time.perf_counter() - t0
    revs = (
        len(s.speeds_hz) * s.oc_revs + len(p.ops) * s.revs + s.injection_tables * s.injection_revs
    )
    sim_s = (
        sum(s.oc_revs / f for f in s.speeds_hz)
        + sum(s.revs / op.f_hz for op in p.ops)
        + s.injection_tables * s.injection_revs / s.injection_f_hz
    )
    return oc, dec, Cost(revolutions=float(revs), sim_s=float(sim_s), wall_s=wall)


def sin_plus(est: Motor, tau: float, comp: np.ndarray) -> np.ndarray:
    """Sinusoidal commutation of ``tau + comp`` (Nm, per state) on the estimate's unit
    q-axis currents: what a drive's FOC makes of a torque command with its map added."""
    return q_axis(est) * ((tau + comp) / torque_constant(est))[:, None]


def _tables_at(name, tau, oc, dec, maps, L):
    """The reference table of compensation ``name`` at torque ``tau`` (A)."""
    est = oc.estimate
    if name == "sin":
        return stage_tables(oc.estimates, Configuration(method="sin"), [tau], P=est.P, L=L)[0]
    if name.startswith("sin+"):
        return sin_plus(est, tau, maps[TABLES[name]])
    if name == "tdm":
        return stage_tables(oc.estimates, Configuration(method="tdm"), [tau], P=est.P, L=L)[0]
    if name == "tdm+odrive":  # the map as the cogging estimate: tau_cog* = -comp
        return reference_current(est.with_cogging(-maps["odrive"]), "tdm", tau, cogging=True)
    return stage_tables(dec.estimates, Configuration(method="tdm"), [tau], P=est.P, L=L)[0]


def run_peers(
    motor: Motor | None = None,
    rig: Rig | None = None,
    *,
    speeds_hz: Sequence[float] = SPEEDS_HZ,
    torques: Sequence[float] = TORQUES,
    revs: int = 2,
    seed: int = 0,
    parallel: bool = True,
    progress=None,
) -> PeersResult:
    """Calibrate each procedure on the rig and compare them at every set-point (module
    notes). ``progress(fraction, message)`` is told each step."""
    motor = cdu_motor() if motor is None else motor
    rig = rig_for(motor) if rig is None else rig
    speeds = np.asarray([float(f) for f in speeds_hz])
    taus = np.asarray([float(t) for t in torques])
    if speeds.size == 0 or taus.size == 0:
        raise ValueError("speeds_hz and torques: at least one of each is needed")
    say = progress or (lambda f, m: None)
    t0 = time.perf_counter()
    say(0.0, "PTD: open-circuit test, uncalibrated TDM series, injection (§7.4, §7.5)")
    oc, dec, ptd_cost = _ptd(motor, rig, seed, parallel)
    est, n = oc.estimate, motor.n_enc
    say(0.3, "ODrive v0.5.6 anticogging calibration (3600 bins)")
    learnt: dict[str, LearntMap] = {}
    learnt["odrive"] = calibrate_odrive(
        motor, rig, odrive_servo(rig), commutation=est, seed=seed + 1
    )
    say(0.45, "moteus cogging calibration (backwards, then forwards)")
    learnt["moteus"] = calibrate_moteus(
        motor, rig, moteus_servo(rig), commutation=est, seed=seed + 3
    )
    say(0.6, "ODrive auto-anticog on-line learning")
    learnt["odrive-online"] = learn_online(
        motor, rig, odrive_servo(rig), commutation=est, seed=seed + 5
    )
    maps = {k: v.per_state(n) for k, v in learnt.items()}
    maps["ptd"] = -dec.estimates.tau_cog / dec.estimates.epsilon  # true units (§7.5.1)
    costs = {k: v.cost for k, v in learnt.items()} | {"ptd": ptd_cost}
    say(0.7, f"{len(PROCEDURES)} compensations at {speeds.size * taus.size} set-points")
    L = CampaignSettings().L
    ops, I = [], []
    for name in PROCEDURES:
        for f in speeds:
            for t in taus:
                ops.append(OperatingPoint(tau_ref=float(t), f_hz=float(f)))
                I.append(_tables_at(name, float(t), oc, dec, maps, L))
    runs = run_many(motor, I, ops, rig, revs=revs, seeds=seed + 50_000, parallel=parallel)
    shape = (len(PROCEDURES), speeds.size, taus.size)
    true_pct = np.array([r.pulsating_pct_true for r in runs]).reshape(shape)
    meas_pct = np.array([r.pulsating_pct for r in runs]).reshape(shape)
    say(1.0, "done")
    return PeersResult(
        speeds_hz=speeds,
        torques=taus,
        true_pct=true_pct,
        measured_pct=meas_pct,
        costs=costs,
        tables=maps,
        versus_cogging={k: against_cogging(v, motor.tau_cog) for k, v in maps.items()},
        tau_cog=np.asarray(motor.tau_cog, dtype=float),
        detail={k: v.detail for k, v in learnt.items()}
        | {"ptd": {"epsilon": float(dec.estimates.epsilon)}},
        wall_s=time.perf_counter() - t0,
    )
