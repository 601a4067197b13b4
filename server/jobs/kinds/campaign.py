"""``campaign``: chapter 7 on the simulated rig (``sim.campaign``) and the calibration it
yields (§7.4–7.6, fig. 7.23, Tables 7.1, 7.2)."""

from __future__ import annotations

import json
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, model_validator

from ripplelab.sim.campaign import (
    CONFIGURATIONS,
    STAGES,
    CampaignSettings,
    run_campaign,
    stage_tables,
)
from ripplelab.sim.campaign.setup import Configuration
from ripplelab.sim.ptd.calibration_file import calibration_to_dict
from ripplelab.sim.rig import F_HZ_MAX, rig_for
from ripplelab.sim.thesis import SPEEDS_HZ, TORQUES_NM

from ..base import JobKind, JobOutput, Page, Progress, RecordContext
from .common import (
    MotorChoice,
    check_rig_motor,
    decoupled_arrays,
    decoupling_note,
    gain_arrays,
    inline_motor,
    job_motor,
    no_repeats,
    settings_error,
)

ConfigurationName = Literal[tuple(c.name for c in CONFIGURATIONS)]  # type: ignore[valid-type]


def campaign_settings(params: dict[str, Any]) -> CampaignSettings:
    """CampaignSettings from job parameters (ValueError naming the parameter at fault)."""
    try:
        return CampaignSettings(
            speeds_hz=tuple(params["speeds_hz"]),
            torques=tuple(params["torques"]),
            configurations=tuple(params["configurations"]),
            revs=params["revs"],
            seed=params["seed"],
            induced=params["induced"],
            parallel=False,  # one pool worker, one core
        )
    except ValueError as e:
        raise settings_error(e) from None


class CampaignParams(MotorChoice):
    name: str = Field("campaign", min_length=1, max_length=100)
    speeds_hz: list[Annotated[float, Field(ge=0.1, le=float(F_HZ_MAX))]] = Field(
        list(SPEEDS_HZ), min_length=2, max_length=12, description="Speeds (Hz)."
    )
    torques: list[Annotated[float, Field(gt=0.0, le=5.0)]] = Field(
        list(TORQUES_NM), min_length=2, max_length=10, description="Set-points (Nm)."
    )
    configurations: list[ConfigurationName] = Field(
        [c.name for c in CONFIGURATIONS],
        min_length=1,
        max_length=len(CONFIGURATIONS),
        description="Run uncalibrated and calibrated. The PTD decouples the uncalibrated "
        "TDM series (§7.5.2), or without TDM the first PRCW configuration listed; SIN "
        "alone is refused.",
    )
    revs: int = Field(2, ge=1, le=10, description="Logged revolutions per set-point.")
    induced: bool = Field(True, description="Also run Table 7.1's induced-error check.")

    @model_validator(mode="after")
    def settings_ok(self):
        """What the campaign itself would refuse, refused at submission (422, no row)."""
        no_repeats(self)
        campaign_settings({**self.model_dump(), "seed": 0})  # e.g. no PRCW series to decouple
        if self.motor_id is None:  # a stored motor: check_stored_motor
            check(self.model_dump(), "motor", inline_motor(self.motor))
        return self


def check(params, name: str, motor) -> None:
    """ValueError naming the field when the rig cannot run the campaign on ``motor``
    (``sim.rig.limits``): speeds against the torque sensor's resonance (§6.3.2), set-points
    against the brake (§7.3), the encoder against the pole count, the back EMF's triplen
    content against the PTD's view of a common current offset."""
    check_rig_motor(
        motor,
        motor_field=name,
        speeds_hz=params["speeds_hz"],
        torques=params["torques"],
        speed_field="speeds_hz",
        torque_field="torques",
        campaign=True,
    )


def run_campaign_job(params: dict[str, Any], progress: Progress) -> JobOutput:
    """``sim.campaign.run_campaign``: uncalibrated and PTD-calibrated PRCW configurations
    over the operating range (§7.4–7.6, fig. 7.23, Tables 7.1, 7.2)."""
    settings = campaign_settings(params)
    motor = job_motor(params)
    res = run_campaign(
        motor, rig_for(motor), settings=settings, progress=lambda f, m: progress(0.95 * f, m)
    )
    progress(0.96, "building the calibration")
    stage = res.calibrated  # referred to the torque sensor (eqs 5.1-5.3)
    cal = res.calibration()  # true units: divided by epsilon (dynamic sensor)
    metrics: dict[str, float] = {"epsilon": float(res.epsilon), "wall_s": float(res.wall_s)}
    for row in res.table():
        cfg = row["configuration"]
        for k, v in row.items():
            if k != "configuration" and isinstance(v, int | float):
                metrics[f"{cfg}_{k}"] = float(v)
    for name, b in res.bands().items():
        if name != "epsilon" and isinstance(b.get("value"), int | float):
            metrics[name] = float(b["value"])
    # as for an uploaded calibration: metrics and the cogging artifact in the units the
    # calibration file hands on; the row's alpha, beta as eqs 5.1-5.2 define them
    for p, phase in enumerate("abc"):
        metrics[f"alpha_{phase}"] = float(cal.alpha[p])
        metrics[f"beta_{phase}"] = float(cal.beta[p])
    summary = res.to_dict()
    summary["alpha"] = stage.alpha.tolist()
    summary["beta"] = stage.beta.tolist()
    summary["calibration"] = {
        "alpha": cal.alpha.tolist(),
        "beta": cal.beta.tolist(),
        "units": cal.units,
    }
    arrays = {**res.arrays(), "tau_cog": cal.tau_cog, **figure_arrays(res, settings)}
    summary["decoupled_with"] = decoupling_note(settings)
    summary["replay"] = replay_index(res)
    summary["P"] = int(res.P)
    return JobOutput(
        metrics=metrics,
        arrays=arrays,
        files={"calibration.json": json.dumps(calibration_to_dict(cal), allow_nan=False)},
        summary=summary,
    )


REPLAY_PREFIX = "replay_"
"""Artifact names of the runs kept for the 3D replay: ``replay_t.npy``, ..."""


def figure_arrays(res: Any, settings: CampaignSettings) -> dict[str, Any]:
    """What the Calibration and Campaign pages draw beyond ``CampaignResult.arrays()``:
    H1 and its coherence (figs 7.17, 7.18), the decoupled torque per set-point (figs
    7.19, 7.20), the calibrated reference currents of every configuration at every
    set-point (fig. 7.26, phase a, A) and the runs the 3D replay shows."""
    out: dict[str, Any] = {}
    if res.h1 is not None:
        out.update(gain_arrays(res.h1))
    if res.decoupled is not None:
        out.update(decoupled_arrays(res.decouple_tau, res.decoupled))
    cur = []
    for c in res.configurations:
        tabs = stage_tables(
            res.calibrated, Configuration.parse(c), settings.torques, P=res.P, L=settings.L
        )
        cur.append(np.stack([np.asarray(t)[:, 0] for t in tabs]))
    out["currents_phase_a"] = np.stack(cur).astype(np.float32)  # (n_cfg, n_t, n_enc)
    out.update({REPLAY_PREFIX + k: v for k, v in res.replay.items()})
    return out


def replay_index(res: Any) -> dict[str, Any]:
    """The stored replay runs: what each is and how many bytes they take."""
    r = res.replay
    if not r:
        return {"runs": [], "bytes": 0}
    runs = [
        {
            "stage": STAGES[int(s)],
            "configuration": res.configurations[int(k)],
            "tau_ref": float(t),
            "f_hz": float(f),
        }
        for s, k, t, f in zip(r["stage"], r["configuration"], r["tau_ref"], r["f_hz"], strict=True)
    ]
    return {
        "runs": runs,
        "revs": int(r["t"].shape[1]),
        "bytes": int(sum(v.nbytes for v in r.values())),
    }


def record_campaign_calibration(ctx: RecordContext) -> None:
    """A ``Calibration`` row (source ``campaign``) for a succeeded campaign job."""
    from ...models import Calibration  # API process only: workers never load the tables

    summary = ctx.summary or {}
    row = Calibration(
        name=ctx.job.params.get("name") or f"campaign {ctx.job.id}",
        source="campaign",
        job_id=ctx.job.id,
        motor_id=ctx.job.params.get("motor_id"),
        alpha=[float(x) for x in summary.get("alpha", [])],
        beta=[float(x) for x in summary.get("beta", [])],
        epsilon=summary.get("epsilon"),
        metrics={"bands": summary.get("bands", {})},
        cogging_artifact_id=ctx.artifacts["tau_cog.npy"].id,
        file_artifact_id=ctx.artifacts["calibration.json"].id,
    )
    ctx.session.add(row)
    ctx.session.flush()
    for name in ("tau_cog.npy", "calibration.json"):
        a = ctx.artifacts[name]
        a.calibration_id = row.id
        ctx.session.add(a)


def disk_bytes(params: dict[str, Any], inputs: dict[str, int]) -> int:
    """The most bytes a campaign's artifacts take. Per encoder state: the replay's last
    revolution of every run at one speed (both stages, every configuration and set-point:
    five float32 logs, two of them three-phase, 36 bytes), the cogging (float64) and the
    decoupled torque (three float32) of every set-point, the calibrated currents (float32
    per configuration and set-point), the tables (57 bytes) and the calibration file's as
    JSON (at most 26 bytes a number); the grids of metrics and the summary beside them. The
    logged revolutions do not count: only the last is kept. Measured: 13.71 MB at the
    defaults on the cdu motor (bound 14.18), 31.76 MB at 12 speeds x 10 set-points (bound
    32.69), 20.68 MB at 2 speeds x 2 set-points on 16384 states (bound 21.51)."""
    n = inputs["n_enc"]
    S, T, C = len(params["speeds_hz"]), len(params["torques"]), len(params["configurations"])
    runs = 2 * C * T
    per_state = 36 * runs + 20 * S * T + 4 * C * T + 57 + 26 * (3 * T + 4)
    grids = 96 * C * S * T + 672 * C
    return n * per_state + 24 * runs + grids + 32768 + 256 * (runs + C * S * T) + 64 * 128


KIND = JobKind(
    name="campaign",
    title="Chapter 7 campaign",
    params=CampaignParams,
    run=run_campaign_job,
    description="The PRCW configurations uncalibrated and PTD-calibrated over the "
    "operating range on the simulated rig, any motor (fig. 7.23, Tables 7.1, 7.2); makes a "
    "calibration.",
    record=record_campaign_calibration,
    motor_params=("motor_id",),
    motor_check=check,
    page=Page(name="campaign", title="Campaign"),
    figures="ripplelab.figures.campaign:job_figures",
    compare="ripplelab.figures.campaign:compare_item",
    replay="runs",
    disk_bytes=disk_bytes,
)
