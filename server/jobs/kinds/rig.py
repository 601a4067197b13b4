"""``rig``: one operating point on the simulated test rig (``sim.rig``, §6.5)."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import Field

from sim.methods import METHODS
from sim.rig import F_HZ_MAX, OperatingPoint, cdu_rig, run_method
from sim.spec import motor_from_spec

from ..base import JobKind, JobOutput, Progress
from .common import MotorChoice, MotorDescription, job_motor, motor_spec

MethodName = Literal[tuple(METHODS)]  # type: ignore[valid-type]

LOGS = ("t", "omega", "tau_meas", "tau_true", "i_ref", "i_fb", "i_true", "duty", "v")
"""The position-based logs of a :class:`sim.rig.RigRun` stored as ``.npy`` artifacts."""


class RigParams(MotorChoice):
    estimate: MotorDescription | None = Field(None, description="Controller's estimate.")
    method: MethodName = Field(description="PRCW method.")
    star: bool = False
    tau_ref: float = Field(ge=-20.0, le=20.0, description="Torque set-point (Nm).")
    f_hz: float = Field(gt=0.0, le=float(F_HZ_MAX), description="Speed (Hz).")
    revs: int = Field(2, ge=1, le=50, description="Logged revolutions.")
    L: int | None = Field(None, ge=1, le=100)
    N: int | None = Field(None, ge=1, le=100)


def run_rig(params: dict[str, Any], progress: Progress) -> JobOutput:
    """``sim.rig.run_method``: a method's reference on the simulated rig (§6.5)."""
    progress(0.0, "building the motor")
    motor = job_motor(params)
    estimate = motor_from_spec(motor_spec(params["estimate"])) if params["estimate"] else None
    options = {k: params[k] for k in ("L", "N") if params.get(k) is not None}
    progress(
        0.1,
        f"running the rig: {params['method'].upper()}{'*' if params['star'] else ''} at "
        f"{params['tau_ref']:g} Nm, {params['f_hz']:g} Hz, {params['revs']} logged rev(s)",
    )
    run = run_method(
        motor,
        params["method"],
        OperatingPoint(tau_ref=params["tau_ref"], f_hz=params["f_hz"]),
        star=params["star"],
        estimate=estimate,
        revs=params["revs"],
        seed=params["seed"],
        **options,
    )
    progress(0.9, f"storing the logs ({run.n_samples} samples)")
    raw = run.metrics()
    metrics = {
        k: float(v)
        for k, v in raw.items()
        if isinstance(v, int | float | np.number) and not isinstance(v, bool)
    }
    arrays = {n: np.asarray(getattr(run, n)) for n in LOGS}
    return JobOutput(metrics=metrics, arrays=arrays, summary={"metrics": raw})


KIND = JobKind(
    name="rig",
    title="Rig run",
    params=RigParams,
    run=run_rig,
    description="One operating point on the simulated test rig (sim.rig): "
    "position-based logs of measured torque, currents and speed (§6.5).",
    motor_params=("motor_id",),
    motor_encoder_states=cdu_rig().encoder.n_enc,
)
