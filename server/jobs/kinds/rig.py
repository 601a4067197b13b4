"""``rig``: one operating point on the simulated test rig (``sim.rig``, §6.5)."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import Field, model_validator

from ripplelab.sim.methods import METHODS
from ripplelab.sim.rig import F_HZ_MAX, RIG_FDM_OPTIONS, OperatingPoint, rig_for, run_method
from ripplelab.sim.spec import motor_from_spec

from ...schemas import check_method_options
from ..base import JobKind, JobOutput, Page, Progress
from .common import (
    MotorChoice,
    MotorDescription,
    check_currents,
    check_rig_motor,
    inline_motor,
    job_motor,
    motor_spec,
)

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

    @model_validator(mode="after")
    def rig_can_measure(self):
        """What the rig or the method cannot run with the inline motor, refused at
        submission (a stored motor is checked by :func:`check` in the API process)."""
        check_method_options(self.method, self.L, self.N)
        if self.motor_id is None:
            check(self.model_dump(), "motor", inline_motor(self.motor))
        return self


def method_options(params) -> dict[str, int]:
    """The method options a rig job runs with: ``L``, ``N`` as given, the FDM's ``L``
    defaulting to the rig's 9 (§7.4.2, ``sim.rig.run_method``)."""
    options = {k: params[k] for k in ("L", "N") if params.get(k) is not None}
    return {**RIG_FDM_OPTIONS, **options} if params["method"] == "fdm" else options


def check(params, name: str, motor) -> None:
    """ValueError naming the field when the rig cannot run ``params`` on ``motor``: the
    speed against the torque sensor's resonance (§6.3.2) and the encoder, the set-point
    against the brake (§7.3), the encoder against the pole count; and the method's
    reference current on the estimate (default the motor), as ``POST /waveforms``
    computes it (:class:`~.common.MethodRefusal`)."""
    est = None
    if params.get("estimate"):
        est = inline_motor(params["estimate"])
        if (est.n_enc, est.P) != (motor.n_enc, motor.P):
            raise ValueError(
                f"estimate: {est.n_enc} encoder states and {est.P} pole pairs, the motor "
                f"{motor.n_enc} and {motor.P}: give the estimate the motor's encoder_states "
                "and pole_pairs"
            )
    check_rig_motor(
        motor,
        motor_field=name,
        speeds_hz=[params["f_hz"]],
        torques=[params["tau_ref"]],
        speed_field="f_hz",
        torque_field="tau_ref",
    )
    check_currents(
        motor if est is None else est,
        params["method"],
        [params["tau_ref"]],
        star=params["star"],
        **method_options(params),
    )


def run_rig(params: dict[str, Any], progress: Progress) -> JobOutput:
    """``sim.rig.run_method``: a method's reference on the simulated rig (§6.5)."""
    progress(0.0, "building the motor")
    motor = job_motor(params)
    estimate = motor_from_spec(motor_spec(params["estimate"])) if params["estimate"] else None
    options = method_options(params)
    progress(
        0.1,
        f"running the rig: {params['method'].upper()}{'*' if params['star'] else ''} at "
        f"{params['tau_ref']:g} Nm, {params['f_hz']:g} Hz, {params['revs']} logged rev(s)",
    )
    rig = rig_for(motor)  # an encoder of the motor's states (§6.4.2)
    run = run_method(
        motor,
        params["method"],
        OperatingPoint(tau_ref=params["tau_ref"], f_hz=params["f_hz"]),
        rig,
        star=params["star"],
        estimate=estimate,
        revs=params["revs"],
        seed=params["seed"],
        progress=lambda f, m: progress(0.1 + 0.8 * f, m),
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


def disk_bytes(params: dict[str, Any], inputs: dict[str, int]) -> int:
    """The most bytes a rig run's artifacts take: per logged revolution and encoder state
    five three-phase float64 logs and four single ones (152 bytes), and the summary.
    Measured: 1.25 MB at 2 revolutions on the cdu motor (bound 1.25), 31.13 MB at 50."""
    return 152 * params["revs"] * inputs["n_enc"] + 8192


KIND = JobKind(
    name="rig",
    title="Rig run",
    params=RigParams,
    run=run_rig,
    description="One operating point on the simulated test rig (sim.rig), any motor: "
    "position-based logs of measured torque, currents and speed (§6.5). The rig's encoder "
    "has the motor's table length (Gray code for 2^n states, binary otherwise).",
    motor_params=("motor_id",),
    motor_check=check,
    page=Page(name="run", title="Run"),
    figures="ripplelab.figures.run:job_figures",
    compare="ripplelab.figures.run:compare_item",
    replay="run",
    disk_bytes=disk_bytes,
)
