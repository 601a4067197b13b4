"""Units of the figures the rig experiments report (``ripplelab rig EXPERIMENT``).

One table per experiment, for its ``summary()`` keys and the thesis's numbers it is
compared with (``sim.rig.experiments.THESIS``). A figure without a unit here is a plain
number (a count or a ratio named as such).
"""

from __future__ import annotations

DUTY = "fraction of the bus voltage"
THESIS_UNITS = {
    "back_emf_max_error_pct": "% of the back EMF's peak",
    "back_emf_truncation_at_9_pct": "% of the back EMF's RMS",
    "cogging_max_error_pct": "% of the cogging's peak",
    "cogging_dominant_order": "electrical order",
    "plant_gain_A": "A per unit duty",
    "plant_delay_samples": "control samples",
    "plant_rise_time_s": "s",
    "Kp": "unit duty per A",
    "Ti_s": "s",
    "Kp_dsp": "DSP integer, eq. 7.9",
    "Ki_dsp": "DSP integer, eq. 7.11",
    "tracking_error_pct": "% of the reference's peak",
    "duty_max": DUTY,
    "proportionality_slope": "Nm measured per Nm injected",
    "proportionality_intercept": "Nm",
    "brake_max_torque_05hz": "Nm",
}
EXPERIMENT_UNITS = {
    "back-emf": {
        "max_error_pct": "% of the back EMF's peak, between speeds",
        "truncation_at_9_pct": "% of the back EMF's RMS",
        "speed_ripple_pct": "% of the mean speed, peak to peak",
        "k_true_error_pct": "% of the true back EMF's peak",
    },
    "cogging": {
        "max_error_pct": "% of the cogging's peak, between speeds",
        "dominant_order": "electrical order",
        "gain_vs_true": "Nm measured per Nm true",
    },
    "plant": {
        "Ko": "A per unit duty",
        "nu_o": "s",
        "tau_o": "s",
        "delay_samples": "control samples",
        "delay_int": "control samples",
        "rise_time_63": "s",
        "Kp": "unit duty per A",
        "Ti": "s",
        "Kp_dsp": "DSP integer, eq. 7.9",
        "Ki_dsp": "DSP integer, eq. 7.11",
    },
    "tracking": {
        "max_error_pct": "% of the reference's peak",
        "true_error_rms_pct": "% of the reference's peak",
        "duty_max": DUTY,
        "n_saturated": "PWM periods",
        "grid_tau_ref": "Nm",
        "grid_f_hz": "Hz",
        "grid_duty_state": DUTY,
        "grid_duty_sample": DUTY,
    },
    "proportionality": {
        "slope": "Nm measured per Nm injected",
        "intercept": "Nm",
        "residual_max": "Nm",
        "gain_per_scale": "Nm measured per Nm injected",
    },
    "brake": {
        "max_torque_05hz": "Nm",
        "c": "Nm·s/rad",
        "sigma": "S/m",
        "B_z": "T",
        "sim_f_hz": "Hz",
        "sim_strength": "fraction of full strength",
    },
}


def unit(experiment: str, key: str, *, thesis: bool = False) -> str:
    """The unit of a figure of an experiment ('' for a plain number or a text)."""
    table = THESIS_UNITS if thesis else EXPERIMENT_UNITS.get(experiment, {})
    return table.get(key, "")
