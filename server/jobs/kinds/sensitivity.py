"""``sensitivity``: ripple against calibration errors (``sim.ptd.sensitivity``, §5.5)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from ripplelab.sim.methods import METHODS
from ripplelab.sim.ptd import ripple_with_errors, sensitivity
from ripplelab.sim.ptd.sensitivity import C1_GRIDS, PARAMETERS

from ..base import JobKind, JobOutput, Page, Progress
from .common import MotorChoice, inline_motor, job_motor, method_computes

MethodName = Literal[tuple(METHODS)]  # type: ignore[valid-type]


class SensitivityParams(MotorChoice):
    method: MethodName = "tdm"
    star: bool = False
    tau_ref: list[Annotated[float, Field(gt=0.0, le=1e3)]] = Field(
        [1.0, 2.0, 3.0, 4.0, 5.0], min_length=1, max_length=50
    )
    threshold_pct: float = Field(1.0, gt=0.0, le=100.0)
    n_points: int = Field(161, ge=3, le=2001)
    grid_points: int = Field(25, ge=3, le=201)
    grids: bool = True

    @model_validator(mode="after")
    def method_runs(self):
        """A method that cannot compute its currents on the inline motor, refused at
        submission (a stored motor is checked by :func:`check` in the API process)."""
        if self.motor_id is None:
            check(self.model_dump(), "motor", inline_motor(self.motor))
        return self


def check(params, name: str, motor) -> None:
    """:class:`~.common.MethodRefusal` when the method cannot compute the currents the
    sweep's model is built from on ``motor`` (``sim.ptd.ripple_with_errors``: the sweep's
    nominal point), with the message ``POST /waveforms`` gives."""
    del name
    method_computes(
        params["method"],
        lambda: ripple_with_errors(
            motor, method=params["method"], star=params["star"], tau_ref=params["tau_ref"]
        ),
    )


def run_sensitivity(params: dict[str, Any], progress: Progress) -> JobOutput:
    """``sim.ptd.sensitivity``: ripple against alpha, beta, cogging and epsilon errors
    (§5.5, figs 7.28–7.31, appendix C.1)."""
    progress(0.0, "building the motor")
    motor = job_motor(params)
    progress(0.1, "sweeping")
    s = sensitivity(
        motor,
        method=params["method"],
        star=params["star"],
        tau_ref=params["tau_ref"],
        threshold_pct=params["threshold_pct"],
        n_points=params["n_points"],
        grid_points=params["grid_points"],
        grids=params["grids"],
    )
    progress(0.9, "storing")
    metrics = {"nominal_pct": s.nominal_pct}
    arrays = {}
    for name, c in s.curves.items():
        arrays[f"{name}_values"] = c.values
        arrays[f"{name}_ripple_pct"] = c.ripple_pct
        if c.band is not None:
            metrics[f"{name}_band_low"], metrics[f"{name}_band_high"] = map(float, c.band)
    for k, g in enumerate(s.grids):
        arrays[f"grid_{k}_ripple_pct"] = g.ripple_pct
    summary = {key: v for key, v in s.summary().items() if key not in ("curves", "grids")}
    summary["grids"] = [
        {"x": g.x, "y": g.y, "fixed": g.fixed, "array": f"grid_{k}_ripple_pct.npy"}
        for k, g in enumerate(s.grids)
    ]
    return JobOutput(metrics=metrics, arrays=arrays, summary=summary)


def disk_bytes(params: dict[str, Any], inputs: dict[str, int]) -> int:
    """The most bytes a sweep's artifacts take: each parameter's values and ripple
    (float64, ``n_points``), fig. C.1's grids (float64, ``grid_points`` squared, three
    fixed values of each of three pairs) and the summary. Measured: 59 kB at the defaults
    (bound 74 kB), 3.04 MB at 2001 points and 201-point grids (bound 3.06 MB)."""
    curves = 2 * len(PARAMETERS) * (8 * params["n_points"] + 128)
    n_grids = sum(len(values) for *_, values in C1_GRIDS) if params["grids"] else 0
    return curves + n_grids * (8 * params["grid_points"] ** 2 + 128) + 16384


KIND = JobKind(
    name="sensitivity",
    title="Calibration sensitivity sweep",
    params=SensitivityParams,
    run=run_sensitivity,
    description="RMS pulsating torque against errors in alpha, beta, the cogging "
    "estimate and epsilon, with the tolerance bands (§5.5, appendix C.1).",
    motor_params=("motor_id",),
    motor_check=check,
    page=Page(name="sensitivity", title="Sensitivity"),
    figures="ripplelab.figures.sensitivity:job_figures",
    disk_bytes=disk_bytes,
)
