"""``online``: on-line PTD with an observer (``sim.online.run_online``, beyond the thesis,
§9.1.3): from the uncalibrated rig, the tables rebuilt while the motor runs a torque
profile, against batch PTD and the drive's own on-line learning."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from ripplelab.sim.online import OBSERVERS, PROFILES, OnlineSettings, run_online
from ripplelab.sim.online.run import STEP_ORDER
from ripplelab.sim.rig import F_HZ_MAX, rig_for

from ..base import JobKind, JobOutput, Page, Progress
from .common import MotorChoice, check_rig_motor, inline_motor, job_motor, no_repeats

ObserverName = Literal[OBSERVERS]  # type: ignore[valid-type]
ProfileName = Literal[PROFILES]  # type: ignore[valid-type]


def online_settings(params: dict[str, Any]) -> OnlineSettings:
    """The run's settings from job parameters (ValueError naming what is wrong)."""
    return OnlineSettings(
        observer=params["observer"],
        revs=params["revs"],
        speed_hz=params["speed_hz"],
        profile=params["profile"],
        torques=tuple(params["torques"]),
        step_revs=params["step_revs"],
        update_every=params["update_every"],
        forgetting=params["forgetting"],
        temperature_rise=params["temperature_rise"],
        speed_study=params["speed_study"],
        dynamic_study=params["dynamic_study"],
        seed=params.get("seed", 0),
        parallel=False,  # one pool worker, one core
    )


class OnlineParams(MotorChoice):
    observer: ObserverName = Field(
        "sensor",
        description="The torque sensor through its identified dynamics, or the "
        "encoder alone (a disturbance observer on the shaft's model).",
    )
    revs: int = Field(40, ge=2, le=400, description="Revolutions of the run.")
    speed_hz: float = Field(1.0, ge=0.1, le=float(F_HZ_MAX), description="Speed (Hz).")
    profile: ProfileName = Field(
        "steps",
        description="steps: each set-point in turn for step_revs revolutions; "
        "constant: the middle set-point throughout.",
    )
    torques: list[Annotated[float, Field(gt=0.0, le=5.0)]] = Field(
        list(STEP_ORDER), min_length=1, max_length=10, description="Set-points (Nm)."
    )
    step_revs: int = Field(2, ge=1, le=50, description="Revolutions at each set-point.")
    update_every: int = Field(4, ge=1, le=100, description="N: revolutions between rebuilds.")
    forgetting: float = Field(0.95, gt=0.0, le=1.0, description="Forgetting per revolution.")
    temperature_rise: float = Field(
        0.0, ge=0.0, le=150.0, description="Kelvin the motor warms over the run."
    )
    speed_study: bool = Field(
        True,
        description="Also run the final and batch tables from 1 to 19 Hz at 3 Nm "
        "(the torque sensor's mode, §9.1.2).",
    )
    dynamic_study: bool = Field(
        True,
        description="Also run them through a torque step and a 0.5 s ramp between the "
        "lowest and highest set-point (§9.1.2).",
    )

    @model_validator(mode="after")
    def settings_ok(self):
        """What the rig would refuse, refused at submission (422, no row)."""
        no_repeats(self, ("torques",))
        online_settings({**self.model_dump(), "seed": 0})
        if self.motor_id is None:
            check(self.model_dump(), "motor", inline_motor(self.motor))
        return self


def check(params, name: str, motor) -> None:
    """ValueError naming the field when the rig cannot run the profile on ``motor``: its
    set-points at its speed, and the campaign's range its preparation runs."""
    check_rig_motor(
        motor,
        motor_field=name,
        speeds_hz=[params["speed_hz"]],
        torques=params["torques"],
        speed_field="speed_hz",
        torque_field="torques",
        campaign=True,
    )


def run_online_job(params: dict[str, Any], progress: Progress) -> JobOutput:
    """``sim.online.run_online``: on-line PTD from the uncalibrated rig."""
    motor = job_motor(params)
    res = run_online(
        motor, rig_for(motor), online_settings(params), progress=lambda f, m: progress(0.98 * f, m)
    )
    metrics: dict[str, float] = {"wall_s": float(res.wall_s)}
    for name in ("final_pct", "batch_pct", "peer_pct", "uncalibrated_pct"):
        d = getattr(res, name)
        metrics[f"{name[:-4]}_mean_pct"] = float(sum(d.values()) / len(d))
    metrics["reached_rev"] = float("nan") if res.reached_rev is None else float(res.reached_rev)
    share = res.cost.get("update_share")
    if share is not None:
        metrics["update_share"] = float(share)
    return JobOutput(metrics=metrics, arrays=res.arrays(), summary=res.to_dict())


def disk_bytes(params: dict[str, Any], inputs: dict[str, int]) -> int:
    """The most bytes the run's artifacts take: two tables per encoder state, a dozen
    numbers per revolution in the arrays and about 500 bytes of each in the summary, the
    updates' rows per set-point. Measured: 88 kB at the defaults on the cdu motor (bound
    163 kB), 276 kB at 400 revolutions over 10 set-points (bound 531 kB)."""
    n = inputs["n_enc"]
    revs = params["revs"]
    return 16 * n + 600 * revs + 40 * revs * len(params["torques"]) + 65536


KIND = JobKind(
    name="online",
    title="On-line PTD",
    params=OnlineParams,
    run=run_online_job,
    description="PTD on-line with an observer (the torque sensor, or the encoder alone), "
    "from the uncalibrated rig: the tables rebuilt every N revolutions while the motor runs "
    "a torque profile, optionally warming; the ripple and the estimates against "
    "revolutions, beside batch PTD and the drive's own on-line learning (§9.1.3).",
    motor_params=("motor_id",),
    motor_check=check,
    page=Page(name="online", title="On-line"),
    figures="ripplelab.figures.online:job_figures",
    disk_bytes=disk_bytes,
)
