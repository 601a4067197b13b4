"""Sensitivity on the rig (figs 7.28–7.31) and the ripple floor (§9.1.1)."""

import numpy as np
import pytest

from ripplelab.sim.campaign import CampaignSettings, exact_sensor, rig_sensitivity, ripple_floor

VALUES = {
    "alpha_a": (0.9, 0.95, 1.0, 1.05, 1.1),
    "beta_a": (-0.5, 0.0, 0.5),
    "cog_scale": (0.8, 1.0, 1.2),
    "epsilon": (0.8, 1.0, 1.2),
}


@pytest.fixture(scope="module")
def sens(campaign, motor, rig):
    return rig_sensitivity(
        campaign, motor, rig, values=VALUES, speeds_hz=(0.75,), torques=(1.0, 5.0)
    )


def test_ripple_is_least_with_the_calibrated_estimates(sens):
    """Figs 7.28–7.30: every induced estimate error raises the ripple on the rig."""
    for name in ("alpha_a", "beta_a", "cog_scale"):
        c = sens.curves[name]
        i0 = int(np.argmin(np.abs(c.values - (0.0 if name == "beta_a" else 1.0))))
        assert np.argmin(c.ripple_pct) == i0
        assert c.ripple_pct.max() > 2.0 * c.ripple_pct[i0]


def test_rig_follows_the_theoretical_sensitivity(sens):
    """§7.7: the measurements 'show a close match' with eq. 5.5's prediction; the true
    torque's ripple follows it to within the calibrated floor."""
    for name in ("alpha_a", "beta_a", "cog_scale"):
        c = sens.curves[name]
        far = np.abs(c.theoretical_pct) > 0.5
        np.testing.assert_allclose(
            c.ripple_true_pct[far], c.theoretical_pct[far], rtol=0.1, atol=0.15
        )


def test_sensitivity_to_epsilon_is_low(sens):
    """§7.7: 'variation of up to 20 % in the estimate will only produce a small increase'."""
    c = sens.curves["epsilon"]
    assert np.all(c.ripple_pct < 1.0)
    assert sens.bands()["epsilon"]["open_low"] and sens.bands()["epsilon"]["open_high"]


def test_bands_keep_the_ripple_below_one_percent(sens):
    """The tolerance bands (§5.5: alpha 5 %, beta 0.2 A, cogging 10 %) exist and bracket
    the nominal estimates."""
    b = sens.bands()
    lo, hi = b["alpha_a"]["band"]
    assert 0.9 < lo < 1.0 < hi < 1.1
    lo, hi = b["beta_a"]["band"]
    assert -1.0 < lo < -0.2 and 0.2 < hi < 1.0
    lo, hi = b["cog_scale"]["band"]
    assert 0.8 < lo < 0.95 and 1.05 < hi < 1.2


def test_exact_sensor_has_no_current_errors(rig):
    r = exact_sensor(rig)
    np.testing.assert_allclose(r.alpha, 1.0, atol=1e-12)
    np.testing.assert_allclose(r.beta, 0.0, atol=1e-12)


def test_ripple_floor_meets_the_target(motor, rig):
    """§9.1.1 asks for a better current path. The calibrated TDM's true torque ripple is
    below 0.3 % RMS of T_max on every current path tried, and a better path never makes
    the true ripple worse. (What the measurement adds on top is the housing's 756 Hz
    resonance on the piezos, appendix B.2, and on this reduced grid the decoupling's
    noise, not the current path.)"""
    s = CampaignSettings(speeds_hz=(0.5, 1.0), torques=(1.0, 3.0, 5.0), revs=2)
    f = ripple_floor(motor, rig, s)
    assert np.all(f.ripple_true_pct <= f.target_pct)
    assert f.ripple_true_pct[-1] <= f.ripple_true_pct[0] + 0.02
    assert np.all(f.ripple_pct < 0.5)
