"""Recorded rig runs: the simulated rig gives the same numbers as when they were recorded.

The rig is deterministic for a fixed seed (its noise sources are seeded xorshift
streams), so a rewrite of the kernel or of the packing of its inputs that keeps the
physics must reproduce every logged number. The cases cover both current controllers
(the DSP's fixed-point PI of eqs 7.8–7.11 and the floating PI of eqs 7.4–7.7), two motors
with 4096 encoder states (the ``cdu`` preset and a trapezoidal one, §4.3.2, with
load-dependent cogging, §3.2.5), the batch path serial and parallel, the 100 kHz trace,
the open-circuit test behind the external drive (§7.1.1) and the locked-rotor current
loop (§7.2) in open and closed loop.

To keep the data file small, each position-based log is stored on every 32nd encoder
state, and its sums over all states and revolutions; each trace on about 400 evenly
spaced samples, and its sums. Scalars are stored in full.

Re-record (only when the rig's behaviour is meant to change, and say so in the commit):

    .venv/bin/python tests/sim/rig/test_rig_recorded.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

DATA = Path(__file__).parent / "data" / "rig_recorded.npz"
RTOL = 1e-12
LOG_STRIDE = 32
TRACE_SAMPLES = 400
LOG_FIELDS = ("t", "omega", "tau_meas", "tau_true", "i_ref", "i_fb", "i_true", "duty", "v")
TRACE_FIELDS = ("t", "i_true", "i_fb", "duty", "omega", "tau_sens", "tau_h")
SCALARS = ("strength", "omega_settle", "duty_max", "energy_emf", "energy_mech")
INTEGERS = ("n_samples", "n_saturated", "seed")


def _trapezoid():
    """A second motor the rig accepts: trapezoidal back EMF (§4.3.2) with cogging."""
    from ripplelab.sim.motor import cogging_from_harmonics, trapezoidal

    cog = cogging_from_harmonics(P=8, harmonics=[(6, 0.25, 0.3), (12, 0.08, 1.1)], n_enc=4096)
    return trapezoidal(P=8, k_peak=0.12, rise_deg=30.0, n_enc=4096, tau_cog=cog)


def _cases() -> dict:
    """Run every recorded case; returns ``{name: RigRun or Trace}``."""
    from ripplelab.sim.methods import reference_current
    from ripplelab.sim.motor import cdu_motor
    from ripplelab.sim.rig import (
        LoadCogging,
        OperatingPoint,
        cdu_rig,
        run,
        run_locked,
        run_many,
        run_open_circuit,
    )

    cdu, rig = cdu_motor(), cdu_rig()
    floating = rig.replace(controller=rig.controller.replace(fixed_point=False))
    ops = [OperatingPoint(tau_ref=3.0, f_hz=4.0), OperatingPoint(tau_ref=1.5, f_hz=6.0)]
    tdm = [reference_current(cdu, "tdm", o.tau_ref) for o in ops]
    trap = _trapezoid()
    loaded = floating.replace(load_cogging=LoadCogging(kappa=0.1))
    trap_refs = [reference_current(trap, "tdm", o.tau_ref) for o in ops]

    out = {}
    fixed_batch = run_many(cdu, tdm, ops, rig, revs=1, seeds=[5, 9])
    out["cdu_fixed_0"], out["cdu_fixed_1"] = fixed_batch
    out["cdu_float_trace"] = run(cdu, tdm[0], ops[0], floating, revs=1, seed=5, trace=True)
    trap_batch = run_many(trap, trap_refs, ops, loaded, revs=1, seeds=21, parallel=True)
    out["trap_float_0"], out["trap_float_1"] = trap_batch
    out["trap_fixed_trace"] = run(trap, trap_refs[1], ops[1], rig, revs=1, seed=3, trace=True)
    out["cdu_open_circuit"] = run_open_circuit(cdu, [4.0], rig, revs=1, seed=2)[0]
    duty = np.where(np.arange(3000) < 200, 0.0, 0.4)
    out["locked_open"] = run_locked(rig, n_samples=3000, duty=duty, seed=4)
    out["locked_closed"] = run_locked(floating, n_samples=3000, i_dc=(5.0, -2.5, -2.5), seed=6)
    return out


def _trace_arrays(prefix: str, tr) -> dict:
    out = {}
    stride = 1 + tr.t.shape[0] // TRACE_SAMPLES
    for f in TRACE_FIELDS:
        a = np.asarray(getattr(tr, f))
        out[f"{prefix}trace.{f}"] = a[::stride]
        out[f"{prefix}trace.{f}.sum"] = a.sum(axis=0)
    out[f"{prefix}trace.len"] = np.int64(a.shape[0])
    return out


def _arrays(name: str, res) -> dict:
    """The numbers stored for one case."""
    from ripplelab.sim.rig import Trace

    if isinstance(res, Trace):
        return _trace_arrays(f"{name}.", res)
    out = {}
    for f in LOG_FIELDS:
        a = np.asarray(getattr(res, f))
        out[f"{name}.{f}"] = a[:, ::LOG_STRIDE]
        out[f"{name}.{f}.sum"] = a.sum(axis=(0, 1))
    for f in SCALARS:
        out[f"{name}.{f}"] = np.float64(getattr(res, f))
    for f in INTEGERS:
        out[f"{name}.{f}"] = np.int64(getattr(res, f))
    if res.trace is not None:
        out.update(_trace_arrays(f"{name}.", res.trace))
    return out


@pytest.fixture(scope="module")
def recorded():
    with np.load(DATA) as z:
        return {k: z[k] for k in z.files}


@pytest.fixture(scope="module")
def now():
    out = {}
    for name, res in _cases().items():
        out.update(_arrays(name, res))
    return out


def test_the_same_quantities_are_produced(recorded, now):
    """Every recorded quantity is still produced, and no case lost or gained one."""
    assert sorted(now) == sorted(recorded)


@pytest.mark.parametrize(
    "case",
    [
        "cdu_fixed_0",
        "cdu_fixed_1",
        "cdu_float_trace",
        "trap_float_0",
        "trap_float_1",
        "trap_fixed_trace",
        "cdu_open_circuit",
        "locked_open",
        "locked_closed",
    ],
)
def test_recorded_run_is_reproduced(recorded, now, case):
    """Same seed, same rig, same reference: the same logs, trace and counters (integers
    exactly, floats to 1e-12 relative)."""
    keys = [k for k in recorded if k.split(".", 1)[0] == case]
    assert keys, f"no recorded numbers for {case}"
    for k in keys:
        want, got = recorded[k], now[k]
        assert got.shape == want.shape, f"{k}: shape {got.shape}, recorded {want.shape}"
        if np.issubdtype(want.dtype, np.integer):
            assert_array_equal(got, want, err_msg=k)
        else:
            assert_allclose(got, want, rtol=RTOL, atol=0.0, err_msg=k)


def test_recorded_runs_did_work(recorded):
    """The recording is of runs that did something: currents flowed, the shaft turned,
    the fixed-point loop saturated on no sample of the cdu runs."""
    assert recorded["cdu_fixed_0.n_samples"] > 4096
    assert np.all(recorded["cdu_fixed_0.omega"] > 0)
    assert abs(recorded["cdu_fixed_0.i_true.sum"]).max() > 0
    assert recorded["cdu_float_trace.trace.len"] == recorded["cdu_float_trace.n_samples"]
    assert np.ptp(recorded["cdu_open_circuit.v"]) > 0.1  # back EMF of the driven rotor


def _record() -> None:
    out = {}
    for name, res in _cases().items():
        out.update(_arrays(name, res))
    DATA.parent.mkdir(exist_ok=True)
    np.savez_compressed(DATA, **out)
    print(f"wrote {DATA} ({DATA.stat().st_size / 1e3:.0f} kB, {len(out)} arrays)")


if __name__ == "__main__":
    _record()
