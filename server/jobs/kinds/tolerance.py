"""``tolerance``: the campaign on rigs whose current chains are drawn within their parts'
datasheet limits (``sim.campaign.tolerance_study``, §7.4.1)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from ripplelab.sim.campaign import CONFIGURATIONS, CampaignSettings, study_settings, tolerance_study
from ripplelab.sim.campaign.tolerance import STUDY_SEED

from ..base import JobKind, JobOutput, Progress
from . import campaign
from .common import FiniteParams, decoupling_note, no_repeats, settings_error

ConfigurationName = Literal[tuple(c.name for c in CONFIGURATIONS)]  # type: ignore[valid-type]


def tolerance_settings(params: dict[str, Any]) -> CampaignSettings:
    """The study's CampaignSettings from job parameters (ValueError naming the parameter
    at fault)."""
    try:
        return study_settings(
            speeds_hz=tuple(params["speeds_hz"]),
            torques=tuple(params["torques"]),
            configurations=tuple(params["configurations"]),
            revs=params["revs"],
            parallel=False,  # one pool worker, one core
        )
    except ValueError as e:
        raise settings_error(e) from None


class ToleranceParams(FiniteParams):
    draws: int = Field(50, ge=1, le=1000, description="Rigs drawn.")
    speeds_hz: list[Annotated[float, Field(ge=0.5, le=1.0)]] = Field(
        [0.5, 1.0], min_length=2, max_length=6, description="Speeds (Hz)."
    )
    torques: list[Annotated[float, Field(ge=1.0, le=5.0)]] = Field(
        [1.0, 3.0, 5.0], min_length=2, max_length=5, description="Set-points (Nm)."
    )
    configurations: list[ConfigurationName] = Field(
        ["SIN", "TDM", "TDM*"],
        min_length=1,
        max_length=len(CONFIGURATIONS),
        description="Run on every rig. The PTD decouples the uncalibrated TDM series "
        "(§7.5.2), or without TDM the first PRCW configuration listed; SIN alone is refused.",
    )
    revs: int = Field(2, ge=1, le=5, description="Logged revolutions per set-point.")

    @model_validator(mode="after")
    def settings_ok(self):
        """What the study would refuse, refused at submission (422, no row)."""
        no_repeats(self)
        tolerance_settings(self.model_dump())
        return self


def run_tolerance_job(params: dict[str, Any], progress: Progress) -> JobOutput:
    """``sim.campaign.tolerance_study``: a reduced campaign on rigs whose current chains are
    drawn within their parts' datasheet limits (§7.4.1), and where the thesis's bands sit
    in the distribution."""
    settings = tolerance_settings(params)
    st = tolerance_study(
        params["draws"],
        seed=params["seed"],
        settings=settings,
        progress=lambda f, m: progress(0.98 * f, m),
    )
    s = st.summary()
    metrics: dict[str, float] = {"median_draw": float(s["median_draw"])}
    for stage in ("uncalibrated_pct", "calibrated_pct"):
        for c, p in s[stage].items():
            for q, v in p.items():
                metrics[f"{c}_{stage[:-4]}_{q}_pct"] = float(v)
    for k in ("epsilon", "beta_common_A", "beta_differential_A"):
        for q, v in s[k].items():
            metrics[f"{k}_{q}"] = float(v)
    for k, v in s["share_in_thesis_band"].items():
        metrics[f"share_{k}"] = float(v)
    arrays = {
        "uncalibrated_pct": st.uncalibrated_pct,
        "calibrated_pct": st.calibrated_pct,
        "epsilon": st.epsilon,
        "beta_common_A": st.beta_common_A,
        "beta_differential_A": st.beta_differential_A,
    }
    summary = {**st.to_dict(), "decoupled_with": decoupling_note(settings)}
    return JobOutput(metrics=metrics, arrays=arrays, summary=summary)


def disk_bytes(params: dict[str, Any], inputs: dict[str, int]) -> int:
    """The most bytes the study's artifacts take: per rig drawn its ripple per
    configuration, uncalibrated and calibrated, and three scalars (float64), and its
    lines in the summary (about 100 bytes and 200 a configuration). Measured: 38 kB at
    the defaults (bound 66 kB), 74 kB at 100 draws (bound 114 kB), 7.5 kB at 5 draws of
    every configuration (bound 26 kB)."""
    C = len(params["configurations"])
    return 16384 + 768 + params["draws"] * (24 + 16 * C + 128 + 256 * C)


KIND = JobKind(
    name="tolerance",
    title="Campaign over part tolerances",
    params=ToleranceParams,
    run=run_tolerance_job,
    description="A reduced campaign on rigs whose current chains (LEM, divider, F2812 "
    "ADC) are drawn within their datasheet limits: percentiles of the uncalibrated and "
    f"calibrated ripple and the share of rigs in the thesis's bands (seed {STUDY_SEED} "
    "and 200 draws chose the default rig).",
    page=campaign.KIND.page,
    figures="ripplelab.figures.tolerance:job_figures",
    disk_bytes=disk_bytes,
)
