"""On-line PTD on the simulated rig: the tables rebuilt while the motor runs (§9.1.3).

:func:`run_online` starts from the uncalibrated rig, as the campaign does (§7.4): the
open-circuit test gives the back EMF and cogging estimates, harmonic injection the torque
sensor's identified dynamics (ε and ``H``, §5.4), the tables are the uncalibrated TDM's.
Then the motor runs a torque profile at one speed, :data:`STEP_ORDER` (``steps``: each
set-point for ``step_revs`` revolutions in turn, big steps first) or one torque
(``constant``). Every revolution the observer (:mod:`.observers`) gives the pulsating
torque at the motor, which the recursive decoupling (:class:`.estimator.OnlinePTD`)
takes with that revolution's table; every ``update_every`` revolutions it is solved and
the tables are rebuilt from its alpha, beta and cogging by eq. 5.15 (the campaign's
calibrated tables, :func:`sim.campaign.stage_tables`). Each block of ``step_revs``
revolutions at one set-point is one rig run from that set-point's steady state: the
transients between set-points are not simulated.

After each update the tables are measured at every set-point (one revolution each, the
motor as warm as it is then): the ripple against revolutions. At the end, on the motor
as warm as the run left it, the final tables are set beside batch PTD's (the campaign's
calibration, done cold before the run), the drive's own on-line learning (ODrive's
auto-anticog, :mod:`sim.peers.autoanticog`, learnt cold, added to SIN as the drive adds
it) and the uncalibrated TDM.

With ``temperature_rise`` the motor warms linearly over the run (:mod:`.drift`): the back
EMF and cogging fall with the magnets' remanence, the winding's resistance rises; the
controller's back-EMF estimate stays the cold one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..campaign.campaign import decoupling, injection, open_circuit, plan, series
from ..campaign.settings import CampaignSettings
from ..campaign.setup import Configuration
from ..campaign.stages import StageEstimates, stage_tables
from ..evaluate import T_MAX_RIG, pulsating_pct
from ..motor import Motor, cdu_motor
from ..plain import plain
from ..rig import OperatingPoint, Rig, rig_for, run_many
from .conditions import speed_study
from .drift import warm_motor, warm_rig
from .dynamic import dynamic_study
from .estimator import Estimate, OnlinePTD
from .observers import EncoderObserver, SensorObserver, observer_error_pct

OBSERVERS = ("sensor", "encoder")
PROFILES = ("steps", "constant")
STEP_ORDER = (1.0, 5.0, 2.0, 4.0, 3.0)
"""The ``steps`` profile's set-points in the order visited (Nm)."""
TDM = Configuration(method="tdm")


@dataclass(frozen=True, kw_only=True, slots=True)
class OnlineSettings:
    """What an on-line run does.

    Parameters
    ----------
    observer : {"sensor", "encoder"}
    revs : int
        Revolutions of the run.
    speed_hz : float
    profile : {"steps", "constant"}
    torques : tuple of float
        The set-points (Nm): visited by ``steps``, measured at the end; ``constant`` runs
        at the middle one.
    step_revs : int
        Revolutions at each set-point before the next.
    update_every : int
        Revolutions between two rebuilds of the tables (N).
    forgetting : float
        The estimator's forgetting factor per revolution.
    temperature_rise : float
        Kelvin the motor warms over the run.
    speed_study : bool
        Also run the final and batch tables over :data:`~.conditions.SPEEDS_HZ` at 3 Nm
        (:func:`~.conditions.speed_study`, §9.1.2's natural frequencies).
    dynamic_study : bool
        Also run them through a torque step and a ramp between the lowest and highest
        set-point (:func:`~.dynamic.dynamic_study`, §9.1.2's dynamic set-points).
    seed : int
    parallel : bool
        Spread the measurement runs over the cores.
    """

    observer: str = "sensor"
    revs: int = 40
    speed_hz: float = 1.0
    profile: str = "steps"
    torques: tuple[float, ...] = STEP_ORDER
    step_revs: int = 2
    update_every: int = 4
    forgetting: float = 0.95
    temperature_rise: float = 0.0
    speed_study: bool = False
    dynamic_study: bool = False
    seed: int = 0
    parallel: bool = True

    def __post_init__(self) -> None:
        if self.observer not in OBSERVERS:
            raise ValueError(f"observer must be one of {OBSERVERS}, got {self.observer!r}")
        if self.profile not in PROFILES:
            raise ValueError(f"profile must be one of {PROFILES}, got {self.profile!r}")
        for name in ("revs", "step_revs", "update_every"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 1):
                raise ValueError(f"{name} must be a whole number >= 1, got {v!r}")
        if not 0.0 < self.forgetting <= 1.0:
            raise ValueError(f"forgetting must be in (0, 1], got {self.forgetting!r}")
        if not self.torques:
            raise ValueError("torques: at least one set-point is needed")
        if not 0.0 <= self.temperature_rise <= 150.0:
            raise ValueError(f"temperature_rise must be 0 to 150 K, got {self.temperature_rise!r}")

    def torque_at(self, block: int) -> float:
        """The set-point of block ``block`` (Nm)."""
        if self.profile == "constant":
            return float(sorted(self.torques)[len(self.torques) // 2])
        return float(self.torques[block % len(self.torques)])


@dataclass(frozen=True, kw_only=True, slots=True)
class OnlineResult:
    """What :func:`run_online` measured (module notes).

    ``revolutions`` has one row per revolution: ``rev`` (1-based), ``tau_ref``, ``f_hz``,
    ``pulsating_true_pct`` of that revolution, ``observer_error_pct`` (the observer
    against the true pulsating torque, % of T_max), ``temperature_k`` and the estimate
    in use after it (``alpha``, ``beta`` A, ``cogging_rms_nm`` true units).
    ``updates`` has one row per rebuild: ``rev`` and the true ripple with those tables at
    each set-point (``pct``). ``reached_rev`` is the first revolution from which every
    rebuild's tables are within 1.25 times batch PTD's ripple (or 0.05 percentage points
    above it) at every set-point, ``reached_2x_rev`` within twice it. ``final_pct``,
    ``batch_pct``, ``peer_pct`` and ``uncalibrated_pct`` map each set-point (``"1.0"``) to
    the true ripple, % of T_max.
    """

    settings: OnlineSettings
    revolutions: list[dict]
    updates: list[dict]
    final_pct: dict[str, float]
    batch_pct: dict[str, float]
    peer_pct: dict[str, float]
    uncalibrated_pct: dict[str, float]
    reached_rev: int | None
    reached_2x_rev: int | None
    cost: dict
    final: dict
    batch: dict
    speeds: dict | None = None
    dynamic: dict | None = None
    wall_s: float = 0.0
    tau_cog_final: np.ndarray = field(default=None, repr=False)  # type: ignore[assignment]
    tau_cog_true: np.ndarray = field(default=None, repr=False)  # type: ignore[assignment]

    def to_dict(self) -> dict:
        """JSON-ready (the ``--json`` object)."""
        s = self.settings
        return plain(
            {
                "settings": {
                    "observer": s.observer,
                    "revs": s.revs,
                    "speed_hz": s.speed_hz,
                    "profile": s.profile,
                    "torques": list(s.torques),
                    "step_revs": s.step_revs,
                    "update_every": s.update_every,
                    "forgetting": s.forgetting,
                    "temperature_rise": s.temperature_rise,
                    "speed_study": s.speed_study,
                    "dynamic_study": s.dynamic_study,
                    "seed": s.seed,
                },
                "revolutions": self.revolutions,
                "updates": self.updates,
                "final_pct": self.final_pct,
                "batch_pct": self.batch_pct,
                "peer_pct": self.peer_pct,
                "uncalibrated_pct": self.uncalibrated_pct,
                "reached_rev": self.reached_rev,
                "reached_2x_rev": self.reached_2x_rev,
                "cost": self.cost,
                "final": self.final,
                "batch": self.batch,
                "speeds": self.speeds,
                "dynamic": self.dynamic,
                "wall_s": self.wall_s,
            }
        )

    def arrays(self) -> dict[str, np.ndarray]:
        """Named arrays (stored with a job): per revolution, and the cogging estimates."""
        rows = self.revolutions
        return {
            "rev": np.array([r["rev"] for r in rows], dtype=float),
            "tau_ref": np.array([r["tau_ref"] for r in rows]),
            "pulsating_true_pct": np.array([r["pulsating_true_pct"] for r in rows]),
            "observer_error_pct": np.array([r["observer_error_pct"] for r in rows]),
            "alpha": np.array([r["alpha"] for r in rows]),
            "beta": np.array([r["beta"] for r in rows]),
            "cogging_rms_nm": np.array([r["cogging_rms_nm"] for r in rows]),
            "tau_cog_final": self.tau_cog_final,
            "tau_cog_true": self.tau_cog_true,
        }


def _key(t: float) -> str:
    return f"{float(t):.1f}" if float(t) == round(float(t), 1) else f"{float(t):g}"


def _stage(e: Estimate, K: np.ndarray, fdm_N: int) -> StageEstimates:
    """An on-line estimate as the campaign's calibrated stage (tables by eq. 5.15)."""
    return StageEstimates(
        stage="calibrated",
        K=K,
        tau_cog=e.tau_cog,
        alpha=e.alpha,
        beta=e.beta,
        epsilon=e.epsilon,
        fdm_N=fdm_N,
    )


def _measure(motor, rig, tables, torques, f_hz, seed, parallel, revs=1) -> dict[str, float]:
    """True ripple of each table at its set-point (% of T_max)."""
    ops = [OperatingPoint(tau_ref=float(t), f_hz=f_hz) for t in torques]
    runs = run_many(motor, tables, ops, rig, revs=revs, seeds=seed, parallel=parallel)
    return {_key(t): float(r.pulsating_pct_true) for t, r in zip(torques, runs, strict=True)}


@dataclass(slots=True)
class _Loop:
    """The on-line run's state between blocks."""

    est: OnlinePTD
    stage: StageEstimates
    current: Estimate | None = None
    t_update: float = 0.0
    t_rig: float = 0.0
    solves: int = 0
    rejected: int = 0
    rows: list = field(default_factory=list)
    updates: list = field(default_factory=list)


def run_online(
    motor: Motor | None = None,
    rig: Rig | None = None,
    settings: OnlineSettings | None = None,
    *,
    progress=None,
) -> OnlineResult:
    """On-line PTD from the uncalibrated rig (module notes)."""
    t_start = time.perf_counter()
    motor = cdu_motor() if motor is None else motor
    rig = rig_for(motor) if rig is None else rig
    s = OnlineSettings() if settings is None else settings
    say = progress or (lambda f, m: None)
    say(0.0, "open-circuit test and harmonic injection (§7.4, §5.4)")
    cs = CampaignSettings(configurations=("TDM",), induced=False, seed=s.seed, parallel=s.parallel)
    p = plan(motor, rig, cs, None)
    oc = open_circuit(p)
    gain = injection(p, oc.estimate)
    t_prep = time.perf_counter() - t_start
    say(0.1, "batch PTD, cold (§7.5)")
    dec = decoupling(p, oc, series(p, oc.estimates, p.seed + 10_000), gain.epsilon)
    say(0.2, "the drive's own on-line learning, cold (auto-anticog)")
    from ..peers import learn_online, odrive_servo

    peer = learn_online(motor, rig, odrive_servo(rig), commutation=oc.estimate, seed=s.seed + 5)
    observer = (
        SensorObserver(gain, cs.injection_f_hz)
        if s.observer == "sensor"
        else EncoderObserver(rig, motor.P)
    )
    K = oc.estimates.K
    band = observer.max_order(s.speed_hz, motor.n_enc)
    lp = _Loop(
        est=OnlinePTD(
            K, P=motor.P, epsilon=observer.epsilon, forgetting=s.forgetting, max_order=band
        ),
        stage=oc.estimates,
    )
    n_blocks = -(-s.revs // s.step_revs)
    for b in range(n_blocks):
        _block(lp, b, s, motor, rig, observer, oc, gain)
        last = lp.rows[-1]
        say(
            0.25 + 0.6 * len(lp.rows) / s.revs,
            f"revolution {last['rev']} of {s.revs}: {last['pulsating_true_pct']:.3f} % "
            f"at {last['tau_ref']:g} Nm",
        )
    say(0.9, "the final tables beside batch PTD and the drive's learning")
    dT = s.temperature_rise
    m_end, r_end = warm_motor(motor, dT), warm_rig(rig, dT)
    taus = list(s.torques)
    fin = _tables(lp.stage, taus, motor.P)
    bat = _tables(dec.estimates, taus, motor.P)
    unc = _tables(oc.estimates, taus, motor.P)
    from ..peers.compare import sin_plus

    comp = peer.per_state(motor.n_enc)
    pee = [sin_plus(oc.estimate, t, comp) for t in taus]
    seed = s.seed + 70_000
    final_pct = _measure(m_end, r_end, fin, taus, s.speed_hz, seed, s.parallel, revs=2)
    batch_pct = _measure(m_end, r_end, bat, taus, s.speed_hz, seed, s.parallel, revs=2)
    peer_pct = _measure(m_end, r_end, pee, taus, s.speed_hz, seed, s.parallel, revs=2)
    unc_pct = _measure(m_end, r_end, unc, taus, s.speed_hz, seed, s.parallel, revs=2)
    speeds = None
    if s.speed_study:
        say(0.95, "the tables over speed: the torque sensor's mode (§9.1.2)")
        t3 = [_tables(st, [3.0], motor.P)[0] for st in (lp.stage, dec.estimates, oc.estimates)]
        speeds = speed_study(
            m_end,
            r_end,
            dict(zip(("on-line PTD", "batch PTD", "uncalibrated TDM"), t3, strict=True)),
            seed=seed + 1,
            parallel=s.parallel,
        )
    dynamic = None
    if s.dynamic_study:
        say(0.97, "the tables through a torque step and a ramp (§9.1.2)")
        named = {
            "on-line PTD": lp.stage,
            "batch PTD": dec.estimates,
            "uncalibrated TDM": oc.estimates,
        }
        lo, hi = min(s.torques), max(s.torques)
        if hi > lo:
            dynamic = {
                kind: dynamic_study(
                    m_end,
                    r_end,
                    named,
                    tau0=lo,
                    tau1=hi,
                    f_hz=s.speed_hz,
                    ramp_s=ramp,
                    seed=seed + 2,
                )
                for kind, ramp in (("step", 0.0), ("ramp", 0.5))
            }
    say(1.0, "done")
    cur = lp.current
    return OnlineResult(
        settings=s,
        revolutions=lp.rows,
        updates=lp.updates,
        final_pct=final_pct,
        batch_pct=batch_pct,
        peer_pct=peer_pct,
        uncalibrated_pct=unc_pct,
        reached_rev=_reached(lp.updates, batch_pct),
        reached_2x_rev=_reached(lp.updates, batch_pct, 2.0, 0.0),
        cost={
            "preparation_s": t_prep,
            "update_s_per_rev": lp.t_update / max(1, len(lp.rows)),
            "rig_s_per_rev": lp.t_rig / max(1, len(lp.rows)),
            "update_share": lp.t_update / lp.t_rig if lp.t_rig > 0 else None,
            "updates": lp.solves,
            "rejected": lp.rejected,
        },
        final={
            "alpha": None if cur is None else cur.alpha.tolist(),
            "beta": None if cur is None else cur.beta.tolist(),
            "cogging_rms_nm": None if cur is None else cur.cogging_rms / cur.epsilon,
        },
        batch={
            "alpha": dec.estimates.alpha.tolist(),
            "beta": dec.estimates.beta.tolist(),
            "epsilon": float(dec.estimates.epsilon),
            "cogging_rms_nm": float(np.sqrt(np.mean(dec.estimates.tau_cog**2)))
            / float(dec.estimates.epsilon),
        },
        speeds=speeds,
        dynamic=dynamic,
        wall_s=time.perf_counter() - t_start,
        tau_cog_final=(np.zeros(motor.n_enc) if cur is None else cur.tau_cog / cur.epsilon),
        tau_cog_true=np.asarray(warm_motor(motor, dT).tau_cog, dtype=float),
    )


def _tables(stage: StageEstimates, torques, P: int) -> list[np.ndarray]:
    return stage_tables(stage, TDM, torques, P=P, L=CampaignSettings().L)


def _block(lp: _Loop, b: int, s: OnlineSettings, motor, rig, observer, oc, gain) -> None:
    """One block of ``step_revs`` revolutions at one set-point: run, observe, update."""
    tau = s.torque_at(b)
    rev0 = b * s.step_revs
    n_rev = min(s.step_revs, s.revs - rev0)
    dT = s.temperature_rise * (rev0 + 0.5 * n_rev) / s.revs
    m_b, r_b = warm_motor(motor, dT), warm_rig(rig, dT)
    t0 = time.perf_counter()
    table = _tables(lp.stage, [tau], motor.P)[0]
    lp.t_update += time.perf_counter() - t0
    t0 = time.perf_counter()
    op = OperatingPoint(tau_ref=tau, f_hz=s.speed_hz)
    r = run_many(m_b, [table], [op], r_b, revs=n_rev, seeds=s.seed + 100 + b)[0]
    lp.t_rig += time.perf_counter() - t0
    # the open-circuit cogging is read through the sensor's gain (§7.4.3): in true units
    cog0 = float(np.sqrt(np.mean(oc.estimates.tau_cog**2))) / float(gain.epsilon)
    for k in range(n_rev):
        t0 = time.perf_counter()
        lp.est.update(r.i_ref[k], observer.observe(r, k, cut=False))  # it cuts to its band
        rev = rev0 + k + 1
        if rev % s.update_every == 0:
            _solve(lp, cog0)
        lp.t_update += time.perf_counter() - t0
        obs = observer.observe(r, k)  # for the record: the observer's error
        e = lp.current
        lp.rows.append(
            {
                "rev": rev,
                "tau_ref": tau,
                "f_hz": float(r.f_hz_mean),
                "pulsating_true_pct": pulsating_pct(r.tau_true[k], T_MAX_RIG),
                "observer_error_pct": observer_error_pct(
                    obs, observer.epsilon, r.tau_true[k], T_MAX_RIG
                ),
                "temperature_k": dT,
                "alpha": (np.ones(3) if e is None else e.alpha / e.epsilon).tolist(),
                "beta": (np.zeros(3) if e is None else e.beta).tolist(),
                "cogging_rms_nm": cog0 if e is None else e.cogging_rms / e.epsilon,
            }
        )
        if rev % s.update_every == 0 and lp.current is not None:
            taus = list(s.torques)
            pct = _measure(
                m_b,
                r_b,
                _tables(lp.stage, taus, motor.P),
                taus,
                s.speed_hz,
                s.seed + 50_000 + rev,
                s.parallel,
            )
            lp.updates.append({"rev": rev, "temperature_k": dT, "pct": pct})


ALPHA_BOUND = 0.5
"""The largest relative current-scaling error an update may hold (``|alpha/eps - 1|``)."""
BETA_BOUND_A = 5.0
"""The largest current offset an update may hold (A)."""
COGGING_BOUND = 3.0
"""The largest cogging estimate an update may hold, times the open-circuit one (RMS)."""


def plausible(e: Estimate, cog_rms0: float) -> bool:
    """Whether an estimate is one a motor can have: every alpha within
    :data:`ALPHA_BOUND` of epsilon, every beta within :data:`BETA_BOUND_A`, the cogging
    within :data:`COGGING_BOUND` of the open-circuit estimate's RMS ``cog_rms0`` (true
    units, as the estimate's is taken). A poor observer's
    estimate outside these is not used: the tables stay as they were (bounded, never
    diverging)."""
    a = e.alpha / e.epsilon
    return bool(
        np.all(np.abs(a - 1.0) < ALPHA_BOUND)
        and np.all(np.abs(e.beta) < BETA_BOUND_A)
        and e.cogging_rms / e.epsilon < COGGING_BOUND * max(cog_rms0, 1e-3)
    )


def _solve(lp: _Loop, cog_rms0: float) -> None:
    """Solve the estimator and rebuild the stage the tables come from; with too little
    spread of torque in its memory, beta and the cogging only; an implausible estimate
    is left out (:func:`plausible`)."""
    lp.solves += 1
    try:
        e = lp.est.solve()
    except ValueError:
        e = lp.est.solve(fix_alpha=True)
    if not plausible(e, cog_rms0):
        lp.rejected += 1
        return
    lp.current = e
    lp.stage = _stage(e, lp.est.K, lp.stage.fdm_N)


def _reached(
    updates: list[dict], batch: dict[str, float], factor: float = 1.25, plus: float = 0.05
) -> int | None:
    """The first revolution from which every later update's ripple is within ``factor``
    times batch PTD's (or ``plus`` percentage points above it) at every set-point."""
    ok = [all(u["pct"][k] <= max(factor * v, v + plus) for k, v in batch.items()) for u in updates]
    reached = None
    for u, good in zip(updates, ok, strict=True):
        if good and reached is None:
            reached = u["rev"]
        elif not good:
            reached = None
    return reached
