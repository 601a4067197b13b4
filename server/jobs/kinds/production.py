"""``production``: a production line of motors, each with its manufacturing spread,
calibrated by PTD from a brief test run and measured before and after
(``sim.campaign.production_study``, §8.2.2)."""

from __future__ import annotations

from typing import Any

from pydantic import Field, model_validator

from ripplelab.sim.campaign import (
    DEFAULT_SEARCH,
    LIMITS_PCT,
    ProductionSettings,
    production_study,
)

from ..base import JobKind, JobOutput, Page, Params, Progress


def production_settings(params: dict[str, Any]) -> ProductionSettings:
    """The study's settings from job parameters (ValueError naming what is wrong)."""
    return ProductionSettings(
        revs=params["revs"],
        setpoints=params["setpoints"],
        seed=params.get("seed", 0),
        parallel=False,  # one pool worker, one core
    )


class ProductionParams(Params):
    motors: int = Field(20, ge=1, le=2000, description="Motors off the line.")
    revs: int = Field(1, ge=1, le=5, description="R: revolutions logged per PTD set-point.")
    setpoints: int = Field(
        3, ge=2, le=5, description="S: torque set-points of the PTD run, evenly over 1-5 Nm."
    )
    search: bool = Field(
        False,
        description="Also search the shortest test (R, S) that keeps 95 % of the motors under "
        "1 % of T_max, over " + ", ".join(f"({r}, {s})" for r, s in DEFAULT_SEARCH) + ".",
    )

    @model_validator(mode="after")
    def settings_ok(self):
        """What the study would refuse, refused at submission (422, no row)."""
        production_settings({**self.model_dump(), "seed": 0})
        return self


def run_production_job(params: dict[str, Any], progress: Progress) -> JobOutput:
    """``sim.campaign.production_study``: the distribution of pulsating torque before and
    after each motor's PTD calibration, and (with ``search``) the shortest test."""
    st = production_study(
        params["motors"],
        production_settings(params),
        search=DEFAULT_SEARCH if params.get("search") else (),
        progress=lambda f, m: progress(0.98 * f, m),
    )
    s = st.summary()
    metrics: dict[str, float] = {"motors": float(st.n), "improved_share": s["improved_share"]}
    for stage in ("before", "after", "before_measured", "after_measured"):
        for q, v in s[stage].items():
            metrics[f"{stage}_{q}" if q.startswith("share") else f"{stage}_{q}_pct"] = float(v)
    metrics["epsilon_p50"] = s["epsilon"]["p50"]
    best = s["shortest_test"]
    if params.get("search"):
        metrics["shortest_test_revs"] = float("nan") if best is None else float(best["revs"])
        metrics["shortest_test_setpoints"] = (
            float("nan") if best is None else float(best["setpoints"])
        )
    return JobOutput(metrics=metrics, arrays=st.arrays(), summary=st.to_dict())


def disk_bytes(params: dict[str, Any], inputs: dict[str, int]) -> int:
    """The most bytes the study's artifacts take: per motor alpha and beta, six scalars
    and the search's ripple (float64), and its share of the summary. Measured: 6.2 kB at
    the defaults (bound 23 kB), 16.7 kB at 60 motors with the search (bound 35 kB)."""
    return 16384 + 320 * params["motors"]


KIND = JobKind(
    name="production",
    title="Production line",
    params=ProductionParams,
    run=run_production_job,
    description="Motors off a production line, each with manufacturing spread (back EMF, "
    "cogging, its drive's current chain, the bench's torque sensor), calibrated by PTD "
    "from a brief test run of R revolutions at S set-points (§8.2.2): the distribution of "
    "pulsating torque before and after, the share of motors under "
    + " and ".join(f"{lim:g} %" for lim in LIMITS_PCT)
    + " of T_max.",
    page=Page(name="production", title="Production"),
    figures="ripplelab.figures.production:job_figures",
    disk_bytes=disk_bytes,
)
