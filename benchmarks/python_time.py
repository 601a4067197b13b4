"""Python time around the rig kernel: one tolerance draw and one production motor (issue 15).

Times, after a warm-up that compiles (or loads) the rig kernel and fills the per-process
caches, ``--draws`` tolerance draws (:func:`sim.campaign.tolerance.run_draw` on the
study's reduced grid, each batch over the cores) and ``--motors`` production motors
(:func:`sim.campaign.motor_test.run_motor`, each batch on one core as in a worker
process), and splits each into the compiled rig kernel (``sim.rig.startup.simulate``)
and the Python around it. ``--profile`` prints the cProfile of one draw and of one motor
(by internal time). The last lines are ``draw_python_s: X`` and ``motor_python_ms: Y``:
the Python's CPU time (this thread, outside the kernel), which a busy machine inflates
less than its wall time.

``--save FILE`` stores the full outputs of two drawn chains' campaigns (every array of
:class:`~sim.campaign.result.CampaignResult` and :func:`run_draw`'s dict), of the
open-circuit tests, of a full-configuration reduced campaign with the induced-error check
and of three production motors (with the shortest-test search); ``--compare FILE`` computes
them again and checks every value bit for bit (``numpy.array_equal``), so that a change
meant to leave results alone can be checked against the tree before it.

    .venv/bin/python benchmarks/python_time.py [--draws N] [--motors M] [--profile]
    .venv/bin/python benchmarks/python_time.py --save /tmp/ref.pkl
    .venv/bin/python benchmarks/python_time.py --compare /tmp/ref.pkl
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import importlib
import io
import os
import pickle
import pstats
import sys
import time

import numpy as np


def _leaves(x, prefix: str, out: dict) -> None:
    """Flatten dicts, sequences and dataclasses into ``{path: value}``."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        for f in dataclasses.fields(x):
            _leaves(getattr(x, f.name), f"{prefix}.{f.name}", out)
    elif isinstance(x, dict):
        for k, v in x.items():
            _leaves(v, f"{prefix}[{k!r}]", out)
    elif isinstance(x, list | tuple) and not all(isinstance(v, int | float | str) for v in x):
        for k, v in enumerate(x):
            _leaves(v, f"{prefix}[{k}]", out)
    else:
        out[prefix] = x


def outputs() -> dict:
    """Every output the identity check compares, flattened."""
    from ripplelab.sim.campaign import (
        DEFAULT_SEARCH,
        CampaignSettings,
        ProductionSettings,
        run_campaign,
        run_motor,
    )
    from ripplelab.sim.campaign.tolerance import STUDY_SEED, run_draw, study_settings
    from ripplelab.sim.motor import cdu_motor
    from ripplelab.sim.rig import cdu_rig, open_circuit_tests
    from ripplelab.sim.rig.tolerance import PartTolerances, with_chain

    out: dict = {}
    chains = PartTolerances().draw_many(2, seed=STUDY_SEED + 7)
    for j, cs in enumerate(chains):
        _leaves(run_draw(cs), f"draw{j}", out)
        res = run_campaign(rig=with_chain(cdu_rig(), cs), settings=study_settings())
        d = res.to_dict()
        d.pop("timings")
        d.pop("wall_s")
        _leaves(d, f"campaign{j}", out)
        _leaves(res.arrays(), f"campaign{j}.arrays", out)
        _leaves(res.replay, f"campaign{j}.replay", out)
        _leaves(res.h1, f"campaign{j}.h1", out)
        _leaves(res.decoupled, f"campaign{j}.decoupled", out)
        _leaves(
            open_circuit_tests(cdu_motor(), with_chain(cdu_rig(), cs), revs=2, seed=3 + j),
            f"open_circuit{j}",
            out,
        )
    s = CampaignSettings(speeds_hz=(0.5, 1.0), torques=(1.0, 5.0), revs=1, induced=True)
    res = run_campaign(settings=s)
    d = res.to_dict()
    d.pop("timings")
    d.pop("wall_s")
    _leaves(d, "full", out)
    _leaves(res.arrays(), "full.arrays", out)
    ps = ProductionSettings(parallel=False)
    for k in range(3):
        _leaves(run_motor(k, ps, search=DEFAULT_SEARCH[:3] if k == 0 else ()), f"motor{k}", out)
    return out


def compare(ref: dict, new: dict) -> list[str]:
    """The paths whose values differ (or are missing), with the largest difference."""
    bad = []
    for key in sorted(set(ref) | set(new)):
        if key not in ref or key not in new:
            bad.append(f"{key}: only in {'new' if key in new else 'reference'}")
            continue
        a, b = ref[key], new[key]
        try:
            same = np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)
        except TypeError:
            same = np.array_equal(np.asarray(a), np.asarray(b))
        if not same:
            try:
                diff = float(np.max(np.abs(np.asarray(a, float) - np.asarray(b, float))))
                bad.append(f"{key}: largest difference {diff:.3g}")
            except (TypeError, ValueError):
                bad.append(f"{key}: {a!r} != {b!r}")
    return bad


def _split(fn, n: int, rig_run) -> tuple[float, float, float]:
    """``n`` calls of ``fn(i)``: their wall time, the wall time inside the compiled kernel
    and this thread's CPU time outside it (the Python around the kernel, which a busy
    machine slows less than the wall time)."""
    simulate = rig_run.simulate
    kernel = [0.0, 0.0]

    def timed(*args, **kwargs):
        t0, c0 = time.perf_counter(), time.thread_time()
        res = simulate(*args, **kwargs)
        kernel[0] += time.perf_counter() - t0
        kernel[1] += time.thread_time() - c0
        return res

    rig_run.simulate = timed
    try:
        t0, c0 = time.perf_counter(), time.thread_time()
        for i in range(n):
            fn(i)
        wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
    finally:
        rig_run.simulate = simulate
    return wall, kernel[0], cpu - kernel[1]


def _profile(fn, label: str) -> None:
    pr = cProfile.Profile()
    pr.enable()
    fn()
    pr.disable()
    buf = io.StringIO()
    pstats.Stats(pr, stream=buf).sort_stats("tottime").print_stats(25)
    print(f"cProfile of {label} (internal time):")
    print(buf.getvalue())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=3, help="tolerance draws timed (3)")
    ap.add_argument("--motors", type=int, default=20, help="production motors timed (20)")
    ap.add_argument("--profile", action="store_true", help="print the cProfiles")
    ap.add_argument("--save", metavar="FILE", help="store the identity check's outputs")
    ap.add_argument("--compare", metavar="FILE", help="check the outputs against FILE")
    args = ap.parse_args()

    if args.save or args.compare:
        t0 = time.perf_counter()
        new = outputs()
        print(f"{len(new)} outputs computed in {time.perf_counter() - t0:.1f} s")
        if args.save:
            with open(args.save, "wb") as f:
                pickle.dump(new, f)
            print(f"saved to {args.save}")
        if args.compare:
            with open(args.compare, "rb") as f:
                ref = pickle.load(f)
            bad = compare(ref, new)
            for line in bad[:40]:
                print("  DIFFERS", line)
            print(f"identical: {len(ref) - len(bad)} of {len(ref)} outputs; differing: {len(bad)}")
            sys.exit(1 if bad else 0)
        return

    from ripplelab.sim.campaign import ProductionSettings, run_motor
    from ripplelab.sim.campaign.tolerance import STUDY_SEED, run_draw
    from ripplelab.sim.rig.tolerance import PartTolerances

    rig_run = importlib.import_module("ripplelab.sim.rig.run")
    chains = PartTolerances().draw_many(args.draws + 2, seed=STUDY_SEED)
    ps = ProductionSettings(parallel=False)  # a worker process's motor: one core per batch
    t0 = time.perf_counter()
    run_draw(chains[0])
    run_motor(0, ps)
    t_warm = time.perf_counter() - t0

    wall_d, ker_d, cpu_d = _split(lambda i: run_draw(chains[1 + i]), args.draws, rig_run)
    wall_m, ker_m, cpu_m = _split(lambda i: run_motor(1 + i, ps), args.motors, rig_run)
    nd, nm = args.draws, args.motors
    if args.profile:
        _profile(lambda: run_draw(chains[-1]), "one tolerance draw")
        _profile(lambda: run_motor(nm + 1, ps), "one production motor")
    load = os.getloadavg()[0]
    print(f"python-time benchmark: {os.cpu_count()} cores, load average {load:.1f} at the end")
    print(f"  warm-up (kernel compile or load, caches)  {t_warm:8.2f} s")
    print(f"  tolerance draw (mean of {nd}, each batch over the cores)")
    print(
        f"    wall {wall_d / nd:7.3f} s, kernel {ker_d / nd:7.3f} s, "
        f"Python {(wall_d - ker_d) / nd:7.3f} s"
    )
    print(f"    Python CPU time (this thread, outside the kernel) {cpu_d / nd:7.3f} s")
    print(f"  production motor (mean of {nm}, one core as in a worker process)")
    print(
        f"    wall {1e3 * wall_m / nm:7.1f} ms, kernel {1e3 * ker_m / nm:7.1f} ms, "
        f"Python {1e3 * (wall_m - ker_m) / nm:7.1f} ms"
    )
    print(f"    Python CPU time (outside the kernel) {1e3 * cpu_m / nm:7.1f} ms")
    print(f"draw_python_s: {cpu_d / nd:.3f}")
    print(f"motor_python_ms: {1e3 * cpu_m / nm:.1f}")


if __name__ == "__main__":
    main()
