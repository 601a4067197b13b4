"""Wall time of the production-line study (§8.2.2) for 1000 motors (issue 15).

Each motor: the draw of its spread, the open-circuit test (2 speeds × 1 revolution), the
harmonic injection (2 tables × 1 revolution) and the uncalibrated measurement (3 set-points
× 1 revolution) in one batch, the PTD run (S set-points × R revolutions) and its
decoupling, the calibrated measurement (3 set-points × 1 revolution); every powered batch
through ``sim.rig.run_many``, at 1 Hz and 100 kHz. After a warm-up that compiles (or
loads) the rig kernel, a profile of ``--profile`` motors in this process (each batch
over the cores) shows where the time goes: the compiled rig kernel against the Python
around it. Then the whole line over ``--workers`` processes (default: one per core),
whose wall time is the last line, ``production_s: X``.

    .venv/bin/python benchmarks/production.py [--motors N] [--workers W] [--profile P]
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--motors", type=int, default=1000, help="motors off the line (1000)")
    ap.add_argument("--revs", type=int, default=1, help="R: revolutions per PTD set-point")
    ap.add_argument("--setpoints", type=int, default=3, help="S: PTD set-points")
    ap.add_argument("--workers", type=int, default=os.cpu_count(), help="processes (cores)")
    ap.add_argument("--profile", type=int, default=40, help="motors profiled in-process (40)")
    args = ap.parse_args()

    import importlib

    from ripplelab.sim.campaign import ProductionSettings, production_study, run_motor

    # the module (ripplelab.sim.rig.run, the attribute, is a function)
    rig_run = importlib.import_module("ripplelab.sim.rig.run")
    kernel = {"s": 0.0, "samples": 0, "calls": 0}
    simulate = rig_run.simulate

    def timed(batch, *args, **kwargs):
        t0 = time.perf_counter()
        out = simulate(batch, *args, **kwargs)
        kernel["s"] += time.perf_counter() - t0
        kernel["samples"] += int(out[2]["n_samples"].sum())
        kernel["calls"] += 1
        return out

    settings = ProductionSettings(revs=args.revs, setpoints=args.setpoints)
    t0 = time.perf_counter()
    run_motor(0, settings)  # compile or load the rig kernel
    t_warm = time.perf_counter() - t0

    rig_run.simulate = timed
    last = [0.0]

    def progress(f: float, msg: str) -> None:
        now = time.perf_counter()
        if now - last[0] > 10 or f >= 1:
            last[0] = now
            print(f"  {100 * f:5.1f} %  {msg}", file=sys.stderr, flush=True)

    c0, t0 = time.process_time(), time.perf_counter()
    prof = production_study(args.profile, settings)
    wall_p, cpu_p = time.perf_counter() - t0, time.process_time() - c0
    rig_run.simulate = simulate
    n_p = prof.n
    rest = wall_p - kernel["s"]

    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    st = production_study(args.motors, settings, workers=args.workers, progress=progress)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu_w = (r1.ru_utime + r1.ru_stime) - (r0.ru_utime + r0.ru_stime)
    n = st.n
    load = os.getloadavg()[0]
    print(
        f"production benchmark: {n} motors, PTD test {args.revs} rev x {args.setpoints} "
        f"set-points, {os.cpu_count()} cores, load average {load:.1f} at the end"
    )
    print(f"  warm-up (compile or cache load)        {t_warm:8.2f} s")
    print(f"  profile: {n_p} motors in this process, each batch over the cores")
    print(
        f"    wall time                            {wall_p:8.2f} s  "
        f"({1e3 * wall_p / n_p:.1f} ms/motor)"
    )
    print(
        f"    CPU time (all threads)               {cpu_p:8.2f} s  "
        f"({1e3 * cpu_p / n_p:.1f} ms/motor)"
    )
    print(
        f"    rig kernel (compiled)                {kernel['s']:8.2f} s  "
        f"({100 * kernel['s'] / wall_p:.0f} % of the wall time; {kernel['calls'] / n_p:.0f} "
        f"batches and {kernel['samples'] / n_p / 1e3:.0f} k samples a motor, "
        f"{1e6 * kernel['s'] / max(kernel['samples'], 1):.3f} us/sample wall)"
    )
    print(
        f"    Python around it (tables, PTD, logs) {rest:8.2f} s  ({1e3 * rest / n_p:.1f} ms/motor)"
    )
    print(f"  the line: {n} motors over {args.workers} worker processes")
    print(
        f"    wall time                            {wall:8.2f} s  ({1e3 * wall / n:.1f} ms/motor)"
    )
    print(
        f"    CPU time of the workers              {cpu_w:8.2f} s  ({1e3 * cpu_w / n:.1f} ms/motor)"
    )
    s = st.summary()
    for key in ("before", "after"):
        d = s[key]
        print(
            f"  {key:6s} p10 {d['p10']:.3f}  p50 {d['p50']:.3f}  p90 {d['p90']:.3f}  "
            f"worst {d['worst']:.3f} % of T_max; under 1 % {100 * d['share_under_1_pct']:.1f} %,"
            f" under 0.5 % {100 * d['share_under_0.5_pct']:.1f} %"
        )
    print(f"  calibration lowered {100 * s['improved_share']:.1f} % of the motors")
    print(f"production_s: {wall:.2f}")


if __name__ == "__main__":
    main()
