"""Table 7.1's columns on the rig: the error of each found value, and the ripple it would
leave, over the campaign's own operating points."""

import warnings

import numpy as np
from numpy.testing import assert_allclose

from ripplelab.sim.campaign import estimate_error_ripple, induced_error_check
from ripplelab.sim.rig import OperatingPoint


def test_table_7_1_columns_on_the_check_s_operating_points_and_a_zero_offset(motor, rig):
    """Induced offsets (0.5, 0, -0.5) A at 1 and 2 Nm: the beta error of column 3 is the
    error's size as a share of the induced offset where there is one, undefined (NaN, not
    infinite) for the zero one, and in amperes for every phase; column 4 is eq. 5.5's
    ripple averaged over the check's own set-points (1 and 2 Nm), not over 1-5 Nm."""
    ops = [OperatingPoint(tau_ref=t, f_hz=0.5) for t in (1.0, 2.0)]
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no division by zero
        d = induced_error_check(
            motor, rig, estimate=motor, epsilon=1.0, ops=ops, beta=(0.5, 0.0, -0.5), revs=1
        )
    assert_allclose(d.beta_error_A, d.calculated_beta - d.induced_beta)
    assert np.all(np.isfinite(d.beta_error_A))
    assert np.isnan(d.beta_error_pct[1]) and not np.any(np.isinf(d.beta_error_pct))
    for p in (0, 2):
        assert_allclose(d.beta_error_pct[p], 100 * abs(d.beta_error_A[p]) / 0.5)
    for p in range(3):
        a = estimate_error_ripple(motor, phase=p, alpha_error=d.alpha_error_pct[p] / 100)
        b = estimate_error_ripple(motor, phase=p, beta_error=d.beta_error_A[p])
        a_ops = estimate_error_ripple(
            motor, phase=p, alpha_error=d.alpha_error_pct[p] / 100, torques=(1.0, 2.0)
        )
        b_ops = estimate_error_ripple(
            motor, phase=p, beta_error=d.beta_error_A[p], torques=(1.0, 2.0)
        )
        assert_allclose(d.alpha_ripple_pct[p], a_ops, rtol=1e-12)
        assert_allclose(d.beta_ripple_pct[p], b_ops, rtol=1e-12)
        # the set-points matter: 1-5 Nm would give another column
        assert abs(a - a_ops) > 1e-3 * a_ops or abs(b - b_ops) > 1e-3 * b_ops
