"""PTD calibration: pulsating torque decoupling (Heins 2008, chapter 5, §7.5, §7.7).

- :mod:`.decouple` — alpha, beta and cogging from measured torque (eqs 5.5–5.11, 5.22–5.27),
  on :mod:`.cogging` (the cogging orders, fig. 7.16) and :mod:`.lstsq` (its linear algebra)
- :mod:`.gain` — the system gain epsilon by harmonic injection (§5.4, eqs 5.28–5.30)
- :mod:`.compensate` — the calibrated tables (eqs 5.12–5.15) in A and ADC counts (§6.4.3)
- :mod:`.iterate` — calibrate, run, calibrate again (§9.1.3)
- :mod:`.sensitivity` — ripple against calibration errors (§5.5, appendix C.1)
- :mod:`.logs`, :mod:`.log_calibration` — real-rig logs in and their calibration
- :mod:`.calibration_file` — the calibration as a JSON file, and back
- :mod:`.exports` — firmware tables out, one module per format
- :mod:`.plant` — a synthetic plant with known alpha, beta and cogging
- :mod:`.firmware` — what each firmware does with an export (for the tests and the check)

Everything takes plain arrays: runs of one revolution each, ``I_ref`` (n_runs, n_enc, 3) A
and ``tau_meas`` (n_runs, n_enc) Nm, with the back EMF ``K`` (n_enc, 3) V·s/rad.
"""

from .calibration_file import load_calibration, save_calibration
from .cogging import split_cogging
from .compensate import (
    ADC_COUNTS_PER_A,
    ADC_OFFSET,
    Calibration,
    CompensatedTable,
    build_calibration,
    compensate,
    from_adc,
    to_adc,
    torque_constant,
)
from .decouple import Decoupling, average_revolutions, decouple, design_matrix
from .exports import FORMATS, export_calibration
from .exports.fourier import fourier_terms
from .exports.moteus import moteus_table
from .exports.odrive import odrive_map
from .gain import SystemGain, injection_tables, system_gain
from .iterate import Iteration, Round, iterate_calibration
from .log_calibration import LogCalibration, calibrate_log
from .logs import RigLog, detect_pole_pairs, read_emf, read_log
from .plant import CurrentScaling, measured_torque
from .sensitivity import Sensitivity, ripple_with_errors, sensitivity

__all__ = [
    "ADC_COUNTS_PER_A",
    "ADC_OFFSET",
    "FORMATS",
    "Calibration",
    "CompensatedTable",
    "CurrentScaling",
    "Decoupling",
    "Iteration",
    "LogCalibration",
    "RigLog",
    "Round",
    "Sensitivity",
    "SystemGain",
    "average_revolutions",
    "build_calibration",
    "calibrate_log",
    "compensate",
    "decouple",
    "design_matrix",
    "detect_pole_pairs",
    "export_calibration",
    "fourier_terms",
    "from_adc",
    "injection_tables",
    "iterate_calibration",
    "load_calibration",
    "measured_torque",
    "moteus_table",
    "odrive_map",
    "read_emf",
    "read_log",
    "ripple_with_errors",
    "save_calibration",
    "sensitivity",
    "split_cogging",
    "system_gain",
    "to_adc",
    "torque_constant",
]
