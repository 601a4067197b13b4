"""Theoretical sensitivity to calibration errors (§5.5, fig. 5.4, appendix C.1)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ripplelab.sim.ptd import compensate, ripple_with_errors, sensitivity


@pytest.fixture(scope="module")
def tdm(motor):
    return sensitivity(motor, grid_points=11)


def test_exact_estimates_leave_no_ripple(tdm):
    """TDM with every estimate right gives the reference torque exactly (eq. 5.21)."""
    assert tdm.nominal_pct < 1e-9
    for c in tdm.curves.values():
        i = int(np.argmin(c.ripple_pct))
        assert c.ripple_pct[i] < 0.05


def test_beta_band_is_the_offset_torque(motor, tdm):
    """An offset beta_a adds beta_a k_a: 1 % of 5 Nm at beta_a = 0.05 / RMS(k_a)."""
    b = 0.05 / np.sqrt(np.mean((motor.K[:, 0] - motor.K[:, 0].mean()) ** 2))
    assert_allclose(tdm.curves["beta_a"].band, (-b, b), rtol=0.01)


def test_bands_against_the_thesis(tdm):
    """alpha within about 5 % and the cogging within about 10 %, as the thesis says (fig.
    5.4); epsilon within about 10 %; beta within about 0.5 A on this motor, wider than the
    thesis's 0.2 A."""
    lo, hi = tdm.curves["alpha_a"].band
    assert 0.93 < lo < 0.96 and 1.04 < hi < 1.07
    lo, hi = tdm.curves["cog_scale"].band
    assert 0.88 < lo < 0.92 and 1.08 < hi < 1.12
    lo, hi = tdm.curves["epsilon"].band
    assert 0.87 < lo < 0.93 and 1.08 < hi < 1.15
    lo, hi = tdm.curves["beta_a"].band
    assert 0.4 < -lo < 0.6 and 0.4 < hi < 0.6


def test_ripple_matches_direct_evaluation_of_eq_5_5(motor):
    """The linear shortcut equals compensating with eq. 5.15 and evaluating eq. 5.5."""
    a, b, c, e = 1.05, 0.3, 0.9, 1.1
    alpha = np.array([a, a**-0.5, a**-0.5])
    est = motor.with_cogging(c * motor.tau_cog)
    r = []
    for t in (1.0, 2.0, 3.0, 4.0, 5.0):
        I = compensate(est, "tdm", t, alpha=[e] * 3).I_ref
        tau = np.sum((I * alpha + [b, 0, 0]) * motor.K, axis=1) + motor.tau_cog
        r.append(100 * tau.std() / 5.0)
    assert_allclose(
        ripple_with_errors(motor, alpha_a=a, beta_a=b, cog_scale=c, epsilon=e),
        np.mean(r),
        rtol=1e-9,
    )


def test_c1_grids(tdm):
    """Fig. C.1: nine grids, each minimal where its errors vanish."""
    assert len(tdm.grids) == 9
    g = next(g for g in tdm.grids if g.fixed == {"alpha_a": 1.0})
    iy, ix = np.unravel_index(np.argmin(g.ripple_pct), g.ripple_pct.shape)
    assert_allclose((g.x_values[ix], g.y_values[iy]), (0.0, 1.0), atol=1e-9)
