"""Wall time of the large sweeps on this machine's cores and on a Dask cluster (issue 15).

In one run, after a warm-up that compiles (or loads) the rig kernel in every process:

- the chapter 7 campaign (default settings, no Table 7.1 check): in this process on all
  cores (``run_many`` batches, ``parallel=True``), then split into one Dask task per rig
  run on a ``LocalCluster`` of ``--dask-workers`` one-thread workers;
- the tolerance study of ``--draws`` rigs (default 200, §7.4.1): on a pool of local
  processes, one draw per task (``ProcessMapper``, as ``ripplelab campaign --tolerance``
  runs it), then one Dask task per draw on the same cluster; with ``--baseline`` also in
  one process with the points of each draw spread over the cores;
- the rig kernel's compiled versions in each Dask worker (numba keeps one per process);
- the production study (:func:`sim.campaign.production.production_study`) over one
  process per core: its wall time on ``--motors`` motors is the last line,
  ``production_s: X``.

Every split result is checked equal to the in-process one (bit for bit) before its time
is printed.

    .venv/bin/python benchmarks/scale.py [--draws N] [--dask-workers W] [--baseline]
        [--campaign-only]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

# benchmarks/server.py would shadow the server package that this benchmark imports
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]


_PIDS: list[int] = []
"""Processes whose CPU time counts besides this one's (the Dask workers)."""


def _cpu() -> float:
    """CPU time (user + system, s) of this process, its ended children and the workers."""
    import psutil

    own = os.times()
    total = own.user + own.system + own.children_user + own.children_system
    for pid in _PIDS:
        try:
            t = psutil.Process(pid).cpu_times()
            total += t.user + t.system
        except psutil.Error:
            pass
    return total


CPU: dict[str, float] = {}


def _timed(fn, name: str | None = None):
    c0, t0 = _cpu(), time.perf_counter()
    out = fn()
    wall = time.perf_counter() - t0
    if name:
        CPU[name] = _cpu() - c0
    return out, wall


def _same_tolerance(a, b) -> None:
    for k in ("epsilon", "uncalibrated_pct", "calibrated_pct", "beta_common_A"):
        if not np.array_equal(getattr(a, k), getattr(b, k)):
            raise SystemExit(f"tolerance study: {k} differs between the runs")


def _same_campaign(a, b) -> None:
    for k, v in a.arrays().items():
        if not np.array_equal(v, b.arrays()[k], equal_nan=True):
            raise SystemExit(f"campaign: {k} differs between the runs")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=200, help="rigs of the tolerance study")
    ap.add_argument("--dask-workers", type=int, default=2, help="Dask workers (one thread)")
    ap.add_argument("--motors", type=int, default=1000, help="motors of the production study")
    ap.add_argument("--baseline", action="store_true", help="also time the study in one process")
    ap.add_argument(
        "--campaign-only",
        action="store_true",
        help="time the campaign only (no tolerance, production)",
    )
    args = ap.parse_args()

    from distributed import Client

    from ripplelab.server.jobs.dask import DaskMapper, local_cluster, worker_state
    from ripplelab.sim.campaign import CampaignSettings, run_campaign
    from ripplelab.sim.campaign.tolerance import STUDY_SEED, tolerance_study
    from ripplelab.sim.dispatch import ProcessMapper, use_mapper
    from ripplelab.sim.methods import reference_current
    from ripplelab.sim.motor import cdu_motor
    from ripplelab.sim.rig import OperatingPoint, cdu_rig, run_many

    cores = os.cpu_count() or 1
    motor, rig = cdu_motor(), cdu_rig()
    op = OperatingPoint(tau_ref=1.0, f_hz=1.0)
    I = [reference_current(motor, "tdm", 1.0)] * 2

    def warm() -> int:
        run_many(motor, I, [op, op], rig, revs=1, parallel=True)
        run_many(motor, I, [op, op], rig, revs=1, parallel=False)
        return os.getpid()

    _, t_warm = _timed(warm)
    print(f"scale benchmark: {cores} cores, {args.dask_workers} Dask workers, {args.draws} draws")
    print(f"  warm-up here (compile or cache load)      {t_warm:8.2f} s")

    settings = CampaignSettings(induced=False)
    camp, t_camp = _timed(lambda: run_campaign(motor, rig, settings), "campaign")
    n_runs = 2 * len(camp.configurations) * camp.ripple_pct[0, 0].size
    print(
        f"  campaign, this process, all cores ({n_runs} runs)  {t_camp:8.2f} s"
        f"  cpu {CPU['campaign']:7.1f} s"
    )

    (cluster, t_cluster) = _timed(lambda: local_cluster(args.dask_workers))
    try:
        with Client(cluster) as client:
            _, t_wwarm = _timed(lambda: client.run(warm))
            _PIDS.extend(client.run(os.getpid).values())
            print(f"  Dask cluster start + worker warm-up       {t_cluster + t_wwarm:8.2f} s")
            with use_mapper(DaskMapper()):
                dcamp, t_dcamp = _timed(lambda: run_campaign(motor, rig, settings), "dcamp")
            _same_campaign(camp, dcamp)
            print(
                f"  campaign, Dask, one task per run          {t_dcamp:8.2f} s"
                f"  cpu {CPU['dcamp']:7.1f} s  (equal)"
            )

            if args.campaign_only:
                print(f"campaign_s: {t_camp:.2f}")
                print(f"campaign_dask_s: {t_dcamp:.2f}")
                return
            study = lambda: tolerance_study(args.draws, seed=STUDY_SEED)  # noqa: E731
            with use_mapper(ProcessMapper(cores)):
                tol, t_tol = _timed(study, "tol")
            print(
                f"  tolerance, {cores} local processes           {t_tol:8.2f} s"
                f"  cpu {CPU['tol']:7.1f} s  ({CPU['tol'] / args.draws:.2f} s cpu per draw)"
            )
            with use_mapper(DaskMapper()):
                dtol, t_dtol = _timed(study, "dtol")
            _same_tolerance(tol, dtol)
            print(
                f"  tolerance, Dask, one task per draw        {t_dtol:8.2f} s"
                f"  cpu {CPU['dtol']:7.1f} s  (equal)"
            )
            if args.baseline:
                btol, t_btol = _timed(study, "btol")
                _same_tolerance(tol, btol)
                print(
                    f"  tolerance, this process, all cores        {t_btol:8.2f} s"
                    f"  cpu {CPU['btol']:7.1f} s  (equal)"
                )
            for addr, st in client.run(worker_state).items():
                print(
                    f"  worker {addr}: pid {st['pid']}, kernel compiled "
                    f"{st['compiled']['simulate_batch']}x, MALLOC_TRIM_THRESHOLD_="
                    f"{st['env']['MALLOC_TRIM_THRESHOLD_']}"
                )
    finally:
        cluster.close()
    print(f"campaign_s: {t_camp:.2f}")
    print(f"campaign_dask_s: {t_dcamp:.2f}")
    print(f"tolerance_s: {t_tol:.2f}")
    print(f"tolerance_dask_s: {t_dtol:.2f}")
    # what the cores would take free of other work: the study's CPU time over the cores
    print(f"tolerance_cpu_per_core_s: {CPU['tol'] / cores:.2f}")

    # the production line of docs/production.md over one process per core (its own
    # benchmark, benchmarks/production.py, profiles it)
    from ripplelab.sim.campaign import ProductionSettings, production_study

    _, t_prod = _timed(
        lambda: production_study(args.motors, ProductionSettings(seed=1), workers=cores)
    )
    print(f"production_s: {t_prod:.2f}")


if __name__ == "__main__":
    main()
