from __future__ import annotations

import math
import tempfile
import uuid
from pathlib import Path
from typing import Annotated, Literal

from fastapi import APIRouter, File, Form, HTTPException, Query, UploadFile
from fastapi.responses import Response
from pydantic import ValidationError

from ripplelab.sim.motor import resample_periodic
from ripplelab.sim.ptd import detect_pole_pairs, read_emf, read_log
from ripplelab.sim.ptd.exports import FORMATS as EXPORT_FORMATS

from .. import artifacts, crud
from ..db import writing
from ..deps import EngineDep, ManagerDep, Mutating, SessionDep, SettingsDep
from ..errors import bad_upload, from_validation_error, not_found, too_large, unprocessable
from ..jobs.kinds.calibration import KIND as CALIBRATION_KIND
from ..jobs.kinds.calibration import MAX_ENCODER_STATES as CALIBRATION_MAX_ENCODER_STATES
from ..models import (
    Artifact,
    Calibration,
    CalibrationPublic,
    CalibrationsPublic,
    JobPublic,
    Motor,
)
from ._responses import IdPath, errors
from .jobs import INSUFFICIENT_STORAGE, refuse_when_full
from .motors import one_part_each

router = APIRouter(prefix="/calibrations", tags=["calibrations"], responses=errors(400, 404, 413))


EXPORT_FILES = {
    "currents-csv": ("currents.csv", "text/csv"),
    "currents-h": ("currents.h", "text/plain"),
    "odrive": ("odrive.json", "application/json"),
    "moteus": ("moteus.cfg", "text/plain"),
    "ax8000": ("ax8000.csv", "text/csv"),
    "ax8000-startup": ("ax8000-startup.csv", "text/csv"),
    "ax8000-check": ("ax8000-check.csv", "text/csv"),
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


def _read_text(f: UploadFile, limit: int, what: str) -> bytes:
    data = f.file.read(limit + 1)
    if len(data) > limit:
        raise too_large(what, limit)
    try:
        data.decode("utf-8")
    except UnicodeDecodeError:
        raise bad_upload(f"{what}: the file is not UTF-8 text") from None
    if b"\x00" in data:
        raise bad_upload(f"{what}: the file is binary, expected CSV text")
    return data


def _parse(read, data: bytes, filename: str, name: str, **kw):
    """``read(path)`` of an upload held in a private temporary file (never the artifact
    store: nothing is stored before everything is checked); 400 with the reason."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / name
        path.write_bytes(data)
        try:
            return read(path, **kw)
        except ValueError as e:
            raise bad_upload(str(e).replace(str(path), filename)) from None


@router.post(
    "",
    response_model=JobPublic,
    status_code=202,
    dependencies=[*Mutating, one_part_each("log", "emf", lists=("tau_ref",))],
    responses=errors(401, 409) | INSUFFICIENT_STORAGE,
)
def calibrate_upload(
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
    epsilon: Annotated[float | None, Form(gt=0.0, le=10.0, allow_inf_nan=False)] = None,
    model: Annotated[Literal["auto", "shared", "residual"], Form()] = "auto",
    method: Annotated[Literal["sin", "mcm", "fdm", "tdm", "plm"], Form()] = "tdm",
    star: Annotated[bool, Form()] = False,
    tau_ref: Annotated[list[float] | None, Form(max_length=50)] = None,
) -> JobPublic:
    """PTD calibration of uploaded rig logs (the import format of ``sim.ptd.logs``).

    The files and the job's parameters are checked first (400 or 422 with the reason,
    and nothing stored), and the free space of the data directory (507 when it cannot
    hold the upload and what the job writes); then the files, their artifact rows and
    the ``calibration`` job are stored together. The job's success creates the
    calibration. The back EMF is an uploaded CSV or a stored motor's table (``motor_id``).
    """
    _check_sources(emf, motor_id, tau_ref)
    limit = settings.max_upload_bytes
    log_bytes = _read_text(log, limit, "the log")
    emf_bytes = _read_text(emf, limit, "the back-EMF table") if emf else None
    # 1. check everything: the files, the motor, the job's parameters
    rig_log, K = _checked_files(settings, log, log_bytes, emf, emf_bytes, encoder_states)
    _check_pole_pairs(rig_log.n_enc, pole_pairs, K)
    kind = CALIBRATION_KIND
    params = {
        "name": name,
        "source": "upload",
        "log_artifact_id": 1,  # placeholders until the rows exist
        "emf_artifact_id": 1,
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
    try:
        params = kind.params.model_validate(params).model_dump(mode="json")
    except ValidationError as e:
        raise from_validation_error(e, ("body",)) from None
    upload = len(log_bytes) + len(emf_bytes or b"")
    inputs = {
        "log_artifact_id": len(log_bytes),
        "emf_artifact_id": len(emf_bytes or b""),
        "log_cells": len(rig_log.runs) * rig_log.n_enc,
    }
    refuse_when_full(settings, kind, params, inputs, upload=upload)
    # 2. store the files, then their rows and the job in one transaction
    try:
        job = _store_job(
            settings,
            engine,
            kind.name,
            params,
            log_bytes=log_bytes,
            emf_bytes=emf_bytes,
            motor_id=motor_id,
        )
    except artifacts.DiskFull:  # filled since the check: the files are removed
        free = artifacts.free_bytes(settings.artifacts_dir)
        msg = artifacts.disk_full_message(free, upload, "the upload")
        raise HTTPException(status_code=507, detail=msg) from None
    manager.submit(job.id)
    return JobPublic.model_validate(job)


def _check_sources(emf: UploadFile | None, motor_id: int | None, tau_ref) -> None:
    """422 unless exactly one back EMF source is given and the set-points are finite
    numbers within ±1000 Nm."""
    if (emf is None) == (motor_id is None):
        raise unprocessable("give exactly one of emf (a CSV) and motor_id", ("body", "emf"))
    if tau_ref is not None and not all(math.isfinite(t) for t in tau_ref):
        raise unprocessable("set-points must be finite numbers (Nm)", ("body", "tau_ref"))
    if tau_ref is not None and not all(abs(t) <= 1e3 for t in tau_ref):
        raise unprocessable("set-points must be within ±1000 Nm", ("body", "tau_ref"))


def _checked_files(settings, log, log_bytes: bytes, emf, emf_bytes, encoder_states):
    """The log and the back-EMF table read (400 with the reason). Without
    ``encoder_states``, a log that does not fill the power of two above its largest state
    is read at the table's states when every run covers exactly those (one table row per
    encoder state, e.g. 4000)."""
    log_name = log.filename or "log"
    try:
        rig_log = _checked_log(settings, log_bytes, log_name, encoder_states)
    except HTTPException as first:
        if encoder_states is not None or emf_bytes is None:
            raise
        try:
            K = _checked_emf(settings, emf_bytes, emf.filename or "emf")
            return _checked_log(settings, log_bytes, log_name, K.shape[0]), K
        except HTTPException:
            raise first from None
    K = _checked_emf(settings, emf_bytes, emf.filename or "emf") if emf_bytes else None
    return rig_log, K


def _checked_log(settings, data: bytes, filename: str, encoder_states: int | None):
    """The uploaded log read (400 with the reason), within the encoder states a
    calibration takes."""
    rig_log = _parse(
        read_log,
        data,
        filename,
        "log.csv",
        encoder_states=encoder_states,
        max_states=settings.max_encoder_states,
        encoder_states_option="encoder_states",
    )
    most = min(settings.max_encoder_states, CALIBRATION_MAX_ENCODER_STATES)
    if rig_log.n_enc > most:
        raise bad_upload(
            f"the log has {rig_log.n_enc} encoder states (its highest is "
            f"{rig_log.n_enc - 1} or below, rounded up to a power of two); a calibration "
            f"takes at most {most}"
        )
    return rig_log


def _checked_emf(settings, data: bytes, filename: str):
    """The uploaded back-EMF table read (400 with the reason), at least 8 states."""
    K = _parse(read_emf, data, filename, "emf.csv", max_states=settings.max_encoder_states)
    if K.shape[0] < 8:
        raise bad_upload("the back-EMF table has fewer than 8 states")
    return K


def _check_pole_pairs(n: int, pole_pairs: int | None, K) -> None:
    """400 when the job's own check would fail: the encoder states ``n`` not divisible by
    the pole pairs given, or else by those of the uploaded back EMF's fundamental."""
    if pole_pairs is not None and n % pole_pairs:
        raise bad_upload(f"{n} encoder states are not divisible by {pole_pairs} pole pairs")
    if pole_pairs is None and K is not None:  # the job would take them from K
        P = detect_pole_pairs(K if K.shape[0] == n else resample_periodic(K, n))
        if n % P:
            raise bad_upload(
                f"{n} encoder states are not divisible by {P} pole pairs (the back EMF's "
                "fundamental); give pole_pairs"
            )


def _store_job(
    settings,
    engine,
    kind: str,
    params: dict,
    *,
    log_bytes: bytes,
    emf_bytes: bytes | None,
    motor_id: int | None,
):
    """Store the uploaded files, then their artifact rows and the job in one transaction
    (the files removed again if that fails); returns the job. With ``motor_id`` the back
    EMF is that motor's table (404 for an unknown motor)."""
    root = settings.artifacts_dir
    rel_dir = f"uploads/{uuid.uuid4().hex}"
    try:
        stored = [artifacts.write_text(root, rel_dir, "log.csv", log_bytes.decode(), "text/csv")]
        if emf_bytes is not None:
            stored.append(
                artifacts.write_text(root, rel_dir, "emf.csv", emf_bytes.decode(), "text/csv")
            )
        with writing(engine) as session:
            if motor_id is not None:
                motor = session.get(Motor, motor_id)
                if motor is None:
                    raise not_found("motor", motor_id)
                params["emf_artifact_id"] = motor.emf_artifact_id
            rows = [Artifact(**f.row_fields()) for f in stored]
            for r in rows:
                session.add(r)
            session.flush()
            params["log_artifact_id"] = rows[0].id
            if emf_bytes is not None:
                params["emf_artifact_id"] = rows[1].id
            job, _ = crud.create_job(  # commits the rows and the job together
                session=session, kind=kind, params=params, seed=0, idempotency_key=None
            )
    except BaseException:
        artifacts.remove_dir(root, rel_dir)
        raise
    return job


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
    calibration_id: IdPath,
    fmt: ExportFormat,
    session: SessionDep,
    settings: SettingsDep,
    encoder_offset: Annotated[
        float,
        Query(
            ge=-1e6,
            le=1e6,
            allow_inf_nan=False,
            description="The device's position in degrees (mechanical, in its own "
            "direction) with the rotor at the calibration's encoder state 0; for currents-* "
            "a whole number of encoder states.",
        ),
    ] = 0.0,
    reverse: Annotated[
        bool,
        Query(
            description="The device's position runs against the calibration's: the table "
            "is mirrored (torque and q-current tables also negated)."
        ),
    ] = False,
    terms: Annotated[
        int, Query(ge=1, le=10, description="ax8000: coefficient sets, the largest.")
    ] = 10,
    convention: Annotated[
        Literal["sin", "cos", "neg-sin", "neg-cos"],
        Query(description="ax8000: the drive's form r·f(n psi + phi), from ax8000-check."),
    ] = "sin",
    channel: Annotated[Literal["A", "B"], Query(description="ax8000: drive channel.")] = "A",
) -> Response:
    """The calibration as a download: the ripplelab-calibration file (``calibration``)
    or a firmware export (``currents-csv``, ``currents-h``, ``odrive``, ``moteus``,
    ``ax8000``, ``ax8000-startup``, ``ax8000-check``; formats of ``ripplelab.sim.ptd.exports``, the
    same as ``ripplelab export``), aligned to the device by ``encoder_offset`` and
    ``reverse``. The export's notes (e.g. that stock ODrive firmware cannot load its map,
    or the residual the AX8000's sets leave) are in the ``X-Ripplelab-Notes`` header."""
    c = session.get(Calibration, calibration_id)
    if c is None:
        raise not_found("calibration", calibration_id)
    art = session.get(Artifact, c.file_artifact_id) if c.file_artifact_id else None
    if art is None:
        raise not_found("calibration file of calibration", calibration_id)
    notes: tuple[str, ...] = ()
    # the file is read whole, so verified whole (size, sha256): a damaged one is a 409
    if fmt == "calibration":
        name, media = f"calibration-{calibration_id}.json", "application/json"
        body = artifacts.verified_bytes(settings.artifacts_dir, art)
    else:
        from ripplelab.sim.ptd import load_calibration
        from ripplelab.sim.ptd.exports import Alignment, render_export

        cal = load_calibration(artifacts.verified_path(settings.artifacts_dir, art, whole=True))
        filename, media = EXPORT_FILES.get(fmt, (f"{fmt}.txt", "text/plain"))
        try:
            out = render_export(
                cal,
                fmt,
                alignment=Alignment(offset_deg=encoder_offset, reverse=reverse),
                n_terms=terms,
                convention=convention,
                channel=channel,
            )
        except ValueError as e:  # e.g. a table outside the ADC's range, a fractional state
            raise HTTPException(status_code=409, detail=f"cannot export as {fmt}: {e}") from None
        body, notes = out.text.encode(), out.notes
        name = f"calibration-{calibration_id}-{filename}"
    headers = {"Content-Disposition": f'attachment; filename="{name}"'}
    if notes:
        text = " | ".join(notes).translate({0xB0: " deg", 0xD7: "x", 0x2013: "-", 0x3B8: "theta"})
        headers["X-Ripplelab-Notes"] = text.encode("ascii", "replace").decode()
    return Response(body, media_type=media, headers=headers)
