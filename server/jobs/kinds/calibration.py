"""``calibration``: PTD calibration of an uploaded rig log (``sim.ptd``, chapter 5)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, model_validator

from ripplelab.sim.methods import METHODS
from ripplelab.sim.ptd import RigLog, calibrate_log, read_emf, read_log
from ripplelab.sim.ptd.calibration_file import calibration_to_dict

from ..base import JobKind, JobOutput, Page, Params, Progress, RecordContext
from .common import decoupled_arrays, gain_arrays

MethodName = Literal[tuple(METHODS)]  # type: ignore[valid-type]
MAX_ENCODER_STATES = 65536
"""Largest encoder resolution a calibration job takes (its ``encoder_states`` bound)."""


class CalibrationParams(Params):
    name: str = Field("calibration", min_length=1, max_length=100)
    source: Literal["upload", "campaign"] = "upload"
    log_artifact_id: int = Field(ge=1, le=2**63 - 1, description="Artifact of the log CSV.")
    emf_artifact_id: int = Field(
        ge=1, le=2**63 - 1, description="Artifact of the back EMF (CSV or K.npy)."
    )
    motor_id: int | None = Field(None, ge=1, le=2**63 - 1)
    pole_pairs: int | None = Field(None, ge=1, le=64)
    encoder_states: int | None = Field(None, ge=8, le=MAX_ENCODER_STATES)
    sensor: Literal["auto", "full", "dynamic"] = "auto"
    epsilon: float | None = Field(None, gt=0.0, le=10.0, description="System gain.")
    model: Literal["auto", "shared", "residual"] = "auto"
    method: MethodName = "tdm"
    star: bool = False
    tau_ref: list[Annotated[float, Field(ge=-1e3, le=1e3)]] | None = Field(
        None, min_length=1, max_length=50, description="Set-points (Nm)."
    )

    @model_validator(mode="after")
    def states_fit_the_poles(self):
        """The encoder states, when given with the pole pairs, are divisible by them (the
        message ``sim.ptd.calibrate_log`` would fail with in the worker)."""
        n, P = self.encoder_states, self.pole_pairs
        if n is not None and P is not None and n % P:
            raise ValueError(f"{n} encoder states are not divisible by {P} pole pairs")
        return self


def _artifact(params: dict[str, Any], name: str) -> str:
    """``artifact 12 (emf.csv)``: how a message names an input file (never its path)."""
    return f"artifact {params[name]} ({Path(params['files'][name]).name})"


def read_inputs(params: dict[str, Any]) -> tuple[RigLog, np.ndarray]:
    """The job's log and back EMF from its input artifacts (``params["files"]``).

    Raises
    ------
    ValueError
        Naming the parameter and the artifact (id and file name) that is not a log CSV
        ``run,encoder,i_a,i_b,i_c,torque`` or a back EMF (CSV ``encoder,k_a,k_b,k_c`` or
        an (n, 3) ``.npy``), with the reason; no server path.
    """
    files = params["files"]
    path = files["log_artifact_id"]
    try:
        log = read_log(
            path, encoder_states=params["encoder_states"], encoder_states_option="encoder_states"
        )
    except (ValueError, OSError) as e:
        what = _artifact(params, "log_artifact_id")
        raise ValueError(
            f"log_artifact_id: {what} is not a readable log CSV: {_without(e, path, what)}"
        ) from None
    path = files["emf_artifact_id"]
    what = _artifact(params, "emf_artifact_id")
    try:
        if path.endswith(".npy"):
            K = np.load(path, allow_pickle=False)
            if K.ndim != 2 or K.shape[1] != 3 or K.shape[0] < 8 or K.dtype.kind != "f":
                raise ValueError(f"an (n, 3) float table is needed, got {K.dtype} {K.shape}")
            if not np.all(np.isfinite(K)):
                raise ValueError("NaN or infinite values")
        else:
            K = read_emf(path)
    except (ValueError, OSError, EOFError) as e:
        raise ValueError(
            f"emf_artifact_id: {what} is not a readable back EMF (a CSV encoder,k_a,k_b,k_c "
            f"or an (n, 3) .npy): {_without(e, path, what)}"
        ) from None
    return log, K


def _without(e: Exception, path: str, what: str) -> str:
    """The reason of ``e`` with the file's path (and the reader's own naming of it) left
    out: the message names the artifact instead."""
    msg = str(e)
    for prefix in (f"log {path}", f"back EMF {path}"):
        if msg.startswith(prefix):
            msg = msg[len(prefix) :].lstrip(": ")
    return msg.replace(path, what)


def run_calibration(params: dict[str, Any], progress: Progress) -> JobOutput:
    """``sim.ptd.calibrate_log`` on an uploaded log and back EMF (§5.2–5.4, §7.5)."""
    progress(0.05, "reading the log")
    log, K = read_inputs(params)
    progress(0.3, "decoupling")
    res = calibrate_log(
        log,
        K,
        P=params["pole_pairs"],
        sensor=params["sensor"],
        epsilon=params["epsilon"],
        model=params["model"],
        method=params["method"],
        tau_ref=params["tau_ref"],
        star=params["star"],
    )
    cal = res.calibration
    progress(0.9, "storing the calibration")
    summary = res.summary()
    summary.pop("tau_cog", None)  # an array: stored as tau_cog.npy
    metrics: dict[str, float] = {}
    for k, v in summary.items():
        if isinstance(v, int | float) and not isinstance(v, bool):
            metrics[k] = float(v)
    for p, phase in enumerate("abc"):
        metrics[f"alpha_{phase}"] = float(cal.alpha[p])
        metrics[f"beta_{phase}"] = float(cal.beta[p])
    if res.gain is not None:
        summary.update({f"gain_{k}": v for k, v in res.gain.summary().items()})
    summary["runs"] = list(log.runs)  # labels of the set-points, as the log names them
    # the figures' arrays: per set-point cogging (figs 7.21, 7.22), the decoupled torque
    # (figs 7.19, 7.20) and, for an estimated epsilon, H1 (figs 7.17, 7.18)
    arrays = {
        "tau_cog": cal.tau_cog,
        "I_ref": cal.I_ref,
        "K": cal.K,
        "cogging_runs": res.decoupling.tau_cog_runs,
        **decoupled_arrays(log.tau_meas, res.decoupling),
        **(gain_arrays(res.gain) if res.gain is not None else {}),
    }
    return JobOutput(
        metrics=metrics,
        arrays=arrays,
        files={"calibration.json": json.dumps(calibration_to_dict(cal), allow_nan=False)},
        summary=summary,
    )


def record_calibration(ctx: RecordContext) -> None:
    """A ``Calibration`` row for a succeeded calibration job."""
    from ...models import Calibration  # API process only: workers never load the tables

    params, summary = ctx.job.params, ctx.summary or {}
    row = Calibration(
        name=params.get("name") or "calibration",
        source=params.get("source") or "upload",
        job_id=ctx.job.id,
        motor_id=params.get("motor_id"),
        alpha=[float(x) for x in summary.get("alpha", [])],
        beta=[float(x) for x in summary.get("beta", [])],
        epsilon=summary.get("epsilon"),
        metrics={k: v for k, v in summary.items() if k not in ("alpha", "beta")},
        cogging_artifact_id=ctx.artifacts["tau_cog.npy"].id,
        file_artifact_id=ctx.artifacts["calibration.json"].id,
    )
    ctx.session.add(row)
    ctx.session.flush()
    for a in ctx.artifacts.values():
        a.calibration_id = row.id
        ctx.session.add(a)


MIN_LOG_ROW = 12
"""Fewest bytes of a log row (``r,e,a,b,c,t`` and its newline)."""


def disk_bytes(params: dict[str, Any], inputs: dict[str, int]) -> int:
    """The most bytes a calibration's artifacts take. Per cell of the log's mean tables
    (a run at an encoder state: ``inputs["log_cells"]`` when the API process has read the
    log, else at most one per row of the log's ``inputs["log_artifact_id"]`` bytes) the
    cogging and the decoupled torque (20 bytes); per set-point and state the calibrated
    current as float64 and as the calibration file's JSON (102); per state the tables and
    the gain (145); the summary. Measured with the counted cells: 0.32 MB for 5 runs of
    512 states (bound 0.45), 2.58 MB for 5 of 4096 (3.16), 9.09 MB for 20 of 4096
    (10.66); from the size alone the bound is 5 to 10 times the counted one."""
    cells = inputs.get("log_cells") or inputs.get("log_artifact_id", 0) // MIN_LOG_ROW
    n = params.get("encoder_states") or cells
    setpoint_cells = len(params["tau_ref"]) * n if params.get("tau_ref") else cells
    runs = cells // max(n, 1) + 1
    return 20 * cells + 102 * setpoint_cells + 145 * n + 65536 + 256 * runs


KIND = JobKind(
    name="calibration",
    title="PTD calibration",
    params=CalibrationParams,
    run=run_calibration,
    description="Pulsating torque decoupling of a rig log: alpha, beta, epsilon, "
    "the cogging estimate and the calibrated tables (chapter 5).",
    file_params=("log_artifact_id", "emf_artifact_id"),
    record=record_calibration,
    page=Page(name="calibration", title="Calibration"),
    figures="ripplelab.figures.calibration:job_figures",
    compare="ripplelab.figures.calibration:compare_item",
    disk_bytes=disk_bytes,
)
