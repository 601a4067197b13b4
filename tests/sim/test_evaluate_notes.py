"""A waveform says when the motor's average torque misses the reference, and why.

The FDM takes phases b and c as phase a shifted by ∓120° (assumption 1 of §2.5.1); on a
motor whose phases differ it delivers another average torque (eq. 2.3), which the
waveform's metrics then say. Every other case delivers the reference and says nothing.
"""

from __future__ import annotations

import numpy as np
import pytest

from ripplelab.sim.evaluate import phases_balanced, waveform
from ripplelab.sim.motor import cdu_motor, from_harmonics

HARMONICS = [(1, 1.0, 0.0), (5, 0.05, 0.0), (7, 0.03, 0.0)]


def test_a_balanced_motor_passes_the_fdm_assumption():
    m = from_harmonics(P=4, harmonics=HARMONICS, n_enc=1024)
    assert phases_balanced(m)


@pytest.mark.parametrize("scale", [(1.0, 1.0, 0.0), (1.0, 0.97, 1.03)])
def test_phases_of_other_amplitudes_fail_the_fdm_assumption(scale):
    assert not phases_balanced(from_harmonics(P=4, harmonics=HARMONICS, n_enc=1024, scale=scale))


def test_the_fdm_on_a_motor_with_a_dead_phase_says_its_average_torque_is_short():
    m = from_harmonics(P=4, harmonics=HARMONICS, n_enc=1024, scale=(1.0, 1.0, 0.0))
    w = waveform(m, "fdm", 3.0)
    assert w.tau_mean == pytest.approx(2.0, rel=0.02)  # phase c carries no torque
    assert "§2.5.1" in w.note and "TDM" in w.note
    assert w.metrics()["note"] == w.note
    # TDM uses each phase's own back EMF: the reference, and no note
    t = waveform(m, "tdm", 3.0)
    assert t.tau_mean == pytest.approx(3.0, rel=1e-9) and t.note is None
    assert "note" not in t.metrics()


@pytest.mark.parametrize("method", ["sin", "mcm", "fdm", "tdm", "plm"])
def test_the_thesis_motor_gets_no_note(method):
    """The cdu motor's small imbalance moves the FDM's average by under 0.1 %."""
    w = waveform(cdu_motor(), method, 3.0)
    assert w.note is None
    assert abs(w.tau_mean - 3.0) < 0.01 * 3.0


def test_a_current_from_an_estimate_says_so_when_it_misses():
    true = from_harmonics(P=4, harmonics=HARMONICS, n_enc=1024)
    est = from_harmonics(P=4, harmonics=[(1, 1.1, 0.0), *HARMONICS[1:]], n_enc=1024)
    w = waveform(true, "tdm", 3.0, estimate=est)
    assert w.tau_mean < 3.0 * 0.99
    assert "estimate" in w.note and np.isfinite(w.tau_mean)
