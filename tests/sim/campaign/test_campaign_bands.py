"""The campaign of chapter 7 on a reduced grid: what the rig's physics gives (fig. 7.23)."""

import json

import numpy as np
from numpy.testing import assert_allclose

from ripplelab.sim.campaign import STAGES, THESIS


def mean(c, stage, name, grid=None):
    return c.stats(grid)[stage][name]["mean"]


def test_sin_baseline_is_far_above_every_prcw_method(campaign):
    """SIN cannot cancel cogging (§4.2.1): uncalibrated, its ripple is twice or more any
    PRCW's (thesis 8–9 % against 3–4 %), calibrated ten times."""
    sin = mean(campaign, "uncalibrated", "SIN")
    for c in ("FDM", "TDM", "PLM", "FDM*", "TDM*"):
        assert sin > 2.0 * mean(campaign, "uncalibrated", c)
    for c in ("TDM", "PLM", "TDM*"):
        assert mean(campaign, "calibrated", "SIN") > 10.0 * mean(campaign, "calibrated", c)


def test_calibration_barely_changes_sin(campaign):
    """§7.6.1: for SIN 'the use of calibration did not have a significant effect': the
    current chain's ripple adds in quadrature to the uncancelled cogging, so taking it out
    changes SIN by under 10 %."""
    u, k = mean(campaign, "uncalibrated", "SIN"), mean(campaign, "calibrated", "SIN")
    assert k < u
    assert u - k < 0.10 * u


def test_ptd_calibration_lowers_every_prcw_method_to_the_thesis_level_or_below(campaign):
    """§7.6.1: PTD calibration cuts the PRCW ripple, to 'about 1 %' in the thesis; on this
    rig every method ends at or below the thesis's upper end (1.3 %) and TDM, PLM at
    least three times lower than uncalibrated."""
    for c in ("FDM", "TDM", "PLM", "FDM*", "TDM*"):
        u, k = mean(campaign, "uncalibrated", c), mean(campaign, "calibrated", c)
        assert k < u
        assert k <= THESIS["calibrated_prcw_pct"][1]
    for c in ("TDM", "PLM", "TDM*"):
        assert mean(campaign, "calibrated", c) < mean(campaign, "uncalibrated", c) / 3.0


def test_tdm_is_lowest_or_tied_after_calibration(campaign):
    """§7.6.1, §8.3.1: 'the TDM was slightly better'; the FDM cannot cancel the cogging
    harmonics that are not multiples of three (§4.3.4) and stays above."""
    b = campaign.bands()
    assert b["tdm_lowest_or_tied"]["value"]
    assert mean(campaign, "calibrated", "FDM") > mean(campaign, "calibrated", "TDM")


def test_measured_torque_under_reads_the_true_torque_by_the_sensor_gain(campaign):
    """The datasheet-scaled measurement sees about 0.8 of the true torque (§7.5.1):
    the uncalibrated ripple, cogging-dominated, reads 0.8 of the true one."""
    k = campaign.index("SIN")
    ratio = np.mean(campaign.ripple_pct[0, k]) / np.mean(campaign.ripple_true_pct[0, k])
    assert_allclose(ratio, campaign.torque_gain, rtol=0.03)


def test_uncalibrated_prcw_ripple_is_current_offsets_and_the_cogging_seen_through_the_sensor(
    campaign,
):
    """Uncalibrated, the cogging is compensated as measured (0.8 of the truth, §7.4.3) and
    the current chain's offsets go uncorrected: both make ripple that does not scale with
    torque (figs C.10, C.11: the 6th, and the 1st from the offsets), so it is about the
    same at every torque; the 1st harmonic is what calibration removes most."""
    k = campaign.index("TDM")
    g = campaign.ripple_true_pct[0, k]
    assert np.ptp(g) < 0.1 * np.mean(g)
    h = campaign.harmonics
    assert h[0, k, 1] > 5.0 * h[1, k, 1]


def test_ptd_recovers_the_rig_current_errors_and_the_system_gain(campaign):
    """§5.3, §7.5: alpha and beta as eqs 5.1–5.2 define them are the current chain's
    errors times the torque sensor's gain; epsilon is that gain times the chain's common
    current gain, which a dynamic sensor cannot tell apart from the sensor's (eq. 5.27)."""
    c = campaign.calibrated
    u = campaign.torque_gain
    a, a_rig = c.alpha / u, campaign.rig_alpha
    # the imbalance between the phases to 0.1 %, the common level to epsilon's accuracy
    assert_allclose(a / a.mean(), a_rig / a_rig.mean(), atol=1e-3)
    assert_allclose(a.mean(), a_rig.mean(), rtol=0.01)
    assert_allclose(c.beta / u, campaign.rig_beta, atol=0.03)
    common = campaign.epsilon / u
    assert 0.99 * a_rig.min() < common < 1.01 * a_rig.max()


def test_calibrated_set_point_is_the_true_torque_but_for_the_common_current_gain(campaign):
    """The calibrated tables (eq. 5.15 at epsilon tau_ref) deliver the set-point as true
    torque but for the current's common gain, which epsilon carries and a dynamic sensor
    cannot separate (eq. 5.27): the speed the brake settles at is the set speed times
    about that gain, uncalibrated and calibrated alike."""
    k = campaign.index("TDM")
    set_f = np.broadcast_to(campaign.speeds_hz[:, None], campaign.f_hz[1, k].shape)
    common = campaign.epsilon / campaign.torque_gain
    for stage in (0, 1):
        ratio = campaign.f_hz[stage, k] / set_f
        assert np.all(ratio > 1.0) and np.all(ratio < common + 0.02)


def test_current_use_follows_table_7_2(campaign):
    """Table 7.2: the TDM uses the least extra current, the star constraint adds some to
    FDM and TDM, and the FDM uses the most."""
    inc = campaign.current_increase_pct()["calibrated"]
    assert 0 < inc["TDM"]["mean"] < inc["PLM"]["mean"] <= inc["FDM"]["mean"]
    assert inc["TDM*"]["mean"] > inc["TDM"]["mean"]
    assert inc["FDM*"]["mean"] > inc["FDM"]["mean"]
    by = inc["TDM"]["by_torque"]
    assert by[0] > by[-1]  # fig. 7.27: the cogging current weighs most at low torque


def test_remaining_ripple_from_the_current_path_is_below_the_thesis_1_pct(campaign):
    """Fig. 8.1: (feedback current - reference) x back EMF; the thesis found about 1 %."""
    k = campaign.index("TDM")
    v = float(np.mean(campaign.controller_error_pct[1, k]))
    assert 0.1 < v < THESIS["controller_error_pct"]


def test_harmonics_show_cogging_removed_by_calibration(campaign):
    """Figs C.10, C.11: SIN has a large 6th (cogging); the calibrated TDM removes it."""
    ks, kt = campaign.index("SIN"), campaign.index("TDM")
    h = campaign.harmonics
    assert np.argmax(h[0, ks]) == 6
    assert h[1, kt, 6] < 0.1 * h[0, ks, 6]
    assert h[1, kt, 1] < h[0, kt, 1] and h[1, kt, 2] < h[0, kt, 2]


def test_result_is_json_ready_with_named_arrays(campaign):
    d = json.loads(json.dumps(campaign.to_dict()))
    assert d["configurations"] == ["SIN", "FDM", "TDM", "PLM", "FDM*", "TDM*"]
    assert len(d["table"]) == 6 and set(d["stats"]) == set(STAGES)
    a = campaign.arrays()
    assert a["ripple_pct"].shape == (2, 6, 2, 3)
    assert a["harmonics"].shape == (2, 6, 21)
    assert a["cogging_runs"].shape == (6, campaign.uncalibrated.K.shape[0])
