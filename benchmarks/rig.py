"""Speed of the simulated rig: control samples per second on one core (issue 3).

Runs a campaign-like batch — TDM reference tables at 1–5 Nm and 0.5–1.0 Hz on the
default cdu rig — through ``sim.rig.run_many`` after a warm-up call that compiles (or
loads from cache) the kernel, and prints the figures. The last line is
``us_per_sample: X``: the CPU time of the calling thread per control sample, Python
set-up of the batch included, best of ``--repeat`` (one core). For scale: the Python
peer simulators take about 57 µs (gym-electric-motor) to 220 µs (motulator) per control
sample for a comparable drive.

    .venv/bin/python benchmarks/rig.py [--revs N] [--repeat R]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--revs", type=int, default=2, help="revolutions per operating point")
    ap.add_argument("--repeat", type=int, default=3, help="timed repetitions (best is kept)")
    args = ap.parse_args()

    from sim.methods import reference_current
    from sim.motor import cdu_motor
    from sim.rig import OperatingPoint, cdu_rig, kernel, run_many

    motor, rig = cdu_motor(), cdu_rig()
    ops = [OperatingPoint(tau_ref=t, f_hz=f) for t in (1.0, 2.0, 3.0, 5.0) for f in (0.5, 1.0)]
    I_refs = [reference_current(motor, "tdm", o.tau_ref) for o in ops]

    t0 = time.perf_counter()
    run_many(motor, I_refs[:1], ops[:1], rig, revs=1)  # compile or load the cached kernel
    t_warm = time.perf_counter() - t0

    best = best_cpu = np.inf
    for _ in range(args.repeat):
        t0, c0 = time.perf_counter(), time.thread_time()
        runs = run_many(motor, I_refs, ops, rig, revs=args.revs, seeds=1)
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.thread_time() - c0)  # this thread's CPU time
    n = sum(r.n_samples for r in runs)
    log_mb = len(ops) * args.revs * motor.n_enc * kernel.NF * 8 / 1e6

    t_par = float("nan")
    if (os.cpu_count() or 1) > 1:
        run_many(motor, I_refs[:2], ops[:2], rig, revs=1, parallel=True)  # compile
        t0 = time.perf_counter()
        run_many(motor, I_refs, ops, rig, revs=args.revs, seeds=1, parallel=True)
        t_par = time.perf_counter() - t0

    us = best_cpu / n * 1e6
    print(f"rig benchmark: {len(ops)} operating points x {args.revs} rev, cdu rig, TDM")
    print(f"  warm-up (compile or cache load)  {t_warm:8.2f} s")
    print(f"  control samples                  {n:8d} ({n * rig.controller.ts:.2f} s at 100 kHz)")
    print(f"  CPU time, one core (best of {args.repeat})   {best_cpu:8.3f} s")
    print(
        f"  wall time, one core              {best:8.3f} s ({best / n * 1e6:.4f} us/sample;"
        " above the CPU time when other processes share the cores)"
    )
    print(f"  control samples per second       {n / best_cpu:10.3e}")
    print(f"  real-time factor                 {n * rig.controller.ts / best_cpu:8.0f} x")
    if np.isfinite(t_par):
        print(
            f"  wall time, {os.cpu_count()} cores (parallel)   {t_par:8.3f} s "
            f"({t_par / n * 1e6:.4f} us/sample)"
        )
    print(f"  position-based logs              {log_mb:8.1f} MB")
    print(f"  vs gym-electric-motor (57 us)    {57.0 / us:8.0f} x faster")
    print(f"  vs motulator (220 us)            {220.0 / us:8.0f} x faster")
    print(f"us_per_sample: {us:.4f}")


if __name__ == "__main__":
    main()
