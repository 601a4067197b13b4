"""The compiled inner loop of the simulated rig: one fixed 100 kHz step at a time.

Per control sample, for each of the three independent phase loops (§6.4.1,
:mod:`.phase`):

1. :func:`~.phase._adc` converts the true current through the phase's true sensor
   chain, with noise (:mod:`.noise`) and 12-bit quantisation (eqs 7.12–7.16);
2. the PI controller compares it with the reference table entry of the current encoder
   state, both in ADC counts (§6.4.3), in the DSP's fixed-point form
   (:func:`~.phase._pi_fixed`, eqs 7.8–7.11) or in floating point
   (:func:`~.phase._pi_float`, eqs 7.4–7.7), and saturates the duty;
3. the winding (:func:`~.phase._winding`) advances by the exact step of its first-order
   lag driven by the duty held by the PWM and delayed by the transport delay
   (:func:`~.phase._delayed_duty`: whole samples from a ring buffer, the fraction as the
   exact split of the step between two held duties), less the dead time and the back EMF
   (eqs 7.1–7.3); the phases' currents and back EMFs give the electromagnetic torque
   (eq. 2.2).

Then the shaft (:func:`~.shaft._shaft`): motor, cogging, brake (eq. B.1) and friction
torques (or the external drive's belt), semi-implicit Euler; the housing on its piezos
(:func:`~.shaft._housing`): an exactly discretised resonator and high-pass (appendix
B.2, §6.5.2). When the encoder state changes, a Gray-code encoder's state goes to Gray
code and back (§6.5.2; an encoder of another resolution passes its state on,
:func:`~.logs._decode`), the controller's reference moves on, and one row of each
position-based log is written (:func:`~.logs._close_state`, :func:`~.logs._open_row`,
§6.5.1). No Python runs per sample and no memory is allocated in the loop. The kernel
releases the GIL and writes its sample and log counters every
:data:`~sim.rig.records.PROGRESS_STRIDE` samples, so another thread can report a long
run's progress.

Up to :data:`LANES` operating points run side by side on one core
(:func:`~.lanes._run_lanes`): each stage of the step is a loop over the lanes on one
state array per type (a row per quantity, a column per lane, :mod:`.lane_state`), which
the compiler vectorises; a point's numbers are the same in any lane and beside any other
points. The DSP's fixed-point integers are held in float64, exactly
(:func:`~.phase._pi_fixed`).

Inputs and outputs are the structured records of :mod:`sim.rig.records`, one per
operating point; :mod:`sim.rig.startup` builds them from the dataclasses and calls
:func:`simulate_batch` or :func:`simulate_batch_parallel`.

The compiled functions are cached on disk (``cache=True``). numba keys each cached
function on its own source file only, while the loop inlines the helpers of the other
modules here (and :mod:`sim.rig.gray`): :func:`_drop_stale_cache` therefore keeps a
digest of all those sources beside the cache and drops the loop's cached code when any
of them changed, so that it is compiled again from the sources as they are.
"""

import hashlib
from pathlib import Path

_HERE = Path(__file__).resolve().parent
_SOURCES = (*sorted(_HERE.glob("*.py")), _HERE.parent / "gray.py")
"""The sources the compiled loop is made of."""


def _drop_stale_cache() -> None:
    """Delete the cached loop (``lanes.*`` in ``__pycache__``) when the digest of
    :data:`_SOURCES` differs from the one it was compiled with. A read-only install
    (numba then caches elsewhere, keyed the same way) is left as it is."""
    digest = hashlib.sha256(b"".join(p.read_bytes() for p in _SOURCES)).hexdigest()
    cache = _HERE / "__pycache__"
    stamp = cache / "kernel-sources.sha256"
    try:
        if stamp.read_text() == digest:
            return
    except OSError:
        pass
    try:
        cache.mkdir(exist_ok=True)
        for f in cache.glob("lanes.*.nb[ic]"):
            f.unlink(missing_ok=True)
        stamp.write_text(digest)
    except OSError:
        pass


_drop_stale_cache()

from .lanes import LANES, simulate_batch, simulate_batch_parallel  # noqa: E402

__all__ = ["LANES", "simulate_batch", "simulate_batch_parallel"]
