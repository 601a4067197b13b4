"""The built-in job kinds: thin adapters from job parameters to ``sim``.

- ``selftest``: seeded noise after a delay; fails or crashes on request (pool tests).
- ``study``: the chapter 4 studies (``sim.studies``).
- ``rig``: one operating point on the simulated rig (``sim.rig``).
- ``calibration``: PTD calibration of an uploaded log (``sim.ptd``).
- ``sensitivity``: ripple against calibration errors (``sim.ptd.sensitivity``).

A kind is registered only when its part of ``sim`` is there.
"""

from __future__ import annotations

import importlib.util
import time
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, create_model, model_validator

from .kinds import JobKind, JobOutput, Params, Progress, RecordContext, register


def _has(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:
        return False


# ----------------------------------------------------------------------------------------
# selftest: exercises the job machinery (seeded noise, optional delay, failure, crash)


class SelftestParams(Params):
    n: int = Field(1000, ge=1, le=1_000_000, description="Samples of seeded noise.")
    duration_s: float = Field(0.0, ge=0.0, le=600.0, description="Time to spend, s.")
    steps: int = Field(10, ge=1, le=10_000, description="Progress reports.")
    fail: bool = Field(False, description="Raise an error at the end.")
    crash: bool = Field(False, description="Kill the worker process (pool recovery test).")


def run_selftest(params: dict[str, Any], progress: Progress) -> JobOutput:
    """Seeded normal noise after ``duration_s`` of reported progress (cancellable)."""
    rng = np.random.default_rng(params["seed"])
    steps, duration = params["steps"], params["duration_s"]
    t0 = time.monotonic()
    for k in range(steps):
        progress(k / steps, f"step {k + 1} of {steps}")
        end = t0 + duration * (k + 1) / steps
        while (left := end - time.monotonic()) > 0:
            time.sleep(min(left, 0.05))
            progress(k / steps, f"step {k + 1} of {steps}")  # checks for a cancel
    if params["crash"]:
        import os

        os._exit(70)
    if params["fail"]:
        raise RuntimeError("selftest: failure requested")
    x = rng.normal(size=params["n"])
    progress(1.0, "done")
    return JobOutput(
        metrics={"mean": float(x.mean()), "std": float(x.std()), "sum": float(x.sum())},
        arrays={"noise": x},
        summary={"n": params["n"], "seed": params["seed"]},
    )


register(
    JobKind(
        name="selftest",
        title="Job machinery self-test",
        params=SelftestParams,
        run=run_selftest,
        description="Seeded noise after an optional delay; can fail or crash on request. "
        "For tests and benchmarks of the pool, not science.",
    )
)


# ----------------------------------------------------------------------------------------
# study: the chapter 4 studies (sim.studies)


def _label(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def _flatten_rows(columns: list[str], rows: list[Any]) -> dict[str, float]:
    """Numeric cells of a study table as ``"<row label>/<column>"`` metrics.

    A study's row starts with its label or x value (``sim.studies.StudyResult``).
    """
    out: dict[str, float] = {}
    for row in rows:
        if not isinstance(row, list | tuple) or not row:
            continue
        label = _label(row[0])
        for col, v in zip(columns[1:], row[1:], strict=False):
            if isinstance(v, bool) or not isinstance(v, int | float | np.number):
                continue
            out[f"{label}/{col}"] = float(v)
    return out


def run_study(params: dict[str, Any], progress: Progress) -> JobOutput:
    """Run one of the chapter 4 studies (``sim.studies.run_study``).

    The table goes to the summary and its cells to metrics; the plotted series become
    ``.npy`` artifacts.
    """
    from sim.studies import run_study as run

    progress(0.0, f"running {params['name']}")
    result = run(params["name"])
    progress(0.9, "storing")
    summary = result.to_dict(series=False)
    metrics = _flatten_rows(list(summary["columns"]), list(summary["rows"]))
    arrays = {}
    for k, v in (result.series or {}).items():
        a = np.asarray(v)
        if a.dtype != object and a.size:
            arrays[str(k)] = a
    return JobOutput(metrics=metrics, arrays=arrays, summary=summary)


def _register_study() -> None:
    if not _has("sim.studies"):
        return
    from sim.studies import STUDIES

    names = tuple(STUDIES)
    if not names:
        return
    study_params = create_model(
        "StudyParams",
        __base__=Params,
        name=(Literal[names], Field(description="The study: " + ", ".join(names))),
    )
    register(
        JobKind(
            name="study",
            title="Chapter 4 study",
            params=study_params,
            run=run_study,
            description="A table or figure of chapter 4 (Table 4.1–4.3, Figs 4.3–4.7).",
        )
    )


_register_study()


# ----------------------------------------------------------------------------------------
# rig: one operating point on the simulated test rig (sim.rig)


def _motor_spec(d: dict[str, Any]) -> dict[str, Any]:
    from ..schemas import MotorFromHarmonics, MotorFromPreset, spec_dict

    model = MotorFromPreset if "preset" in d else MotorFromHarmonics
    return spec_dict(model.model_validate(d))


def _one_motor(p):
    """Either a stored motor (motor_id) or an inline description (motor), not both."""
    if p.motor_id is not None and "motor" in p.model_fields_set:
        raise ValueError("give either motor (a description) or motor_id (a stored motor)")
    return p


def _motor_choice() -> dict[str, Any]:
    """The fields and validator of a kind that runs on a motor: an inline description
    ``motor`` (default the cdu preset) or a stored ``motor_id`` (``motor_params``)."""
    from ..schemas import MotorFromHarmonics, MotorFromPreset

    return {
        "motor": (
            MotorFromHarmonics | MotorFromPreset,
            Field(default_factory=lambda: MotorFromPreset(preset="cdu")),
        ),
        "motor_id": (
            int | None,
            Field(None, ge=1, le=2**63 - 1, description="A stored motor (instead of motor)."),
        ),
        "__validators__": {"one_motor": model_validator(mode="after")(_one_motor)},
    }


def _job_motor(params: dict[str, Any], name: str = "motor"):
    """The job's motor: a stored one (``<name>_id``, tables resolved by the API process)
    or the inline description ``<name>``."""
    from sim.motor import Motor
    from sim.spec import motor_from_spec

    files = params.get("files") or {}
    key = f"{name}_id"
    if params.get(key) is not None:
        return Motor(
            P=int(files[f"{key}.P"]),
            K=np.load(files[f"{key}.K"], allow_pickle=False),
            tau_cog=np.load(files[f"{key}.tau_cog"], allow_pickle=False),
            name=f"motor {params[key]}",
        )
    return motor_from_spec(_motor_spec(params[name]))


def run_rig(params: dict[str, Any], progress: Progress) -> JobOutput:
    """``sim.rig.run_method``: a method's reference on the simulated rig (§6.5)."""
    from sim.rig import OperatingPoint, run_method
    from sim.spec import motor_from_spec

    progress(0.0, "building the motor")
    motor = _job_motor(params)
    estimate = motor_from_spec(_motor_spec(params["estimate"])) if params["estimate"] else None
    options = {k: params[k] for k in ("L", "N") if params.get(k) is not None}
    progress(0.1, "running the rig")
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
    progress(0.9, "storing the logs")
    raw = run.metrics()
    metrics = {
        k: float(v)
        for k, v in raw.items()
        if isinstance(v, int | float | np.number) and not isinstance(v, bool)
    }
    names = ("t", "omega", "tau_meas", "tau_true", "i_ref", "i_fb", "i_true", "duty", "v")
    arrays = {n: np.asarray(getattr(run, n)) for n in names if hasattr(run, n)}
    return JobOutput(metrics=metrics, arrays=arrays, summary={"metrics": raw})


def _register_rig() -> None:
    if not _has("sim.rig"):
        return
    import sim.rig as rig_run

    if not all(hasattr(rig_run, n) for n in ("run_method", "OperatingPoint", "F_HZ_MAX")):
        return
    from sim.methods import METHODS

    from ..schemas import MotorFromHarmonics, MotorFromPreset

    motor_type = MotorFromHarmonics | MotorFromPreset
    rig_params = create_model(
        "RigParams",
        __base__=Params,
        **_motor_choice(),
        estimate=(motor_type | None, Field(None, description="Controller's estimate.")),
        method=(Literal[tuple(METHODS)], Field(description="PRCW method.")),
        star=(bool, False),
        tau_ref=(float, Field(ge=-20.0, le=20.0, description="Torque set-point (Nm).")),
        f_hz=(float, Field(gt=0.0, le=float(rig_run.F_HZ_MAX), description="Speed (Hz).")),
        revs=(int, Field(2, ge=1, le=50, description="Logged revolutions.")),
        L=(int | None, Field(None, ge=1, le=100)),
        N=(int | None, Field(None, ge=1, le=100)),
    )
    register(
        JobKind(
            name="rig",
            title="Rig run",
            params=rig_params,
            run=run_rig,
            description="One operating point on the simulated test rig (sim.rig): "
            "position-based logs of measured torque, currents and speed (§6.5).",
            motor_params=("motor_id",),
            motor_encoder_states=rig_run.cdu_rig().encoder.n_enc,
        )
    )


_register_rig()


# ----------------------------------------------------------------------------------------
# calibration: PTD calibration of uploaded rig logs (sim.ptd)


def run_calibration(params: dict[str, Any], progress: Progress) -> JobOutput:
    """``sim.ptd.calibrate_log`` on an uploaded log and back EMF (§5.2–5.4, §7.5)."""
    import json

    from sim.ptd import calibrate_log, read_emf, read_log
    from sim.ptd.export import calibration_to_dict

    files = params["files"]
    progress(0.05, "reading the log")
    log = read_log(files["log_artifact_id"], encoder_states=params["encoder_states"])
    emf = files["emf_artifact_id"]
    K = np.load(emf, allow_pickle=False) if emf.endswith(".npy") else read_emf(emf)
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
    return JobOutput(
        metrics=metrics,
        arrays={"tau_cog": cal.tau_cog, "I_ref": cal.I_ref, "K": cal.K},
        files={"calibration.json": json.dumps(calibration_to_dict(cal), allow_nan=False)},
        summary=summary,
    )


def record_calibration(ctx: RecordContext) -> None:
    """A ``Calibration`` row for a succeeded calibration job."""
    from ..models import Calibration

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


def _register_calibration() -> None:
    if not _has("sim.ptd"):
        return
    import sim.ptd as ptd

    if not all(hasattr(ptd, n) for n in ("calibrate_log", "read_log", "read_emf")):
        return
    from sim.methods import METHODS

    calibration_params = create_model(
        "CalibrationParams",
        __base__=Params,
        name=(str, Field("calibration", min_length=1, max_length=100)),
        source=(Literal["upload", "campaign"], "upload"),
        log_artifact_id=(int, Field(ge=1, le=2**63 - 1, description="Artifact of the log CSV.")),
        emf_artifact_id=(
            int,
            Field(ge=1, le=2**63 - 1, description="Artifact of the back EMF (CSV or K.npy)."),
        ),
        motor_id=(int | None, Field(None, ge=1, le=2**63 - 1)),
        pole_pairs=(int | None, Field(None, ge=1, le=64)),
        encoder_states=(int | None, Field(None, ge=8, le=65536)),
        sensor=(Literal["auto", "full", "dynamic"], "auto"),
        epsilon=(float | None, Field(None, gt=0.0, le=10.0, description="System gain.")),
        model=(Literal["auto", "shared", "residual"], "auto"),
        method=(Literal[tuple(METHODS)], "tdm"),
        star=(bool, False),
        tau_ref=(
            list[Annotated[float, Field(ge=-1e3, le=1e3)]] | None,
            Field(None, min_length=1, max_length=50, description="Set-points (Nm)."),
        ),
    )
    register(
        JobKind(
            name="calibration",
            title="PTD calibration",
            params=calibration_params,
            run=run_calibration,
            description="Pulsating torque decoupling of a rig log: alpha, beta, epsilon, "
            "the cogging estimate and the calibrated tables (chapter 5).",
            file_params=("log_artifact_id", "emf_artifact_id"),
            record=record_calibration,
        )
    )


_register_calibration()


# ----------------------------------------------------------------------------------------
# sensitivity: ripple against calibration errors (sim.ptd.sensitivity)


def run_sensitivity(params: dict[str, Any], progress: Progress) -> JobOutput:
    """``sim.ptd.sensitivity``: ripple against alpha, beta, cogging and epsilon errors
    (§5.5, figs 7.28–7.31, appendix C.1)."""
    from sim.ptd import sensitivity

    progress(0.0, "building the motor")
    motor = _job_motor(params)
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


def _register_sensitivity() -> None:
    if not _has("sim.ptd"):
        return
    import sim.ptd as ptd

    if not hasattr(ptd, "sensitivity"):
        return
    from sim.methods import METHODS

    sensitivity_params = create_model(
        "SensitivityParams",
        __base__=Params,
        **_motor_choice(),
        method=(Literal[tuple(METHODS)], "tdm"),
        star=(bool, False),
        tau_ref=(
            list[Annotated[float, Field(gt=0.0, le=1e3)]],
            Field([1.0, 2.0, 3.0, 4.0, 5.0], min_length=1, max_length=50),
        ),
        threshold_pct=(float, Field(1.0, gt=0.0, le=100.0)),
        n_points=(int, Field(161, ge=3, le=2001)),
        grid_points=(int, Field(25, ge=3, le=201)),
        grids=(bool, True),
    )
    register(
        JobKind(
            name="sensitivity",
            title="Calibration sensitivity sweep",
            params=sensitivity_params,
            run=run_sensitivity,
            description="RMS pulsating torque against errors in alpha, beta, the cogging "
            "estimate and epsilon, with the tolerance bands (§5.5, appendix C.1).",
            motor_params=("motor_id",),
        )
    )


_register_sensitivity()


# ----------------------------------------------------------------------------------------
# campaign: chapter 7 on the simulated rig (sim.campaign), and the calibration it yields


def run_campaign_job(params: dict[str, Any], progress: Progress) -> JobOutput:
    """``sim.campaign.run_campaign``: uncalibrated and PTD-calibrated PRCW configurations
    over the operating range (§7.4–7.6, fig. 7.23, Tables 7.1, 7.2)."""
    import json

    from sim.campaign import run_campaign
    from sim.ptd import build_calibration
    from sim.ptd.export import calibration_to_dict

    settings = _campaign_settings(params)
    res = run_campaign(settings=settings, progress=lambda f, m: progress(0.95 * f, m))
    progress(0.96, "building the calibration")
    stage = res.calibrated  # referred to the torque sensor (eqs 5.1-5.3)
    cal = build_calibration(  # true units: divided by epsilon (dynamic sensor)
        K=stage.K,
        P=res.P,
        alpha=stage.alpha,
        beta=stage.beta,
        tau_cog=stage.tau_cog,
        method="tdm",
        tau_ref=settings.torques,
        sensor="dynamic",
        epsilon=res.epsilon,
    )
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
    return JobOutput(
        metrics=metrics,
        arrays={**res.arrays(), "tau_cog": cal.tau_cog},
        files={"calibration.json": json.dumps(calibration_to_dict(cal), allow_nan=False)},
        summary=summary,
    )


def _campaign_settings(params: dict[str, Any]):
    """CampaignSettings from job parameters (ValueError naming what is wrong)."""
    from sim.campaign import CampaignSettings

    return CampaignSettings(
        speeds_hz=tuple(params["speeds_hz"]),
        torques=tuple(params["torques"]),
        configurations=tuple(params["configurations"]),
        revs=params["revs"],
        seed=params["seed"],
        induced=params["induced"],
        parallel=False,  # one pool worker, one core
    )


def record_campaign_calibration(ctx: RecordContext) -> None:
    """A ``Calibration`` row (source ``campaign``) for a succeeded campaign job."""
    from ..models import Calibration

    summary = ctx.summary or {}
    row = Calibration(
        name=ctx.job.params.get("name") or f"campaign {ctx.job.id}",
        source="campaign",
        job_id=ctx.job.id,
        alpha=[float(x) for x in summary.get("alpha", [])],
        beta=[float(x) for x in summary.get("beta", [])],
        epsilon=summary.get("epsilon"),
        metrics={"bands": (ctx.summary or {}).get("bands", {})},
        cogging_artifact_id=ctx.artifacts["tau_cog.npy"].id,
        file_artifact_id=ctx.artifacts["calibration.json"].id,
    )
    ctx.session.add(row)
    ctx.session.flush()
    for name in ("tau_cog.npy", "calibration.json"):
        a = ctx.artifacts[name]
        a.calibration_id = row.id
        ctx.session.add(a)


def _no_repeats(p, names=("speeds_hz", "torques", "configurations")) -> None:
    for name in names:
        v = getattr(p, name)
        if len(set(v)) != len(v):
            raise ValueError(f"{name}: values repeat: {v}")


def _check_campaign(p):
    """What the campaign itself would refuse, refused at submission (422, no row)."""
    from sim.rig import cdu_rig

    _no_repeats(p)
    _campaign_settings({**p.model_dump(), "seed": 0})  # e.g. no TDM series to decouple
    rig = cdu_rig()
    for f in p.speeds_hz:
        if max(p.torques) > rig.max_torque(f):
            raise ValueError(
                f"torques: {max(p.torques)} Nm at {f} Hz is beyond the brake's "
                f"{rig.max_torque(f):.2f} Nm (§7.3)"
            )
    return p


def _register_campaign() -> None:
    if not (_has("sim.campaign") and _has("sim.ptd")):
        return
    from sim.campaign import CONFIGURATIONS, SPEEDS_HZ, TORQUES_NM
    from sim.rig import F_HZ_MAX

    labels = tuple(c.name for c in CONFIGURATIONS)
    campaign_params = create_model(
        "CampaignParams",
        __base__=Params,
        name=(str, Field("campaign", min_length=1, max_length=100)),
        speeds_hz=(
            list[Annotated[float, Field(ge=0.1, le=float(F_HZ_MAX))]],
            Field(list(SPEEDS_HZ), min_length=2, max_length=12, description="Speeds (Hz)."),
        ),
        torques=(
            list[Annotated[float, Field(gt=0.0, le=5.0)]],
            Field(list(TORQUES_NM), min_length=2, max_length=10, description="Set-points (Nm)."),
        ),
        configurations=(
            list[Literal[labels]],
            Field(list(labels), min_length=1, max_length=len(labels)),
        ),
        revs=(int, Field(2, ge=1, le=10, description="Logged revolutions per set-point.")),
        induced=(bool, Field(True, description="Also run Table 7.1's induced-error check.")),
        __validators__={"settings_ok": model_validator(mode="after")(_check_campaign)},
    )
    register(
        JobKind(
            name="campaign",
            title="Chapter 7 campaign",
            params=campaign_params,
            run=run_campaign_job,
            description="The PRCW configurations uncalibrated and PTD-calibrated over the "
            "operating range on the simulated rig (fig. 7.23, Tables 7.1, 7.2); makes a "
            "calibration.",
            record=record_campaign_calibration,
        )
    )


_register_campaign()


# ----------------------------------------------------------------------------------------
# tolerance: the campaign on rigs whose current chains are drawn within their datasheets


def run_tolerance_job(params: dict[str, Any], progress: Progress) -> JobOutput:
    """``sim.campaign.tolerance_study``: a reduced campaign on rigs whose current chains are
    drawn within their parts' datasheet limits (§7.4.1), and where the thesis's bands sit
    in the distribution."""
    from sim.campaign import tolerance_study

    settings = _tolerance_settings(params)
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
    return JobOutput(metrics=metrics, arrays=arrays, summary=st.to_dict())


def _tolerance_settings(params: dict[str, Any]):
    """The study's CampaignSettings from job parameters (ValueError naming what is wrong)."""
    from sim.campaign import study_settings

    return study_settings(
        speeds_hz=tuple(params["speeds_hz"]),
        torques=tuple(params["torques"]),
        configurations=tuple(params["configurations"]),
        revs=params["revs"],
        parallel=False,  # one pool worker, one core
    )


def _check_tolerance(p):
    """What the study would refuse, refused at submission (422, no row)."""
    _no_repeats(p)
    _tolerance_settings(p.model_dump())
    return p


def _register_tolerance() -> None:
    if not (_has("sim.campaign") and _has("sim.rig")):
        return
    import sim.campaign as campaign

    if not hasattr(campaign, "tolerance_study"):
        return
    from sim.campaign import CONFIGURATIONS
    from sim.campaign.tolerance import STUDY_SEED

    labels = tuple(c.name for c in CONFIGURATIONS)
    tolerance_params = create_model(
        "ToleranceParams",
        __base__=Params,
        draws=(int, Field(50, ge=1, le=1000, description="Rigs drawn.")),
        speeds_hz=(
            list[Annotated[float, Field(ge=0.5, le=1.0)]],
            Field([0.5, 1.0], min_length=2, max_length=6, description="Speeds (Hz)."),
        ),
        torques=(
            list[Annotated[float, Field(ge=1.0, le=5.0)]],
            Field([1.0, 3.0, 5.0], min_length=2, max_length=5, description="Set-points (Nm)."),
        ),
        configurations=(
            list[Literal[labels]],
            Field(["SIN", "TDM", "TDM*"], min_length=1, max_length=len(labels)),
        ),
        revs=(int, Field(2, ge=1, le=5, description="Logged revolutions per set-point.")),
        __validators__={"settings_ok": model_validator(mode="after")(_check_tolerance)},
    )
    register(
        JobKind(
            name="tolerance",
            title="Campaign over part tolerances",
            params=tolerance_params,
            run=run_tolerance_job,
            description="A reduced campaign on rigs whose current chains (LEM, divider, F2812 "
            "ADC) are drawn within their datasheet limits: percentiles of the uncalibrated and "
            f"calibrated ripple and the share of rigs in the thesis's bands (seed {STUDY_SEED} "
            "and 200 draws chose the default rig).",
        )
    )


_register_tolerance()
