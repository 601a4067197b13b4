"""A PTD calibration of the cdu motor, made the way a user makes one: a noisy rig log of
TDM tables at 1–5 Nm on a plant with Table 7.1's current errors, read back and decoupled
(§7.5.2). Its cogging estimate ``tau_cog*`` is what the firmware exports carry."""

from __future__ import annotations

import functools
import tempfile
from pathlib import Path

import numpy as np
from ptd_helpers import log_rows

from ripplelab.sim.methods import reference_current
from ripplelab.sim.motor import cdu_motor
from ripplelab.sim.ptd import CurrentScaling, calibrate_log, measured_torque
from ripplelab.sim.ptd.logs import read_log, write_emf, write_log

TABLE71 = CurrentScaling(alpha=[0.8, 1.118, 1.118], beta=[1.0, -0.5, -0.5])
SETPOINTS = (1.0, 2.0, 3.0, 4.0, 5.0)
N_REV = 4


def write_cdu_log(directory: Path, *, seed: int = 11) -> tuple[Path, Path]:
    """The rig log and back-EMF CSVs of the cdu motor (0.01 Nm sensor noise, 4 revs)."""
    motor = cdu_motor()
    I = np.stack([reference_current(motor.with_cogging(None), "tdm", t) for t in SETPOINTS])
    T = measured_torque(
        motor,
        TABLE71,
        I,
        sensor="full",
        n_rev=N_REV,
        noise_rms=0.01,
        rng=np.random.default_rng(seed),
        revolutions=True,
    )
    I_revs = np.repeat(I[:, None], N_REV, axis=1)
    labels = [f"{t:g}Nm" for t in SETPOINTS]
    write_log(directory / "log.csv", log_rows(I_revs, T, labels))
    write_emf(directory / "emf.csv", motor.K)
    return directory / "log.csv", directory / "emf.csv"


@functools.cache
def cdu_calibration():
    """(calibration, true motor) of the cdu rig log, calibrated once per session."""
    with tempfile.TemporaryDirectory() as tmp:
        log, _ = write_cdu_log(Path(tmp))
        motor = cdu_motor()
        cal = calibrate_log(read_log(log), motor.K).calibration
    return cal, motor
