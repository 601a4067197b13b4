"""Speed of the PRCW methods at 4096 encoder states and of the Table 4.2 study.

One core (BLAS threads pinned to 1). Prints a table of median times; targets from the
issue: each method <= 5 ms, the whole Table 4.2 study <= 50 ms.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import statistics  # noqa: E402
import time  # noqa: E402

from ripplelab.sim.methods import reference_current  # noqa: E402
from ripplelab.sim.motor import cdu_motor  # noqa: E402
from ripplelab.sim.studies import run_study  # noqa: E402


def median_ms(fn, repeat: int = 30) -> float:
    fn()  # warm up
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def main() -> None:
    motor = cdu_motor()  # 4096 states, with cogging compensated
    print(f"{'case':<28}{'median ms':>10}")
    worst = 0.0
    for name in ("sin", "mcm", "fdm", "tdm", "plm"):
        for star in (False, True):
            opts = {"L": 9} if name == "fdm" else {}
            ms = median_ms(
                lambda n=name, s=star, o=opts: reference_current(motor, n, 3.0, star=s, **o)
            )
            worst = max(worst, ms)
            print(f"{name.upper() + ('*' if star else ''):<28}{ms:>10.3f}")
    t42 = median_ms(lambda: run_study("table-4.2"), repeat=10)
    print(f"{'table-4.2 study':<28}{t42:>10.3f}")
    print(f"method_worst_ms: {worst:.3f}")
    print(f"table_4_2_ms: {t42:.3f}")


if __name__ == "__main__":
    main()
