from __future__ import annotations

import tempfile
import uuid
from pathlib import Path
from typing import Annotated, Literal

from fastapi import APIRouter, File, Form, HTTPException, Query, UploadFile
from fastapi.responses import Response

from .. import artifacts, crud
from ..db import writing
from ..deps import EngineDep, ManagerDep, Mutating, SessionDep, SettingsDep
from ..errors import bad_upload, not_found, too_large, unprocessable
from ..jobs.kinds import KINDS
from ..models import (
    Artifact,
    Calibration,
    CalibrationPublic,
    CalibrationsPublic,
    JobPublic,
    Motor,
)
from ._responses import IdPath, errors

router = APIRouter(prefix="/calibrations", tags=["calibrations"], responses=errors(400, 404, 413))

try:  # the export formats of the calibration issue (sim.ptd), when it has landed
    from sim.ptd.export import FORMATS as EXPORT_FORMATS
except ImportError:  # pragma: no cover
    EXPORT_FORMATS = ()

EXPORT_FILES = {
    "currents-csv": ("currents.csv", "text/csv"),
    "currents-h": ("currents.h", "text/plain"),
    "odrive": ("odrive.json", "application/json"),
    "moteus": ("moteus.cfg", "text/plain"),
    "ax8000": ("ax8000.csv", "text/csv"),
}
ExportFormat = Literal[("calibration", *EXPORT_FORMATS)]  # type: ignore[valid-type]


@router.get("", response_model=CalibrationsPublic)
def list_calibrations(
    session: SessionDep,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
) -> CalibrationsPublic:
    rows, count = crud.list_calibrations(session=session, offset=offset, limit=limit)
    return CalibrationsPublic(data=[CalibrationPublic.model_validate(r) for r in rows], count=count)


@router.get("/{calibration_id:int}", response_model=CalibrationPublic)
def get_calibration(calibration_id: IdPath, session: SessionDep) -> CalibrationPublic:
    """alpha, beta (A), epsilon, the cogging estimate (``cogging_artifact_id``) and the
    calibration file (``file_artifact_id``)."""
    c = session.get(Calibration, calibration_id)
    if c is None:
        raise not_found("calibration", calibration_id)
    return CalibrationPublic.model_validate(c)


async def _read_text(f: UploadFile, limit: int, what: str) -> bytes:
    data = await f.read(limit + 1)
    if len(data) > limit:
        raise too_large(what, limit)
    try:
        data.decode("utf-8")
    except UnicodeDecodeError:
        raise bad_upload(f"{what}: the file is not UTF-8 text") from None
    if b"\x00" in data:
        raise bad_upload(f"{what}: the file is binary, expected CSV text")
    return data


@router.post(
    "",
    response_model=JobPublic,
    status_code=202,
    dependencies=Mutating,
    responses=errors(401),
)
async def calibrate_upload(
    settings: SettingsDep,
    engine: EngineDep,
    manager: ManagerDep,
    log: Annotated[UploadFile, File(description="Log CSV run,encoder,i_a,i_b,i_c,torque.")],
    emf: Annotated[
        UploadFile | None, File(description="Back-EMF CSV encoder,k_a,k_b,k_c (V·s/rad).")
    ] = None,
    motor_id: Annotated[int | None, Form(ge=1, le=2**63 - 1)] = None,
    name: Annotated[str, Form(min_length=1, max_length=100)] = "calibration",
    pole_pairs: Annotated[int | None, Form(ge=1, le=64)] = None,
    encoder_states: Annotated[int | None, Form(ge=8, le=65536)] = None,
    sensor: Annotated[Literal["auto", "full", "dynamic"], Form()] = "auto",
    epsilon: Annotated[float | None, Form(gt=0.0, le=10.0)] = None,
    model: Annotated[Literal["auto", "shared", "residual"], Form()] = "auto",
    method: Annotated[Literal["sin", "mcm", "fdm", "tdm", "plm"], Form()] = "tdm",
    star: Annotated[bool, Form()] = False,
    tau_ref: Annotated[list[float] | None, Form(max_length=50)] = None,
) -> JobPublic:
    """PTD calibration of uploaded rig logs (the import format of ``sim.ptd.logs``).

    The files are checked now (400 with the reason when malformed) and stored; the
    decoupling runs as a ``calibration`` job, whose success creates the calibration.
    The back EMF is an uploaded CSV or a stored motor's table (``motor_id``).
    """
    if "calibration" not in KINDS:
        raise HTTPException(status_code=404, detail="PTD calibration is not available")
    if (emf is None) == (motor_id is None):
        raise unprocessable("give exactly one of emf (a CSV) and motor_id", ("body", "emf"))
    if tau_ref is not None and not all(abs(t) <= 1e3 for t in tau_ref):
        raise unprocessable("set-points must be within ±1000 Nm", ("body", "tau_ref"))
    from sim.ptd import read_emf, read_log

    limit = settings.max_upload_bytes
    log_bytes = await _read_text(log, limit, "the log")
    emf_bytes = await _read_text(emf, limit, "the back-EMF table") if emf else None
    root = settings.artifacts_dir
    rel_dir = f"uploads/{uuid.uuid4().hex}"
    stored = []
    try:
        f_log = artifacts.write_text(root, rel_dir, "log.csv", log_bytes.decode(), "text/csv")
        stored.append(f_log)
        path = artifacts.resolve(root, f_log.path)
        try:
            rig_log = read_log(
                path, encoder_states=encoder_states, max_states=settings.max_encoder_states
            )
        except ValueError as e:
            raise bad_upload(str(e).replace(str(path), log.filename or "log")) from None
        if emf_bytes is not None:
            f_emf = artifacts.write_text(root, rel_dir, "emf.csv", emf_bytes.decode(), "text/csv")
            stored.append(f_emf)
            path = artifacts.resolve(root, f_emf.path)
            try:
                K = read_emf(path, max_states=settings.max_encoder_states)
            except ValueError as e:
                raise bad_upload(str(e).replace(str(path), emf.filename or "emf")) from None
            if K.shape[0] < 8:
                raise bad_upload("the back-EMF table has fewer than 8 states")
        with writing(engine) as session:
            if motor_id is not None:
                motor = session.get(Motor, motor_id)
                if motor is None:
                    raise not_found("motor", motor_id)
                emf_artifact_id = motor.emf_artifact_id
            rows = [Artifact(**f.row_fields()) for f in stored]
            for r in rows:
                session.add(r)
            session.flush()
            log_artifact_id = rows[0].id
            if emf_bytes is not None:
                emf_artifact_id = rows[1].id
        params = (
            KINDS["calibration"]
            .params.model_validate(
                {
                    "name": name,
                    "source": "upload",
                    "log_artifact_id": log_artifact_id,
                    "emf_artifact_id": emf_artifact_id,
                    "motor_id": motor_id,
                    "pole_pairs": pole_pairs,
                    "encoder_states": encoder_states or rig_log.n_enc,
                    "sensor": sensor,
                    "epsilon": epsilon,
                    "model": model,
                    "method": method,
                    "star": star,
                    "tau_ref": tau_ref,
                }
            )
            .model_dump(mode="json")
        )
    except BaseException:
        artifacts.remove_dir(root, rel_dir)
        raise
    from ..db import write_session

    with write_session(engine) as session:
        job, _ = crud.create_job(
            session=session, kind="calibration", params=params, seed=0, idempotency_key=None
        )
    manager.submit(job.id)
    return JobPublic.model_validate(job)


@router.get(
    "/{calibration_id:int}/export/{fmt}",
    responses={
        200: {
            "content": {"text/csv": {}, "text/plain": {}, "application/json": {}},
            "description": "The export as a download",
        },
        **errors(404, 409),
    },
)
def export_calibration(
    calibration_id: IdPath, fmt: ExportFormat, session: SessionDep, settings: SettingsDep
) -> Response:
    """The calibration as a download: the ripplelab-calibration file (``calibration``)
    or a firmware export (``currents-csv``, ``currents-h``, ``odrive``, ``moteus``,
    ``ax8000``; formats of ``sim.ptd.export``)."""
    c = session.get(Calibration, calibration_id)
    if c is None:
        raise not_found("calibration", calibration_id)
    art = session.get(Artifact, c.file_artifact_id) if c.file_artifact_id else None
    if art is None:
        raise not_found("calibration file of calibration", calibration_id)
    try:
        path = artifacts.resolve(settings.artifacts_dir, art.path)
    except (PermissionError, FileNotFoundError):
        raise not_found("calibration file of calibration", calibration_id) from None
    if fmt == "calibration":
        name, media = f"calibration-{calibration_id}.json", "application/json"
        body = path.read_bytes()
    else:
        from sim.ptd import export_calibration as export
        from sim.ptd import load_calibration

        cal = load_calibration(path)
        filename, media = EXPORT_FILES.get(fmt, (f"{fmt}.txt", "text/plain"))
        with tempfile.TemporaryDirectory() as tmp:
            try:
                body = export(cal, fmt, Path(tmp) / filename).read_bytes()
            except ValueError as e:  # e.g. a table outside the ADC's range
                raise HTTPException(
                    status_code=409, detail=f"cannot export as {fmt}: {e}"
                ) from None
        name = f"calibration-{calibration_id}-{filename}"
    return Response(
        body,
        media_type=media,
        headers={"Content-Disposition": f'attachment; filename="{name}"'},
    )
