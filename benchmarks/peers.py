"""Wall time of ``ripplelab peers --json`` on the default rig (issue 24: ≤ 60 s on two cores).

The whole comparison as a user runs it, in a fresh process (so it includes loading the
compiled rig kernel from its cache): PTD's calibration (open-circuit test, uncalibrated
TDM series, injection), ODrive's, moteus's and auto-anticog's calibrations in drive mode,
and seven compensations at 36 set-points. Prints each step's wall time from the JSON
(``calibration.wall_s``) and, last, ``peers_json_s: X`` (best of ``--repeat``).

    .venv/bin/python benchmarks/peers.py [--repeat R]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2, help="timed repetitions (best is kept)")
    args = ap.parse_args()
    cmd = [sys.executable, "-m", "ripplelab.cli", "peers", "--json"]
    subprocess.run(
        [*cmd[:-1], "--speeds-hz", "1", "--torques", "1", "--revs", "1"],
        check=True,
        capture_output=True,
    )  # compile the kernel if its cache is stale
    best, doc = float("inf"), None
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        out = subprocess.run(cmd, check=True, capture_output=True, text=True)
        best = min(best, time.perf_counter() - t0)
        doc = json.loads(out.stdout)
    print(
        f"ripplelab peers --json, default rig, {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.1f}"
    )
    for name, p in doc["procedures"].items():
        c = p["calibration"]
        if c is not None:
            print(
                f"  {name:20s} calibration {c['wall_s']:6.2f} s wall, {c['sim_s']:7.1f} s simulated"
            )
    n = sum(len(p["results"]) for p in doc["procedures"].values())
    print(f"  {n} comparison runs; the whole comparison {doc['wall_s']:.2f} s in-process")
    print(f"peers_json_s: {best:.2f}")


if __name__ == "__main__":
    main()
