"""A production line of motors, each calibrated by PTD from a brief test run (§8.2.2).

§8.2.2: relaxing manufacturing tolerances "would lead to variations in motor parameters
between individual motors. To overcome this problem would require a brief test run of the
motor on a torque test bench to determine the unique motor parameters", as part of the
final testing of each motor. The line on the simulated rig:

1. **A motor off the line** (:mod:`sim.campaign.production_spread`): the cdu motor with
   manufacturing spread (:class:`~sim.campaign.production_spread.ProductionSpread`), its
   drive's current chain and the bench's torque sensor gain.
2. **Its brief test run and measurement** (:mod:`sim.campaign.motor_test`,
   :func:`~sim.campaign.motor_test.run_motor`), as the
   :class:`~sim.campaign.production_settings.ProductionSettings` say: open-circuit test,
   harmonic injection, PTD test and decoupling (§7.4–7.5), pulsating torque before and
   after (eq. 2.45).
3. **The line's distribution** (:func:`production_study`, :class:`ProductionStudy`): the
   shares of motors under :data:`LIMITS_PCT`, and the shortest test that keeps
   :data:`TARGET_SHARE` of them under 1 % of T_max.

A motor's result does not depend on the number of motors, their order, or the process its
runs were computed in (``workers``): its seeds are its own (:mod:`sim.campaign.motor_test`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..dispatch import ProcessMapper, current_mapper
from ..evaluate import T_MAX_RIG
from ..rig import Rig
from .motor_test import MotorResult, run_motor
from .production_settings import ProductionSettings
from .production_spread import ProductionSpread

Progress = Callable[[float, str], None]
"""``progress(fraction, message)``: fraction of the motors done (0..1) and the latest one."""

LIMITS_PCT = (1.0, 0.5)
"""Shares of motors reported under these pulsating torques (% of T_max)."""
TARGET_SHARE = 0.95
"""The shortest test keeps this share of the motors under 1 % of T_max."""
DEFAULT_SEARCH = ((1, 2), (1, 3), (2, 2), (1, 5), (2, 3), (2, 5))
"""The (R, S) grid of the shortest-test search, by test length R × S."""


def distribution(v: np.ndarray) -> dict:
    """p10, p50, p90 and the worst of a set of pulsating torques (%), and the share of
    them under each of :data:`LIMITS_PCT`."""
    v = np.asarray(v, dtype=float)
    p = np.percentile(v, [10, 50, 90])
    out = {"p10": float(p[0]), "p50": float(p[1]), "p90": float(p[2]), "worst": float(v.max())}
    for lim in LIMITS_PCT:
        out[f"share_under_{lim:g}_pct"] = float(np.mean(v < lim))
    return out


@dataclass(frozen=True, kw_only=True, slots=True)
class ProductionStudy:
    """The line's distribution of pulsating torque before and after calibration.

    Parameters
    ----------
    settings : ProductionSettings
    spread : ProductionSpread
    before_pct, after_pct : ndarray (n,)
        Each motor's pulsating true torque, uncalibrated and PTD-calibrated (% of T_max).
    before_meas_pct, after_meas_pct : ndarray (n,)
        The same as the bench's sensor reads it (datasheet scaling, eq. 7.23).
    epsilon : ndarray (n,)
        System gain found on each motor's bench (§7.5.1).
    torque_gain : ndarray (n,)
        The bench's true measured/true gain (§7.5.1).
    alpha, beta : ndarray (n, 3)
        The PTD's current scaling (1) and offset (A) of each motor as decoupled (eq.
        5.15), referred to the bench's sensor: alpha's torque-weighted mean is epsilon
        (eq. 5.27).
    search : tuple of (R, S)
        The PTD tests of the shortest-test search.
    search_after_pct : ndarray (n, n_search)
        Each motor's pulsating true torque after each search test.
    wall_s : float
    """

    settings: ProductionSettings
    spread: ProductionSpread
    before_pct: np.ndarray
    after_pct: np.ndarray
    before_meas_pct: np.ndarray
    after_meas_pct: np.ndarray
    epsilon: np.ndarray
    torque_gain: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    search: tuple[tuple[int, int], ...]
    search_after_pct: np.ndarray
    wall_s: float

    @property
    def n(self) -> int:
        return int(self.before_pct.size)

    @property
    def improved_share(self) -> float:
        """Share of the motors whose pulsating torque calibration lowered."""
        return float(np.mean(self.after_pct < self.before_pct))

    def search_table(self) -> list[dict]:
        """One row per searched test: R, S, revolutions R × S and the share under 1 %."""
        rows = []
        for j, (R, S) in enumerate(self.search):
            v = self.search_after_pct[:, j]
            rows.append(
                {
                    "revs": int(R),
                    "setpoints": int(S),
                    "test_revs": int(R * S),
                    **distribution(v),
                    "meets_target": bool(np.mean(v < LIMITS_PCT[0]) >= TARGET_SHARE),
                }
            )
        return rows

    def shortest_test(self) -> dict | None:
        """The searched test with the fewest revolutions (R × S, then fewer set-points)
        that keeps :data:`TARGET_SHARE` of the motors under 1 % of T_max; None if none."""
        ok = [r for r in self.search_table() if r["meets_target"]]
        if not ok:
            return None
        return min(ok, key=lambda r: (r["test_revs"], r["setpoints"]))

    def summary(self) -> dict:
        return {
            "motors": self.n,
            "t_max_nm": T_MAX_RIG,
            "before": distribution(self.before_pct),
            "after": distribution(self.after_pct),
            "before_measured": distribution(self.before_meas_pct),
            "after_measured": distribution(self.after_meas_pct),
            "improved_share": self.improved_share,
            "epsilon": distribution(self.epsilon) | {"mean": float(np.mean(self.epsilon))},
            "test": {
                "revs": self.settings.revs,
                "setpoints": self.settings.setpoints,
                "test_revs": self.settings.test_revs,
            },
            "target_share": TARGET_SHARE,
            "shortest_test": self.shortest_test(),
        }

    def to_dict(self) -> dict:
        return {
            "settings": self.settings.to_dict(),
            "spread": self.spread.to_dict(),
            "summary": self.summary(),
            "search": self.search_table(),
            "before_pct": self.before_pct.tolist(),
            "after_pct": self.after_pct.tolist(),
            "wall_s": self.wall_s,
        }

    def arrays(self) -> dict[str, np.ndarray]:
        """Per-motor arrays by name (for an .npz artifact)."""
        return {
            "before_pct": self.before_pct,
            "after_pct": self.after_pct,
            "before_meas_pct": self.before_meas_pct,
            "after_meas_pct": self.after_meas_pct,
            "epsilon": self.epsilon,
            "torque_gain": self.torque_gain,
            "alpha": self.alpha,
            "beta": self.beta,
            "search_revs_setpoints": np.asarray(self.search, dtype=int).reshape(-1, 2),
            "search_after_pct": self.search_after_pct,
        }


def _chunk_task(item: tuple) -> list[MotorResult]:
    """A chunk of :func:`production_study`'s motors: ``(ks, settings, spread, rig,
    search)`` in, their results out (a task of a distributed mapper)."""
    return _run_chunk(*item)


def _run_chunk(ks, settings, spread, rig, search) -> list[MotorResult]:
    """Motors ``ks`` in one worker process (each batch on one core)."""
    s = settings.replace(parallel=False)
    return [run_motor(k, s, spread, rig, search=search) for k in ks]


def production_study(
    n_motors: int,
    settings: ProductionSettings | None = None,
    spread: ProductionSpread | None = None,
    rig: Rig | None = None,
    *,
    search: Sequence[tuple[int, int]] = (),
    workers: int = 1,
    progress: Progress | None = None,
) -> ProductionStudy:
    """Test, calibrate and measure ``n_motors`` motors off the line (module docstring).

    Parameters
    ----------
    n_motors : int
    settings : ProductionSettings, optional
    spread : ProductionSpread, optional
    rig : Rig, optional
        The nominal bench and drive (default :func:`sim.rig.cdu_rig`).
    search : sequence of (R, S)
        PTD tests of the shortest-test search (e.g. :data:`DEFAULT_SEARCH`); each
        calibrates every motor once more.
    workers : int
        Processes the motors are spread over (1: this process, each batch of runs over
        the cores if ``settings.parallel``). A motor's result is the same either way.
    progress : callable, optional
        ``progress(fraction, message)`` as the motors finish.

    Returns
    -------
    ProductionStudy
    """
    if isinstance(n_motors, bool) or int(n_motors) != n_motors or n_motors < 1:
        raise ValueError(f"n_motors must be a positive integer, got {n_motors!r}")
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    s = ProductionSettings() if settings is None else settings
    sp = ProductionSpread() if spread is None else spread
    grid = tuple(_check_search(search))
    t0 = time.perf_counter()
    n = int(n_motors)

    def told(done: int, r: MotorResult) -> None:
        if progress is not None:
            progress(
                done / n,
                f"motor {done}/{n}: {r.before_pct:.2f} % -> {r.after_pct:.2f} % of T_max",
            )

    # the motors as independent pieces (sim.dispatch): under a distributed mapper (Dask)
    # or over ``workers`` local processes, chunks of motors, each chunk on one core
    mapper = current_mapper()
    if not mapper.distributed and workers > 1:
        mapper = ProcessMapper(int(workers))
    if not mapper.distributed or n == 1:
        res = []
        for k in range(n):
            res.append(run_motor(k, s, sp, rig, search=grid))
            told(k + 1, res[-1])
        return collect(res, s, sp, grid, time.perf_counter() - t0)
    spread_over = getattr(mapper, "workers", 8)  # a Dask cluster: chunks for about 8
    size = max(1, min(20, n // (4 * int(spread_over))))
    chunks = [list(range(i, min(i + size, n))) for i in range(0, n, size)]

    def chunk_done(done_chunks: int, total: int) -> None:
        if progress is not None:
            progress(
                min(n, done_chunks * size) / n,
                f"motors: {done_chunks}/{total} chunks of {size} done",
            )

    parts = mapper.map(_chunk_task, [(c, s, sp, rig, grid) for c in chunks], on_done=chunk_done)
    res = [r for part in parts for r in part]
    return collect(res, s, sp, grid, time.perf_counter() - t0)


def _check_search(search) -> list[tuple[int, int]]:
    out = []
    for item in search:
        try:
            R, S = item
        except (TypeError, ValueError):
            raise ValueError(f"search: expected (revs, setpoints) pairs, got {item!r}") from None
        for name, v, low in (("revs", R, 1), ("setpoints", S, 2)):
            if isinstance(v, bool) or int(v) != v or v < low:
                raise ValueError(f"search: {name} must be an integer >= {low}, got {v!r}")
        out.append((int(R), int(S)))
    return out


def collect(
    results: Sequence[MotorResult],
    settings: ProductionSettings,
    spread: ProductionSpread,
    search: Sequence[tuple[int, int]],
    wall_s: float,
) -> ProductionStudy:
    """The study from its motors' results, in motor order."""
    if not results:
        raise ValueError("collect: no motor results")

    def col(name):
        return np.asarray([getattr(r, name) for r in results], dtype=float)

    return ProductionStudy(
        settings=settings,
        spread=spread,
        before_pct=col("before_pct"),
        after_pct=col("after_pct"),
        before_meas_pct=col("before_meas_pct"),
        after_meas_pct=col("after_meas_pct"),
        epsilon=col("epsilon"),
        torque_gain=col("torque_gain"),
        alpha=np.stack([r.alpha for r in results]),
        beta=np.stack([r.beta for r in results]),
        search=tuple((int(R), int(S)) for R, S in search),
        search_after_pct=np.stack([r.search_after_pct for r in results]).reshape(
            len(results), len(search)
        ),
        wall_s=float(wall_s),
    )
