"""Wall time of the whole chapter 7 campaign on the simulated rig (issue 4).

12 configurations (SIN, FDM, TDM, PLM, FDM*, TDM*, uncalibrated and PTD-calibrated) × 30
set-points (0.5–1.0 Hz × 1–5 Nm), 2 logged revolutions each at 100 kHz, with the
open-circuit test, the harmonic injection and the decoupling in between, after a warm-up
that compiles (or loads) the rig kernel. Prints the figures; the last line is
``campaign_s: X`` (best wall time of ``--repeat``, all cores).

    .venv/bin/python benchmarks/campaign.py [--revs N] [--repeat R]
"""

from __future__ import annotations

import argparse
import os
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--revs", type=int, default=2, help="revolutions per set-point")
    ap.add_argument("--repeat", type=int, default=2, help="timed repetitions (best is kept)")
    args = ap.parse_args()

    from ripplelab.sim.campaign import CampaignSettings, run_campaign
    from ripplelab.sim.methods import reference_current
    from ripplelab.sim.motor import cdu_motor
    from ripplelab.sim.rig import OperatingPoint, cdu_rig, run_many

    motor, rig = cdu_motor(), cdu_rig()
    t0 = time.perf_counter()
    op = OperatingPoint(tau_ref=1.0, f_hz=1.0)
    I = [reference_current(motor, "tdm", 1.0)] * 2
    run_many(motor, I, [op, op], rig, revs=1, parallel=True)  # compile or load the kernel
    t_warm = time.perf_counter() - t0

    core = CampaignSettings(revs=args.revs, induced=False)
    full = CampaignSettings(revs=args.revs, induced=True)
    best, best_full, res = float("inf"), float("inf"), None
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        res = run_campaign(motor, rig, core)
        best = min(best, time.perf_counter() - t0)
        t0 = time.perf_counter()
        run_campaign(motor, rig, full)
        best_full = min(best_full, time.perf_counter() - t0)
    n_runs = 2 * len(res.configurations) * res.ripple_pct[0, 0].size
    print(
        f"campaign benchmark: {n_runs} runs ({len(res.configurations)} configurations x 2 "
        f"stages x {res.ripple_pct[0, 0].size} set-points), {args.revs} rev each, "
        f"{os.cpu_count()} cores"
    )
    print(f"  warm-up (compile or cache load)  {t_warm:8.2f} s")
    for k, v in res.timings.items():
        print(f"  {k:32s} {v:8.2f} s")
    print(f"  with Table 7.1 check             {best_full:8.2f} s")
    for row in res.table():
        print(
            f"  {row['configuration']:5s} uncal {row['uncalibrated_mean_pct']:5.2f} %  "
            f"cal {row['calibrated_mean_pct']:5.2f} %"
        )
    print(f"campaign_s: {best:.2f}")


if __name__ == "__main__":
    main()
