from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from fastapi import APIRouter, Depends, File, Form, Query, Request, UploadFile

from ripplelab.sim.evaluate import spectrum
from ripplelab.sim.motor import PRESETS

from .. import crud
from ..deps import MotorStoreDep, Mutating, SessionDep, SettingsDep, StoredMotorDep
from ..errors import bad_upload, too_large, unprocessable
from ..models import MotorPublic, MotorsPublic
from ..motors import build, from_tables
from ..schemas import (
    MotorCreate,
    MotorFromPreset,
    MotorSpectrum,
    MotorTable,
    PresetsPublic,
    spec_dict,
)
from ._responses import IdPath, errors

router = APIRouter(prefix="/motors", tags=["motors"], responses=errors(400, 404, 413))


@router.get("/presets", response_model=PresetsPublic)
def list_presets() -> PresetsPublic:
    """The built-in motors (``{"preset": name}`` in ``POST /motors``)."""
    return PresetsPublic(data=sorted(PRESETS))


@router.post(
    "", response_model=MotorPublic, status_code=201, dependencies=Mutating, responses=errors(401)
)
def create_motor(motor_in: MotorCreate, motors: MotorStoreDep) -> MotorPublic:
    """Create a motor from a preset or from harmonic lists (the JSON motor file)."""
    spec = spec_dict(motor_in)
    try:
        motor = build(spec)
    except ValueError as e:
        raise unprocessable(str(e)) from None
    name = motor_in.name or (motor_in.preset if isinstance(motor_in, MotorFromPreset) else "")
    source = "preset" if isinstance(motor_in, MotorFromPreset) else "spec"
    row = motors.store(motor=motor, name=name or motor.name, source=source, spec=spec)
    return MotorPublic.model_validate(row)


def one_part_each(*files: str, lists: tuple[str, ...] = ()):
    """A dependency that refuses (400) a multipart form in which a field comes twice
    (but those of ``lists``), or one of the file fields ``files`` comes as a plain form
    field (a part without a filename). FastAPI itself takes the last of repeated parts,
    and checks a file sent as text only against the field's type."""

    async def check(request: Request) -> None:
        form = await request.form()  # parsed once per request: the route's own form
        for key in dict.fromkeys(form.keys()):
            parts = form.getlist(key)
            if len(parts) > 1 and key not in lists:
                raise bad_upload(f"{key} was given {len(parts)} times; send it once")
            if key in files and any(isinstance(p, str) for p in parts):
                raise bad_upload(
                    f"send {key} as a file (curl -F {key}=@file.csv), not as a form field"
                )

    return Depends(check)


def _named(msg: str, files: dict[str, str | None]) -> str:
    """A ``sim.spec`` message (``"back-EMF table: ..."``) with the uploaded file's name."""
    for what, filename in files.items():
        if filename and msg.startswith(f"{what}:"):
            return f"{what} {filename[:100]!r}{msg[len(what) :]}"
    return msg


def _read_limited(f: UploadFile, limit: int, what: str) -> bytes:
    data = f.file.read(limit + 1)
    if len(data) > limit:
        raise too_large(what, limit)
    return data


@router.post(
    "/upload",
    response_model=MotorPublic,
    status_code=201,
    dependencies=[*Mutating, one_part_each("emf", "cogging")],
    responses=errors(400, 401, 413),
)
def upload_motor(
    settings: SettingsDep,
    motors: MotorStoreDep,
    emf: Annotated[UploadFile, File(description="CSV encoder,k_a,k_b,k_c (V·s/rad).")],
    pole_pairs: Annotated[int, Form(ge=1, le=64)],
    name: Annotated[str, Form(min_length=1, max_length=100)] = "uploaded",
    cogging: Annotated[UploadFile | None, File(description="CSV encoder,tau_cog (Nm).")] = None,
    encoder_states: Annotated[int | None, Form(ge=8, le=65536)] = None,
) -> MotorPublic:
    """Create a motor from uploaded CSV tables (the ``sim.spec`` formats).

    Each field is sent once, the tables as files; an empty table is refused (a browser's
    unselected file input, no filename and no content, is no table).
    """
    limit = settings.max_upload_bytes
    emf_bytes = _read_limited(emf, limit, "the back-EMF table")
    cog_bytes = _read_limited(cogging, limit, "the cogging table") if cogging else None
    if encoder_states is not None and encoder_states > settings.max_encoder_states:
        raise unprocessable("encoder_states above the server's limit", ("body", "encoder_states"))
    try:
        motor = from_tables(
            emf_csv=emf_bytes,
            cogging_csv=cog_bytes,
            pole_pairs=pole_pairs,
            name=name,
            encoder_states=encoder_states,
        )
    except ValueError as e:
        names = {"back-EMF table": emf.filename, "cogging table": cogging and cogging.filename}
        raise bad_upload(_named(str(e), names)) from None
    if motor.n_enc > settings.max_encoder_states:
        raise bad_upload(
            f"{motor.n_enc} encoder states: above the server's limit {settings.max_encoder_states}"
        )
    spec = {
        "name": name,
        "pole_pairs": pole_pairs,
        "encoder_states": motor.n_enc,
        "upload": {"emf": emf.filename, "cogging": cogging.filename if cogging else None},
    }
    row = motors.store(motor=motor, name=name, source="upload", spec=spec)
    return MotorPublic.model_validate(row)


@router.get("", response_model=MotorsPublic)
def list_motors(
    session: SessionDep,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
) -> MotorsPublic:
    rows, count = crud.list_motors(session=session, offset=offset, limit=limit)
    return MotorsPublic(data=[MotorPublic.model_validate(r) for r in rows], count=count)


@router.get("/{motor_id:int}", response_model=MotorPublic)
def get_motor(motor_id: IdPath, stored: StoredMotorDep) -> MotorPublic:
    return MotorPublic.model_validate(stored[0])


@router.get("/{motor_id:int}/table", response_model=MotorTable)
def motor_table(motor_id: IdPath, stored: StoredMotorDep) -> MotorTable:
    """The back-EMF and cogging tables, indexed ``[enc, phase]``."""
    _, m = stored
    return MotorTable.model_construct(
        motor_id=motor_id,
        pole_pairs=m.P,
        encoder_states=m.n_enc,
        theta=m.theta.tolist(),
        K=m.K.tolist(),
        tau_cog=m.tau_cog.tolist(),
    )


@router.get("/{motor_id:int}/spectrum", response_model=MotorSpectrum)
def motor_spectrum(
    motor_id: IdPath,
    stored: StoredMotorDep,
    orders: Literal["electrical", "mechanical"] = "electrical",
    up_to: Annotated[int, Query(ge=1, le=100_000)] = 50,
) -> MotorSpectrum:
    """Peak amplitude of each harmonic of the tables, up to order ``up_to``."""
    _, m = stored
    order, amp_k = spectrum(m.K, m.P, orders=orders)
    _, amp_c = spectrum(m.tau_cog, m.P, orders=orders)
    n = min(up_to + 1, order.shape[0])
    return MotorSpectrum.model_construct(
        motor_id=motor_id,
        orders=orders,
        order=order[:n].tolist(),
        K=np.asarray(amp_k[:n]).tolist(),
        tau_cog=np.asarray(amp_c[:n]).tolist(),
    )
