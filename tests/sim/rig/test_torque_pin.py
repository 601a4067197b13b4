"""The rig kernel's inline torque is the shared eqs 2.2–2.3 of ``sim.torque``, bit for bit.

The compiled kernel cannot call :func:`ripplelab.sim.torque.electromagnetic_torque`, so it
writes the sum ``sum_p i_p k_p`` itself (phase a, then b, then c). These tests pin that
copy to the shared functions on a locked-rotor run (§7.2), where every term the kernel
uses is known from what it records:

- the rotor does not move, so there is no friction and the housing carries the motor's
  whole torque: the trace's ``tau_h`` of a sample is the kernel's ``tau_em + tau_cog``;
- ``run_locked`` holds the rotor halfway into encoder state ``enc``, where the kernel's
  linear interpolation gives ``k_p = K[enc] + 0.5 (K[enc + 1] - K[enc])`` and the same for
  the cogging;
- the torque of a sample is made by the sample's mean current, the midpoint
  ``(i_{k-1} + i_k) / 2`` of the winding's exact step (the trace records ``i_k`` at the
  end of each sample; the run starts from zero current);
- load-dependent cogging (§3.2.5) is switched off (``kappa = 0``), so the cogging adds as
  in eq. 2.3.

Both sums add the phases in the same order (numpy's reduction over a last axis of three
adds them one after another), so the comparison is exact.
"""

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from ripplelab.sim.motor import cdu_motor
from ripplelab.sim.rig import cdu_rig, run_locked
from ripplelab.sim.torque import electromagnetic_torque, motor_torque

I_DC = (2.0, -0.5, -1.5)
"""Reference current per phase (A): the loops' step responses give currents that change
every sample and differ between the phases."""


def _locked(motor, enc: int):
    """Trace of a locked-rotor run at state ``enc``, the sample-mean currents (A), and the
    back EMF (V·s/rad) and cogging (Nm) where the rotor is held."""
    rig = cdu_rig()
    rig = rig.replace(load_cogging=rig.load_cogging.replace(kappa=0.0))
    tr = run_locked(rig, motor=motor, n_samples=3000, enc=enc, i_dc=I_DC)
    i_end = tr.i_true
    i_start = np.vstack([np.zeros((1, 3)), i_end[:-1]])
    i_mid = 0.5 * (i_start + i_end)
    nxt = (enc + 1) % motor.n_enc
    k = motor.K[enc] + 0.5 * (motor.K[nxt] - motor.K[enc])
    cog = motor.tau_cog[enc] + 0.5 * (motor.tau_cog[nxt] - motor.tau_cog[enc])
    return tr, i_mid, np.broadcast_to(k, i_mid.shape), cog


@pytest.mark.parametrize("enc", [0, 1234, 4095])
def test_kernel_electromagnetic_torque_is_eq_2_2(enc):
    """Without cogging the torque the rig makes each sample is eq. 2.2,
    ``tau_em = sum_p i_p k_p``, of the sample's mean current."""
    motor = cdu_motor().with_cogging(None)
    tr, i_mid, k, _ = _locked(motor, enc)
    assert np.ptp(tr.tau_h) > 0.1  # the currents rise: many distinct torques
    assert_array_equal(tr.tau_h, electromagnetic_torque(i_mid, k))


@pytest.mark.parametrize("enc", [0, 1234, 4095])
def test_kernel_motor_torque_is_eq_2_3(enc):
    """With the motor's cogging the torque the rig makes each sample is eq. 2.3,
    ``tau = sum_p i_p k_p + tau_cog``, at the rotor's position."""
    motor = cdu_motor()
    tr, i_mid, k, cog = _locked(motor, enc)
    assert cog != 0.0
    assert_array_equal(tr.tau_h, motor_torque(i_mid, k, cog))
