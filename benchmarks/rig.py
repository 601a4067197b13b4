"""Speed of the simulated rig: control samples per second on one core (issue 3).

Runs a campaign-like batch — TDM reference tables at 1–5 Nm and 0.5–1.0 Hz on the
default cdu rig — through ``sim.rig.run_many`` after a warm-up call that compiles (or
loads from cache) the kernel, and prints the figures. The last line is
``us_per_sample: X``: the CPU time of the calling thread per control sample, Python
set-up of the batch included, best of ``--repeat`` (one core). For scale: the Python
peer simulators take about 57 µs (gym-electric-motor) to 220 µs (motulator) per control
sample for a comparable drive.

``--compare REF`` also times the ``sim`` folder of the git revision ``REF`` (a commit,
e.g. ``b87ea87``) on the same batch in the same run: the folder of ``REF`` and this work
tree's are each copied to a temporary ``ripplelab/sim`` and timed in fresh subprocesses,
alternately for ``--rounds`` rounds, each keeping its best; the figures of both and their
ratio (this tree over ``REF``) are printed. (``sim`` imports only itself, relatively, so a
revision from before ``sim`` became ``ripplelab.sim`` is timed the same way.)

    .venv/bin/python benchmarks/rig.py [--revs N] [--repeat R]
    .venv/bin/python benchmarks/rig.py --compare b87ea87 [--rounds K]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def measure(revs: int, repeat: int) -> dict:
    """Time the batch with the ``ripplelab.sim`` package found first; return the figures."""
    from ripplelab import sim
    from ripplelab.sim.methods import reference_current
    from ripplelab.sim.motor import cdu_motor
    from ripplelab.sim.rig import OperatingPoint, cdu_rig, run_many

    motor, rig = cdu_motor(), cdu_rig()
    ops = [OperatingPoint(tau_ref=t, f_hz=f) for t in (1.0, 2.0, 3.0, 5.0) for f in (0.5, 1.0)]
    I_refs = [reference_current(motor, "tdm", o.tau_ref) for o in ops]

    t0 = time.perf_counter()
    run_many(motor, I_refs[:1], ops[:1], rig, revs=1)  # compile or load the cached kernel
    t_warm = time.perf_counter() - t0

    best = best_cpu = np.inf
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.thread_time()
        runs = run_many(motor, I_refs, ops, rig, revs=revs, seeds=1)
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.thread_time() - c0)  # this thread's CPU time
    n = sum(r.n_samples for r in runs)
    log_fields = ("t", "omega", "tau_meas", "tau_true", "i_ref", "i_fb", "i_true", "duty", "v")
    log_mb = sum(getattr(r, f).nbytes for r in runs for f in log_fields) / 1e6

    t_par = float("nan")
    if (os.cpu_count() or 1) > 1:
        run_many(motor, I_refs[:2], ops[:2], rig, revs=1, parallel=True)  # compile
        t0 = time.perf_counter()
        run_many(motor, I_refs, ops, rig, revs=revs, seeds=1, parallel=True)
        t_par = time.perf_counter() - t0
    return {
        "sim": str(Path(sim.__file__).parent),
        "n_ops": len(ops),
        "revs": revs,
        "repeat": repeat,
        "t_warm": t_warm,
        "n": n,
        "ts": rig.controller.ts,
        "best": best,
        "best_cpu": best_cpu,
        "t_par": t_par,
        "log_mb": log_mb,
        "us_per_sample": best_cpu / n * 1e6,
    }


def report(m: dict) -> None:
    n, us, cpu, best, ts = m["n"], m["us_per_sample"], m["best_cpu"], m["best"], m["ts"]
    print(f"rig benchmark: {m['n_ops']} operating points x {m['revs']} rev, cdu rig, TDM")
    print(f"  warm-up (compile or cache load)  {m['t_warm']:8.2f} s")
    print(f"  control samples                  {n:8d} ({n * ts:.2f} s at 100 kHz)")
    print(f"  CPU time, one core (best of {m['repeat']})   {cpu:8.3f} s")
    print(
        f"  wall time, one core              {best:8.3f} s ({best / n * 1e6:.4f} us/sample;"
        " above the CPU time when other processes share the cores)"
    )
    print(f"  control samples per second       {n / cpu:10.3e}")
    print(f"  real-time factor                 {n * ts / cpu:8.0f} x")
    if np.isfinite(m["t_par"]):
        print(
            f"  wall time, {os.cpu_count()} cores (parallel)   {m['t_par']:8.3f} s "
            f"({m['t_par'] / n * 1e6:.4f} us/sample)"
        )
    print(f"  position-based logs              {m['log_mb']:8.1f} MB")
    print(f"  vs gym-electric-motor (57 us)    {57.0 / us:8.0f} x faster")
    print(f"  vs motulator (220 us)            {220.0 / us:8.0f} x faster")


def _export(ref: str | None, dest: Path) -> None:
    """Write the ``sim`` folder of git revision ``ref`` (this work tree's for None) as
    ``dest/ripplelab/sim``, beside an empty ``ripplelab/__init__.py``."""
    pkg = dest / "ripplelab"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    if ref is None:
        shutil.copytree(ROOT / "sim", pkg / "sim", ignore=shutil.ignore_patterns("__pycache__"))
        return
    arch = subprocess.run(
        ["git", "-C", str(ROOT), "archive", "--format=tar", ref, "sim"],
        check=True,
        capture_output=True,
    ).stdout
    tar = dest / "sim.tar"
    tar.write_bytes(arch)
    with tarfile.open(tar) as tf:
        tf.extractall(pkg, filter="data")
    tar.unlink()


def _in_subprocess(tree: Path, revs: int, repeat: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out = subprocess.run(
        [sys.executable, str(Path(__file__).resolve()), "--measure-json"]
        + ["--revs", str(revs), "--repeat", str(repeat)],
        check=True,
        capture_output=True,
        text=True,
        env=env,
        cwd=tree,
    ).stdout
    m = json.loads(out.strip().splitlines()[-1])
    want = (tree / "ripplelab" / "sim").resolve()
    if Path(m["sim"]).resolve() != want:
        raise RuntimeError(f"the subprocess imported {m['sim']}, not {want}")
    return m


def compare(ref: str, revs: int, repeat: int, rounds: int) -> None:
    with tempfile.TemporaryDirectory(prefix="rig-bench-") as tmp:
        old_tree, new_tree = Path(tmp) / "old", Path(tmp) / "new"
        _export(ref, old_tree)
        _export(None, new_tree)
        old, new = [], []
        for k in range(rounds):  # alternate, so that both see the same load on the machine
            old.append(_in_subprocess(old_tree, revs, repeat))
            new.append(_in_subprocess(new_tree, revs, repeat))
            print(
                f"  round {k + 1}: {ref} {old[-1]['us_per_sample']:.4f} us/sample, "
                f"this tree {new[-1]['us_per_sample']:.4f} us/sample",
                flush=True,
            )
    b_old = min(old, key=lambda m: m["us_per_sample"])
    b_new = min(new, key=lambda m: m["us_per_sample"])
    if b_old["n"] != b_new["n"]:
        print(f"  note: the trees simulated {b_old['n']} and {b_new['n']} samples")
    print(f"--- {ref}")
    report(b_old)
    print("--- this tree")
    report(b_new)
    ratio = b_new["us_per_sample"] / b_old["us_per_sample"]
    print(f"us_per_sample[{ref}]: {b_old['us_per_sample']:.4f}")
    print(f"us_per_sample[this tree]: {b_new['us_per_sample']:.4f}")
    print(f"ratio (this tree / {ref}, best of {rounds} rounds): {ratio:.4f}")
    print(f"us_per_sample: {b_new['us_per_sample']:.4f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--revs", type=int, default=2, help="revolutions per operating point")
    ap.add_argument("--repeat", type=int, default=3, help="timed repetitions (best is kept)")
    ap.add_argument("--compare", metavar="REF", help="also time the sim package of git REF")
    ap.add_argument("--rounds", type=int, default=5, help="alternating rounds with --compare")
    ap.add_argument("--measure-json", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.measure_json:
        print(json.dumps(measure(args.revs, args.repeat)))
    elif args.compare:
        compare(args.compare, args.revs, args.repeat, args.rounds)
    else:
        m = measure(args.revs, args.repeat)
        report(m)
        print(f"us_per_sample: {m['us_per_sample']:.4f}")


if __name__ == "__main__":
    main()
