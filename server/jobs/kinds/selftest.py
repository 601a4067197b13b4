"""``selftest``: exercises the job machinery (seeded noise, optional delay, failure, crash).

For tests and benchmarks of the pool, not science. When the environment variable
``RIPPLELAB_SELFTEST_RUNS`` names a file, every run appends ``<seed> <pid> <parent pid>``
to it as it starts, so a test counts how often, and under which server, each job ran.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np
from pydantic import Field

from ..base import JobKind, JobOutput, Params, Progress


class SelftestParams(Params):
    n: int = Field(1000, ge=1, le=1_000_000, description="Samples of seeded noise.")
    duration_s: float = Field(0.0, ge=0.0, le=600.0, description="Time to spend, s.")
    steps: int = Field(10, ge=1, le=10_000, description="Progress reports.")
    fail: bool = Field(False, description="Raise an error at the end.")
    crash: bool = Field(False, description="Kill the worker process (pool recovery test).")


def run_selftest(params: dict[str, Any], progress: Progress) -> JobOutput:
    """Seeded normal noise after ``duration_s`` of reported progress (cancellable)."""
    runs = os.environ.get("RIPPLELAB_SELFTEST_RUNS")
    if runs:  # one short O_APPEND write per run: concurrent runs do not interleave
        fd = os.open(runs, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, f"{params['seed']} {os.getpid()} {os.getppid()}\n".encode())
        finally:
            os.close(fd)
    rng = np.random.default_rng(params["seed"])
    steps, duration = params["steps"], params["duration_s"]
    t0 = time.monotonic()
    for k in range(steps):
        progress(k / steps, f"step {k + 1} of {steps}")
        end = t0 + duration * (k + 1) / steps
        while (left := end - time.monotonic()) > 0:
            time.sleep(min(left, 0.05))
            progress(k / steps, f"step {k + 1} of {steps}")  # checks for a cancel
    if params["crash"]:
        os._exit(70)
    if params["fail"]:
        raise RuntimeError("selftest: failure requested")
    x = rng.normal(size=params["n"])
    progress(1.0, "done")
    return JobOutput(
        metrics={"mean": float(x.mean()), "std": float(x.std()), "sum": float(x.sum())},
        arrays={"noise": x},
        summary={"n": params["n"], "seed": params["seed"]},
    )


def disk_bytes(params: dict[str, Any], inputs: dict[str, int]) -> int:
    """The noise as float64 and a small summary. Measured: 8154 bytes at n = 1000,
    8.00 MB at 10^6."""
    return 8 * params["n"] + 4096


KIND = JobKind(
    name="selftest",
    title="Job machinery self-test",
    params=SelftestParams,
    run=run_selftest,
    description="Seeded noise after an optional delay; can fail or crash on request. "
    "For tests and benchmarks of the pool, not science.",
    disk_bytes=disk_bytes,
)
