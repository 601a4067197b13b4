"""Progress of a long rig run: the compiled call runs in a thread (it releases the GIL)
while the caller reports the counters the kernel writes every 65536 samples; the numbers
simulated are the same with and without it."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_array_equal

from ripplelab.sim.methods import reference_current
from ripplelab.sim.rig import OperatingPoint, run, startup
from ripplelab.sim.rig.records import LOG


def test_progress_moves_during_a_run_and_changes_nothing(monkeypatch, motor, rig):
    monkeypatch.setattr(startup, "PROGRESS_POLL_S", 0.005)
    I = reference_current(motor, "tdm", 3.0)
    op = OperatingPoint(tau_ref=3.0, f_hz=0.5)
    seen: list[tuple[float, str]] = []
    a = run(motor, I, op, rig, revs=4, seed=9, progress=lambda f, m: seen.append((f, m)))
    b = run(motor, I, op, rig, revs=4, seed=9)
    for name in LOG.names:
        assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.n_samples == b.n_samples
    fractions = [f for f, _ in seen]
    assert fractions[-1] == 1.0 and seen[-1][1] == "rig: 1 point(s) done"
    inner = fractions[:-1]
    assert len(inner) >= 3, seen  # about 0.9 M samples: several reports on the way
    assert all(0.0 <= f < 1.0 for f in inner)
    assert np.all(np.diff(inner) >= 0) and inner[-1] > inner[0]
    assert any("% simulated" in m for _, m in seen)


def test_a_failure_in_the_kernel_thread_reaches_the_caller(monkeypatch):
    """An exception in the compiled call's thread is raised in the caller's thread."""
    import pytest

    def boom(*args):
        raise RuntimeError("kernel failed")

    monkeypatch.setattr(startup.kn, "simulate_batch", boom)
    batch = startup.Batch(
        prm=np.zeros(1, startup.PARAMS),
        init=np.zeros(1, startup.INIT),
        refs=np.zeros((1, 8, 3), np.int64),
        tables=(np.zeros((8, 3)), np.zeros((8, 3)), np.zeros(8), np.zeros(8)),
        inj=np.zeros((0, 3)),
    )
    with pytest.raises(RuntimeError, match="kernel failed"):
        startup.simulate(batch, progress=lambda f, m: None)
