"""The DSP's fixed-point PI held in float64 (eqs 7.8–7.11): the kernel computes it in
floating point, which is exact for whole numbers under 2^53; these tests hold it to the
DSP's integer arithmetic and check the range guard."""

import numpy as np
import pytest

import ripplelab.sim.rig.kernel.phase as kn
from ripplelab.sim.rig import cdu_rig
from ripplelab.sim.rig.checks import EXACT_INT, check_pi_exact
from ripplelab.sim.rig.records import INIT
from ripplelab.sim.rig.startup import rig_params


def _pi_int(e, acc_q, Kp_dsp, Ki_dsp, q_shift, pwm_m, pwm_s, up_max):
    """The DSP's PI in Python integers (fig. 6.5): Q-format sum, PWM scaling by a right
    shift (rounding down), limit with the integral held back."""
    acc_q += Ki_dsp * e
    uq = ((Kp_dsp * e) << q_shift) + acc_q
    up = (uq * pwm_m) >> pwm_s
    if up > up_max or up < -up_max:
        return max(-up_max, min(up_max, up)), acc_q - Ki_dsp * e, True
    return up, acc_q, False


def test_float_pi_equals_the_integer_pi_over_the_whole_count_range():
    """Errors over the full ADC range and integrals from the anti-windup bound: duty,
    integral and the limit flag are the integer PI's, bit for bit, limited or not."""
    p = rig_params(cdu_rig())
    Kp, Ki, q, m, s = (int(p[k]) for k in ("Kp_dsp", "Ki_dsp", "q_shift", "pwm_m", "pwm_s"))
    up_max = int(np.floor(p["duty_max"] * p["pwm_bias"]))
    bias_inv = 1.0 / p["pwm_bias"]
    n_max = int(p["n_max"])
    acc_bound = (up_max + 1) * 2**s // m + Kp * n_max * 2**q
    rng = np.random.default_rng(7)
    es = np.concatenate([rng.integers(-n_max, n_max + 1, 3000), [-n_max, 0, n_max]])
    accs = np.concatenate([rng.integers(-acc_bound, acc_bound + 1, 3000), [0, 0, 0]])
    n_sat = 0
    for e, a in zip(es.tolist(), accs.tolist(), strict=True):
        up, acc_i, sat_i = _pi_int(e, a, Kp, Ki, q, m, s, up_max)
        d, acc_f, sat_f = kn._pi_fixed(
            float(e), float(a), Kp * 2.0**q, float(Ki), m * 2.0**-s, float(up_max), bias_inv
        )
        assert acc_f == acc_i and sat_f == sat_i
        assert d == up * bias_inv
        n_sat += sat_i
    assert 0 < n_sat < len(es)  # both branches were checked


def test_gains_beyond_float64s_whole_numbers_are_refused():
    p = rig_params(cdu_rig())
    init = np.zeros((), INIT)
    check_pi_exact(p, init)  # the thesis's gains: far inside
    big = p.copy()
    big["Kp_dsp"] = 2**40
    with pytest.raises(ValueError, match="2\\^53"):
        check_pi_exact(big, init)
    floating = big.copy()
    floating["fixed_point"] = False  # the floating-point PI has no such limit
    check_pi_exact(floating, init)
    assert EXACT_INT == 2**53
