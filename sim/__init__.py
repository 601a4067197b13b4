"""ripplelab's science: PMAC motor model, PRCW methods and their evaluation.

numpy/scipy/numba only: nothing here knows a request, a row or a chart.
"""

from .evaluate import (
    T_MAX_RIG,
    Waveform,
    pulsating_pct,
    pulsating_rms,
    rms_current,
    spectrum,
    torque,
    waveform,
)
from .harmonics import Harmonic
from .methods import METHODS, alignment, get_method, park, reference_current
from .motor import (
    Motor,
    cdu_motor,
    cogging_from_harmonics,
    emf_from_harmonics,
    from_harmonics,
    sinusoidal,
    trapezoidal,
)

__all__ = [
    "METHODS",
    "T_MAX_RIG",
    "Harmonic",
    "Motor",
    "Waveform",
    "alignment",
    "cdu_motor",
    "cogging_from_harmonics",
    "emf_from_harmonics",
    "from_harmonics",
    "get_method",
    "park",
    "pulsating_pct",
    "pulsating_rms",
    "reference_current",
    "rms_current",
    "sinusoidal",
    "spectrum",
    "torque",
    "trapezoidal",
    "waveform",
]
