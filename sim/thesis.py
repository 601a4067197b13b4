"""The thesis's numbers that more than one part of ripplelab uses (Heins 2008).

One place for the operating range of chapter 7, the FDM's back-EMF harmonic limit, and
the results the rig experiments and the campaign are compared with. ``sim`` and
``server`` import them from here; none is tuned: each is the thesis's printed value.
"""

from __future__ import annotations

SPEEDS_HZ = (0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
"""Set speeds of the back-EMF and cogging tests (§7.1.1, §7.4.3) and of the campaign
(§7.5.2), Hz."""
TORQUES_NM = (1.0, 2.0, 3.0, 4.0, 5.0)
"""Torque set-points of the campaign (Nm), §7.5.2."""
FDM_L = 9
"""Back-EMF harmonic limit of the FDM on the rig (§7.4.2: 0.2 % truncation error after the
9th, below the current sensor's 0.7 % accuracy)."""

RIG = {
    "back_emf_max_error_pct": 0.2,  # fig. 7.4, §7.1.1
    "back_emf_truncation_at_9_pct": 0.2,  # fig. 7.11, §7.4.2
    "cogging_max_error_pct": 2.5,  # figs 7.14, 7.15, §7.4.3
    "cogging_dominant_order": 6,  # fig. 7.16
    "plant_gain_A": 46.3,  # eq. 7.1
    "plant_delay_samples": 3,  # §7.2.1, eq. 7.2
    "plant_rise_time_s": 1.1e-3,  # eq. 7.3
    "Kp": 0.72,  # eq. 7.5
    "Ti_s": 9e-5,  # eq. 7.7
    "Kp_dsp": 23,  # eq. 7.9
    "Ki_dsp": 327,  # eq. 7.11
    "tracking_error_pct": 4.0,  # fig. 7.9, §7.2.3
    "duty_max": 0.5,  # §7.1.3
    "proportionality_slope": 0.82,  # fig. 7.5
    "proportionality_intercept": -0.00047,  # fig. 7.5
    "brake_max_torque_05hz": 5.0,  # §7.3
}
"""The thesis's numbers the rig experiments of §7.1–7.3 are compared with
(:mod:`sim.rig.experiments`)."""

CAMPAIGN = {
    # fig. 7.23 and §7.6.1 (pulsating torque, % RMS of T_max = 5 Nm)
    "sin_pct": (8.0, 9.0),
    "uncalibrated_prcw_pct": (3.0, 4.0),
    "calibrated_prcw_pct": (0.7, 1.3),  # "about 1 %"
    # §7.5.1, fig. 7.18
    "epsilon": 0.8,
    # Table 7.2: % RMS current increase over SIN, average over the operating range
    "current_increase_pct": {"FDM": 4.7, "TDM": 2.8, "PLM": 3.6, "FDM*": 6.4, "TDM*": 3.4},
    # fig. 8.1: pulsating torque of (feedback current - reference) x back EMF, calibrated TDM
    "controller_error_pct": 1.0,
    # Table 7.1: induced and calculated values, error, resulting ripple (% RMS)
    "table_7_1": {
        "induced_alpha": (0.8, 1.118, 1.118),
        "induced_beta": (1.0, -0.5, -0.5),
        "calculated_alpha": (0.7717, 1.1035, 1.0884),
        "calculated_beta": (0.9994, -0.5078, -0.6205),
        "alpha_error_pct": (-3.5, -1.3, -2.6),
        "beta_error_pct": (0.1, 1.6, 24.1),
        "alpha_ripple_pct": (0.54, 0.27, 0.54),
        "beta_ripple_pct": (0.002, 0.028, 0.439),
    },
    # §7.7 / chapter 9: tolerance bands that keep the ripple below 1 %
    "bands": {
        "alpha_a": "2-3 % (chapter 9; 5 % in §5.5)",
        "beta_a": "0.1 A (chapter 9; 0.2 A in §5.5)",
        "cog_scale": "5 % (chapter 9; 10 % in §5.5)",
        "epsilon": "20 % gives only a small increase (§7.7)",
    },
    # §9.1.1: the current controller limits the calibrated ripple at about 1 %
    "floor_pct": 1.0,
}
"""The thesis's campaign results (chapter 7, §8.3, chapter 9), which
:mod:`sim.campaign` is compared with."""
