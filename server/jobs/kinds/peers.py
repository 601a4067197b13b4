"""``peers``: the drives' own anticogging calibrations beside PTD on the same simulated rig
(``sim.peers.run_peers``): ODrive v0.5.6, moteus and ODrive's auto-anticog learning,
each as its firmware does it, against SIN, TDM and PTD at the campaign's set-points."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Field, model_validator

from ripplelab.sim.peers import PROCEDURES, run_peers
from ripplelab.sim.peers.compare import TORQUES
from ripplelab.sim.rig import F_HZ_MAX, rig_for
from ripplelab.sim.thesis import SPEEDS_HZ

from ..base import JobKind, JobOutput, Page, Progress
from .common import MotorChoice, check_rig_motor, inline_motor, job_motor, no_repeats


class PeersParams(MotorChoice):
    speeds_hz: list[Annotated[float, Field(ge=0.1, le=float(F_HZ_MAX))]] = Field(
        list(SPEEDS_HZ), min_length=1, max_length=12, description="Speeds compared at (Hz)."
    )
    torques: list[Annotated[float, Field(gt=0.0, le=5.0)]] = Field(
        list(TORQUES), min_length=1, max_length=12, description="Set-points compared at (Nm)."
    )
    revs: int = Field(2, ge=1, le=10, description="Logged revolutions per set-point.")

    @model_validator(mode="after")
    def settings_ok(self):
        """What the rig would refuse, refused at submission (422, no row)."""
        no_repeats(self, ("speeds_hz", "torques"))
        if self.motor_id is None:
            check(self.model_dump(), "motor", inline_motor(self.motor))
        return self


def check(params, name: str, motor) -> None:
    """ValueError naming the field when the rig cannot run the comparison on ``motor``:
    the set-points as a campaign's (``sim.rig.limits``), the PTD's calibration included."""
    check_rig_motor(
        motor,
        motor_field=name,
        speeds_hz=params["speeds_hz"],
        torques=params["torques"],
        speed_field="speeds_hz",
        torque_field="torques",
        campaign=True,
    )


def run_peers_job(params: dict[str, Any], progress: Progress) -> JobOutput:
    """``sim.peers.run_peers``: each procedure's calibration on the rig, then each
    compensation at every set-point."""
    motor = job_motor(params)
    res = run_peers(
        motor,
        rig_for(motor),
        speeds_hz=params["speeds_hz"],
        torques=params["torques"],
        revs=params["revs"],
        seed=params["seed"],
        parallel=False,  # one pool worker, one core
        progress=lambda f, m: progress(0.98 * f, m),
    )
    metrics: dict[str, float] = {"wall_s": float(res.wall_s)}
    for k, name in enumerate(PROCEDURES):
        metrics[f"{name}_true_pct"] = float(res.true_pct[k].mean())
        metrics[f"{name}_measured_pct"] = float(res.measured_pct[k].mean())
    for key, v in res.versus_cogging.items():
        metrics[f"{key}_table_correlation"] = float(v["correlation"])
        metrics[f"{key}_table_rms_error_pct"] = float(v["rms_error_pct"])
    for key, c in res.costs.items():
        metrics[f"{key}_calibration_sim_s"] = float(c.sim_s)
    return JobOutput(metrics=metrics, arrays=res.arrays(), summary=res.to_dict())


def disk_bytes(params: dict[str, Any], inputs: dict[str, int]) -> int:
    """The most bytes the comparison's artifacts take: the true cogging and four tables
    per encoder state, two grids of the set-points per procedure, and the summary (its
    rows, moteus's passes and int8 table). Measured: 246 kB at the defaults on the cdu
    motor (bound 284 kB), 348 kB at 12 speeds x 12 set-points (bound 447 kB)."""
    n = inputs["n_enc"]
    ops = len(params["speeds_hz"]) * len(params["torques"])
    return 8 * 5 * n + 2 * 8 * len(PROCEDURES) * ops + 200 * len(PROCEDURES) * ops + 65536


KIND = JobKind(
    name="peers",
    title="Drives' calibrations beside PTD",
    params=PeersParams,
    run=run_peers_job,
    description="ODrive v0.5.6 anticogging, moteus's cogging compensation and ODrive's "
    "on-line auto-anticog learning, each run on the simulated rig as its firmware does it, "
    "against SIN, TDM and PTD at the campaign's set-points: true and measured pulsating "
    "torque, the learnt tables against the true cogging, and each calibration's cost.",
    motor_params=("motor_id",),
    motor_check=check,
    page=Page(name="peers", title="Peers"),
    figures="ripplelab.figures.peers:job_figures",
    disk_bytes=disk_bytes,
)
