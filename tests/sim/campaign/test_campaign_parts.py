"""Campaign parts: configurations, the FDM's harmonic limit, settings, Table 7.1."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ripplelab.sim.campaign import (
    CONFIGURATIONS,
    CampaignSettings,
    Configuration,
    estimate_error_ripple,
    fdm_harmonic_limit,
)
from ripplelab.sim.methods import reference_current


def test_configurations_are_those_of_fig_7_23():
    assert [c.name for c in CONFIGURATIONS] == ["SIN", "FDM", "TDM", "PLM", "FDM*", "TDM*"]
    assert Configuration.parse("tdm*") == Configuration(method="tdm", star=True)
    with pytest.raises(ValueError, match="campaign runs"):
        Configuration.parse("mcm")


def test_fdm_limit_is_the_smallest_n_whose_current_stays_near_the_tdm(motor):
    """With L = 9, N = 10..12 are ill-conditioned on the thesis-like motor (the 18th
    cogging harmonic only through small EMF harmonics, Table 2.1); the rule takes 13."""
    N = fdm_harmonic_limit(motor, L=9)
    assert N == 13
    peak = max(np.abs(reference_current(motor, "fdm", 5.0, star=s, L=9, N=N)).max() for s in (0, 1))
    tdm = max(np.abs(reference_current(motor, "tdm", 5.0, star=s)).max() for s in (0, 1))
    assert peak <= 1.1 * tdm < 30.0  # inside the LEM LTS 25-NP's rating (§6.4.2)
    bad = np.abs(reference_current(motor, "fdm", 5.0, L=9, N=10)).max()
    assert bad > 1.5 * tdm


def test_settings_reject_what_the_ptd_cannot_decouple():
    with pytest.raises(ValueError, match="two torque"):
        CampaignSettings(torques=(3.0,))
    with pytest.raises(ValueError, match="two speeds"):
        CampaignSettings(speeds_hz=(0.5,))
    with pytest.raises(ValueError, match="not SIN"):
        CampaignSettings(decouple_with="SIN")
    with pytest.raises(ValueError, match="not one of"):
        CampaignSettings(configurations=("SIN",), decouple_with="TDM")


def test_estimate_error_ripple_matches_table_7_1_scale(motor):
    """Table 7.1, column 4: a -3.5 % alpha_a error leaves about 0.5 % (eq. 5.5 on the TDM);
    a 0.12 A beta error leaves ``0.12 A x k_rms`` — 0.24 % with this motor's 0.13 V·s/rad
    peak back EMF, against the thesis's 0.44 %."""
    assert_allclose(estimate_error_ripple(motor, phase=0, alpha_error=-0.035), 0.54, atol=0.12)
    k_rms = float(np.sqrt(np.mean((motor.K[:, 2] - motor.K[:, 2].mean()) ** 2)))
    assert_allclose(
        estimate_error_ripple(motor, phase=2, beta_error=-0.12), 100 * 0.12 * k_rms / 5, rtol=0.05
    )
    assert estimate_error_ripple(motor, phase=1) < 1e-6


def test_induced_errors_are_recovered(campaign):
    """Table 7.1, induced on top of the calibrated TDM tables: the PTD finds the induced
    alpha and beta within the thesis's accuracy (alpha within 3.5 %, beta within 0.13 A)
    even though the rig's own chain is off by an ampere, within 0.5 % and 0.03 A of what
    the rig really delivered (alpha about the common level epsilon fixes, eq. 5.27), and
    each estimate error would leave under the thesis's 0.54 % of ripple."""
    d = campaign.induced
    assert d is not None
    assert np.max(np.abs(campaign.rig_beta)) > 0.5  # the rig's own error is not small
    assert np.all(np.abs(d.alpha_error_pct) < 3.5)
    assert np.all(np.abs(d.calculated_beta - d.induced_beta) < 0.13)
    assert_allclose(d.calculated_alpha, d.expected_alpha, rtol=0.005)
    assert_allclose(d.calculated_beta, d.expected_beta, atol=0.03)
    assert np.all(d.alpha_ripple_pct < 0.54) and np.all(d.beta_ripple_pct < 0.54)


def test_fig_7_22_spread_is_the_residual_forms_own_determination_error(campaign):
    """Fig. 7.22: the thesis's per-set-point cogging (eq. 5.11, residual form) differs from
    the set-points' mean by up to ±6–8 %, which §8.2.1 reads as determination error. On the
    rig, whose cogging does not depend on load, the residual form shows the same few per
    cent (±5.6 % on the full grid, seed 0)."""
    from ripplelab.sim.ptd import decouple

    kw = dict(P=campaign.P, sensor="dynamic", epsilon=campaign.epsilon)
    I, T, K = campaign.decouple_I, campaign.decouple_tau, campaign.uncalibrated.K
    residual = decouple(I, T, K, model="residual", **kw).cogging_spread_pct()
    assert 2.0 < residual < 10.0
