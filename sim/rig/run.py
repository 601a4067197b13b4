"""Running the simulated rig: operating points in, position-based logs out (§6.5.1).

``run`` simulates one operating point, ``run_many`` many in one compiled call (the way a
campaign uses the rig); ``run_open_circuit`` turns the unpowered motor with the external
drive (§7.1.1); ``run_locked`` holds the rotor for current-loop tests (§7.2). Each packs
its points into one :class:`~sim.rig.startup.Batch` (checked before anything is
simulated, every run started from its steady state) and runs it through
:func:`~sim.rig.startup.simulate`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..dispatch import current_mapper
from ..methods import reference_current
from ..motor import Motor
from ..thesis import FDM_L
from .checks import check_revs, check_rig_motor, check_seed, check_speed
from .params import Rig, cdu_rig, check_loop_stable, rig_for
from .results import OperatingPoint, RigRun, Trace, run_from_records, trace_from_records
from .startup import (
    Progress,
    locked_start,
    make_batch,
    open_circuit_decay,
    open_circuit_start,
    powered_start,
    reference_counts,
    rig_params,
    simulate,
    tables,
)

RIG_FDM_OPTIONS = {"L": FDM_L}  # §7.4.2
"""FDM options on the rig: back EMF cut after the 9th electrical harmonic (§7.4.2)."""


def _run_powered(
    motor: Motor,
    I_refs,
    ops,
    rig: Rig | None,
    *,
    revs: int,
    seeds,
    parallel: bool,
    trace: bool,
    progress: Progress | None = None,
) -> list[RigRun]:
    """The powered batch path of :func:`run_many` and :func:`run`."""
    rig = rig_for(motor) if rig is None else rig
    check_rig_motor(motor, rig)
    revs = check_revs(revs)
    ops = list(ops)
    if not ops:
        raise ValueError("ops: at least one operating point is needed")
    for o in ops:
        if not isinstance(o, OperatingPoint):
            raise ValueError(f"ops must be OperatingPoint objects, got {type(o).__name__}")
    I_list = list(I_refs) if not isinstance(I_refs, np.ndarray) or I_refs.ndim == 3 else [I_refs]
    if len(I_list) != len(ops):
        raise ValueError(f"{len(I_list)} reference tables for {len(ops)} operating points")
    if isinstance(seeds, int | np.integer) and not isinstance(seeds, bool):
        seed_list = [check_seed(seeds) + k for k in range(len(ops))]
    else:
        seed_list = [check_seed(s) for s in seeds]
        if len(seed_list) != len(ops):
            raise ValueError(f"{len(seed_list)} seeds for {len(ops)} operating points")
    mapper = current_mapper()
    if mapper.distributed and len(ops) > 1 and not trace:
        # one task per operating point, each with its own seed: the same runs as one batch
        items = [
            (motor, I, op, rig, revs, seed)
            for I, op, seed in zip(I_list, ops, seed_list, strict=True)
        ]

        def on_done(finished: int, total: int) -> None:
            if progress is not None:
                progress(finished / total, f"rig run {finished}/{total} done")

        return mapper.map(_run_point, items, on_done=on_done)
    n = motor.n_enc
    tabs = tables(motor)
    base = rig_params(rig)
    refs = np.stack([reference_counts(I, rig, n) for I in I_list])
    starts = [
        powered_start(motor, ref_c, op, rig, revs, seed, base, tabs)
        for ref_c, op, seed in zip(refs, ops, seed_list, strict=True)
    ]
    batch = make_batch([s[0] for s in starts], [s[1] for s in starts], refs, tabs, trace=trace)
    logs, traces, stats = simulate(batch, parallel, progress)
    ts = rig.controller.ts
    return [
        run_from_records(
            logs[k],
            stats[k],
            revs,
            op=ops[k],
            mode="powered",
            strength=starts[k][2],
            omega_settle=starts[k][3],
            seed=seed_list[k],
            trace=trace_from_records(traces[k, : stats[k]["n_samples"]], ts) if trace else None,
        )
        for k in range(len(ops))
    ]


def _run_point(item: tuple) -> RigRun:
    """One operating point of a split :func:`run_many`: ``(motor, I_ref, op, rig, revs,
    seed)`` in, its run out (a task of a distributed mapper)."""
    motor, I_ref, op, rig, revs, seed = item
    return _run_powered(
        motor, [I_ref], [op], rig, revs=revs, seeds=[seed], parallel=False, trace=False
    )[0]


def run_many(
    motor: Motor,
    I_refs: Sequence[np.ndarray] | np.ndarray,
    ops: Sequence[OperatingPoint],
    rig: Rig | None = None,
    *,
    revs: int = 2,
    seeds: int | Sequence[int] = 0,
    parallel: bool = False,
    progress: Progress | None = None,
) -> list[RigRun]:
    """Run many operating points in one compiled call.

    Parameters
    ----------
    motor : Motor
        The true motor (back EMF and cogging tables indexed by encoder state).
    I_refs : sequence of ndarray (n_enc, 3), or ndarray (n_ops, n_enc, 3)
        Reference current tables (A), as the methods produce them.
    ops : sequence of OperatingPoint
    rig : Rig, optional
        Default :func:`~sim.rig.rig_for` the motor: :func:`cdu_rig` with an encoder of
        ``motor.n_enc`` states.
    revs : int
        Revolutions logged per operating point.
    seeds : int or sequence of int
        One seed per point, or a base seed (point k gets ``seeds + k``).
    parallel : bool
        Spread the points over the cores.
    progress : callable, optional
        ``progress(fraction, message)``, called about twice a second while the compiled
        call runs (:func:`~sim.rig.startup.simulate`).

    Under a distributed mapper (:mod:`sim.dispatch`) each point is one task; the runs
    are the same as in one batch (each point carries its own seed).

    Returns
    -------
    list of RigRun
    """
    return _run_powered(
        motor,
        I_refs,
        ops,
        rig,
        revs=revs,
        seeds=seeds,
        parallel=parallel,
        trace=False,
        progress=progress,
    )


def run(
    motor: Motor,
    I_ref: np.ndarray,
    op: OperatingPoint,
    rig: Rig | None = None,
    *,
    revs: int = 2,
    seed: int = 0,
    trace: bool = False,
    progress: Progress | None = None,
) -> RigRun:
    """Run one operating point on the rig and return its position-based logs.

    Parameters
    ----------
    motor : Motor
        The true motor.
    I_ref : ndarray (n_enc, 3)
        Reference current table (A).
    op : OperatingPoint
        Torque set-point and speed; the brake strength is derived (eq. B.1).
    rig : Rig, optional
        Default :func:`~sim.rig.rig_for` the motor.
    revs : int
        Logged revolutions.
    seed : int
        Seed of the noise sources.
    trace : bool
        Also return the 100 kHz trace of the whole run (memory grows with the run).
    progress : callable, optional
        ``progress(fraction, message)`` while the run is simulated.
    """
    return _run_powered(
        motor,
        [I_ref],
        [op],
        rig,
        revs=revs,
        seeds=[seed],
        parallel=False,
        trace=trace,
        progress=progress,
    )[0]


def run_method(
    motor: Motor,
    method: str,
    op: OperatingPoint,
    rig: Rig | None = None,
    *,
    star: bool = False,
    estimate: Motor | None = None,
    revs: int = 2,
    seed: int = 0,
    progress: Progress | None = None,
    **options,
) -> RigRun:
    """Compute a method's reference on the estimate (default: the motor) and run it.

    FDM uses ``L = 9`` (§7.4.2) unless told otherwise.
    """
    est = motor if estimate is None else estimate
    if str(method).lower().rstrip("*") == "fdm":
        options = {**RIG_FDM_OPTIONS, **options}
    I_ref = reference_current(est, method, op.tau_ref, star=star, **options)
    return run(motor, I_ref, op, rig, revs=revs, seed=seed, progress=progress)


def run_open_circuit(
    motor: Motor,
    f_hz: float | Sequence[float],
    rig: Rig | None = None,
    *,
    revs: int = 2,
    seed: int = 0,
    parallel: bool = False,
) -> list[RigRun]:
    """Turn the unpowered motor with the external drive and log it (§7.1.1, §7.4.3).

    The bridge is off (no current), the brake at zero strength; the DC motor drives the
    rotor through the belt at ``f_hz``. The logs hold the measured phase voltages (the
    back EMF, ``v``) and the measured reaction torque (the cogging, ``tau_meas``).
    One run per speed, all in one compiled call.
    """
    rig = rig_for(motor) if rig is None else rig
    check_rig_motor(motor, rig)
    revs = check_revs(revs)
    seed = check_seed(seed)
    speeds = [float(f_hz)] if np.ndim(f_hz) == 0 else [float(f) for f in f_hz]
    if not speeds:
        raise ValueError("f_hz: at least one speed is needed")
    for f in speeds:
        check_speed(f, rig)
    n = motor.n_enc
    tabs = tables(motor)
    base = rig_params(rig)
    decay = open_circuit_decay(rig)
    starts = [
        open_circuit_start(f, rig, revs, seed + k, base, tabs, decay) for k, f in enumerate(speeds)
    ]
    ref = np.full((n, 3), int(round(rig.estimates.o_star)), dtype=np.int64)
    refs = np.broadcast_to(ref, (len(speeds), n, 3))
    batch = make_batch([s[0] for s in starts], [s[1] for s in starts], refs, tabs)
    logs, _, stats = simulate(batch, parallel)
    return [
        run_from_records(
            logs[k],
            stats[k],
            revs,
            op=None,
            mode="open-circuit",
            strength=0.0,
            omega_settle=starts[k][2],
            seed=seed + k,
        )
        for k in range(len(speeds))
    ]


def run_locked(
    rig: Rig | None = None,
    *,
    n_samples: int,
    motor: Motor | None = None,
    enc: int = 0,
    duty: np.ndarray | None = None,
    i_dc: float | Sequence[float] | None = None,
    seed: int = 0,
) -> Trace:
    """Current-loop test with the rotor locked (§6.3.1, §7.2), from rest (zero current).

    Either ``duty`` (open loop: the duty command of each sample, shape (n,) or (n, 3),
    as in the plant identification of §7.2.1) or ``i_dc`` (closed loop on a constant
    reference current per phase, A). Returns the 100 kHz trace.
    """
    rig = cdu_rig() if rig is None else rig
    if not isinstance(rig, Rig):
        raise ValueError("rig must be a sim.rig.Rig")
    if isinstance(n_samples, bool) or int(n_samples) != n_samples or n_samples < 1:
        raise ValueError(f"n_samples must be a positive integer, got {n_samples!r}")
    n_samples = int(n_samples)
    seed = check_seed(seed)
    n = rig.encoder.n_enc
    if motor is None:
        motor = Motor(P=1, K=np.zeros((n, 3)))
    elif motor.n_enc != n:
        raise ValueError(f"motor has {motor.n_enc} encoder states, the rig's encoder {n}")
    if not (isinstance(enc, int | np.integer) and 0 <= enc < n):
        raise ValueError(f"enc must be an encoder state in 0..{n - 1}, got {enc!r}")
    if (duty is None) == (i_dc is None):
        raise ValueError("give exactly one of duty (open loop) and i_dc (closed loop)")
    if duty is not None:
        inj = np.asarray(duty, dtype=float)
        if inj.ndim == 1:
            inj = np.repeat(inj[:, None], 3, axis=1)
        if inj.ndim != 2 or inj.shape[1] != 3 or inj.shape[0] < 1:
            raise ValueError(f"duty must have shape (n,) or (n, 3), got {np.shape(duty)}")
        if not np.all(np.isfinite(inj)):
            raise ValueError("duty has NaN or infinite values")
        ref = np.full((n, 3), int(round(rig.estimates.o_star)), dtype=np.int64)
    else:
        check_loop_stable(rig)
        i3 = np.broadcast_to(np.asarray(i_dc, dtype=float), (3,))
        ref = reference_counts(np.tile(i3, (n, 1)), rig, n)
        inj = None
    prm, init = locked_start(rig, enc, n_samples, seed, open_loop=duty is not None)
    batch = make_batch([prm], [init], ref[None], tables(motor), inj, trace=True)
    _, traces, _ = simulate(batch)
    return trace_from_records(traces[0], rig.controller.ts)
