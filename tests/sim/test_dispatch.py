"""The dispatch hook of sim: a sweep split into pieces gives the same result as in one piece.

Each rig run carries its own seed and starts from its own steady state, so an operating
point simulated alone equals the same point inside a batch bit for bit; a tolerance study
whose draws run as separate tasks (here in-process, and on a pool of processes) equals
the study run in one process.
"""

from __future__ import annotations

import dataclasses
import functools
import operator

import numpy as np
import pytest

from ripplelab.sim.campaign.tolerance import study_settings, tolerance_study
from ripplelab.sim.dispatch import LOCAL, LocalMapper, ProcessMapper, current_mapper, use_mapper
from ripplelab.sim.methods import reference_current
from ripplelab.sim.motor import cdu_motor
from ripplelab.sim.rig import OperatingPoint, cdu_rig, run_many


class Recording(LocalMapper):
    """A distributed mapper that runs the pieces here, as a worker would (under the local
    mapper), and counts them."""

    distributed = True

    def __init__(self) -> None:
        self.pieces = 0

    def map(self, fn, items, *, on_done=None):
        self.pieces += len(items)
        with use_mapper(LOCAL):
            return super().map(fn, items, on_done=on_done)


def _assert_runs_equal(a, b) -> None:
    for ra, rb in zip(a, b, strict=True):
        for f in dataclasses.fields(ra):
            u, v = getattr(ra, f.name), getattr(rb, f.name)
            if isinstance(u, np.ndarray):
                assert np.array_equal(u, v, equal_nan=True), f.name
            elif isinstance(u, float):
                assert u == v or (np.isnan(u) and np.isnan(v)), f.name


def test_run_many_split_into_one_task_per_point_equals_the_batch():
    motor, rig = cdu_motor(), cdu_rig()
    ops = [OperatingPoint(tau_ref=t, f_hz=2.0) for t in (1.0, 4.0)]
    I = [reference_current(motor, "tdm", o.tau_ref) for o in ops]
    batch = run_many(motor, I, ops, rig, revs=1, seeds=11)
    rec = Recording()
    with use_mapper(rec):
        split = run_many(motor, I, ops, rig, revs=1, seeds=11)
    assert rec.pieces == 2 and current_mapper() is LOCAL
    _assert_runs_equal(batch, split)
    # the seed is the piece's own: another seed gives another run
    other = run_many(motor, I, ops, rig, revs=1, seeds=12)
    assert not np.array_equal(other[0].tau_meas, batch[0].tau_meas)


def test_tolerance_draws_as_tasks_equal_the_study_in_one_process():
    s = study_settings(
        speeds_hz=(1.0, 2.0),
        torques=(1.0, 4.0),
        configurations=("TDM",),
        revs=1,
        oc_revs=1,
        injection_tables=2,
        injection_f_hz=2.0,
    )
    here = tolerance_study(2, seed=5, settings=s)
    rec, done = Recording(), []
    with use_mapper(rec):
        split = tolerance_study(2, seed=5, settings=s, progress=lambda f, m: done.append(f))
    assert rec.pieces == 2 and done == [0.5, 1.0]  # one task per draw; progress counts them
    for name in ("epsilon", "uncalibrated_pct", "calibrated_pct", "beta_common_A"):
        assert np.array_equal(getattr(here, name), getattr(split, name)), name
    assert not np.array_equal(here.uncalibrated_pct[0], here.uncalibrated_pct[1])


def test_the_process_mapper_keeps_the_order_and_counts_finished_pieces():
    done = []
    out = ProcessMapper(2).map(operator.neg, list(range(5)), on_done=lambda n, t: done.append(n))
    assert out == [0, -1, -2, -3, -4] and done == [1, 2, 3, 4, 5]
    with pytest.raises(ZeroDivisionError):  # a piece's error reaches the caller
        ProcessMapper(2).map(functools.partial(operator.truediv, 1.0), [2.0, 0.0])


def test_mappers_refuse_what_they_cannot_run():
    with pytest.raises(ValueError, match="positive integer"):
        ProcessMapper(0)
    with pytest.raises(TypeError, match="mapper"):
        with use_mapper(object()):
            pass
