"""The thesis's shared numbers (sim.thesis) are the ones every part uses."""

from ripplelab.sim import campaign, rig, thesis


def test_campaign_and_rig_use_the_numbers_of_sim_thesis():
    """One source for the operating range (§7.5.2), L = 9 (§7.4.2) and the compared
    results: the campaign re-exports them, the rig's experiments and FDM options hold the
    same values."""
    assert campaign.THESIS is thesis.CAMPAIGN
    assert (campaign.SPEEDS_HZ, campaign.TORQUES_NM, campaign.FDM_L) == (
        thesis.SPEEDS_HZ,
        thesis.TORQUES_NM,
        thesis.FDM_L,
    )
    assert rig.THESIS == thesis.RIG
    assert rig.SPEEDS_HZ == thesis.SPEEDS_HZ
    assert rig.RIG_FDM_OPTIONS == {"L": thesis.FDM_L}
    assert thesis.CAMPAIGN["table_7_1"]["beta_error_pct"] == (0.1, 1.6, 24.1)  # Table 7.1
    assert thesis.FDM_L == 9 and thesis.SPEEDS_HZ[0] == 0.5 and thesis.SPEEDS_HZ[-1] == 1.0
