from __future__ import annotations

import logging

from fastapi import APIRouter
from fastapi.responses import Response

from ripplelab.sim.evaluate import waveform

from ..deps import MotorStoreDep, SessionDep, SettingsDep, stored_motor
from ..errors import unprocessable
from ..schemas import WaveformPublic, WaveformRequest, spec_dict
from ._responses import errors

log = logging.getLogger("ripplelab.waveforms")

router = APIRouter(prefix="/waveforms", tags=["waveforms"], responses=errors(400, 404, 413))


@router.post("", response_model=WaveformPublic)
def compute_waveform(
    req: WaveformRequest, session: SessionDep, motors: MotorStoreDep, settings: SettingsDep
) -> Response:
    """The reference current of a method on a motor, and its metrics (synchronous).

    The current is computed on the *estimate* (``estimate_id``, default the motor itself)
    and its torque evaluated on the motor (eq. 2.3), so mismatch studies need no job.
    Does not change anything, so it needs no token.
    """
    if req.motor_id is not None:
        motor = stored_motor(session=session, motors=motors, motor_id=req.motor_id)[1]
    else:
        spec = spec_dict(req.motor)
        try:
            motor = motors.build_cached(spec, req.motor.model_dump_json())
        except ValueError as e:
            raise unprocessable(str(e), ("body", "motor")) from None
    if motor.n_enc > settings.max_encoder_states:
        raise unprocessable("encoder_states above the server's limit", ("body", "motor"))
    estimate = None
    if req.estimate_id is not None:
        estimate = stored_motor(session=session, motors=motors, motor_id=req.estimate_id)[1]
        if estimate.n_enc != motor.n_enc or estimate.P != motor.P:
            raise unprocessable(
                "the estimate must have the motor's pole pairs and encoder states",
                ("body", "estimate_id"),
            )
    options = {k: v for k, v in (("L", req.L), ("N", req.N)) if v is not None}
    try:
        w = waveform(
            motor,
            req.method,
            req.tau_ref,
            star=req.star,
            cogging=req.cogging,
            estimate=estimate,
            full_scale=req.full_scale,
            **options,
        )
    except ValueError as e:
        raise unprocessable(str(e)) from None
    except Exception as e:  # a (motor, method) pair sim cannot compute: say so, log it
        log.exception("waveform %s on motor %r", req.method, motor.name)
        raise unprocessable(
            f"method {req.method!r} cannot be computed for this motor and torque "
            f"({type(e).__name__}: {e})"
        ) from None
    out = WaveformPublic.model_construct(
        motor_id=req.motor_id,
        motor_name=motor.name,
        pole_pairs=motor.P,
        encoder_states=motor.n_enc,
        method=w.method,
        star=w.star,
        tau_ref=w.tau_ref,
        cogging=req.cogging,
        metrics=w.metrics(),
        I_ref=w.I_ref.tolist() if req.tables else None,
        tau=w.tau.tolist() if req.tables else None,
    )
    return Response(out.model_dump_json(), media_type="application/json")
