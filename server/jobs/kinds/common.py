"""What several kinds share: the motor a job runs on, the checks a submission passes
before anything is written (the rig's limits, the method's reference current, the
campaign's settings), and the no-repeats check of grids."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from functools import lru_cache
from typing import Any

import numpy as np
from pydantic import ConfigDict, Field, model_serializer, model_validator

from ripplelab.figures.calibration_arrays import decoupled_arrays, gain_arrays  # noqa: F401
from ripplelab.sim.motor import Motor
from ripplelab.sim.spec import motor_from_spec

from ...schemas import MotorFromHarmonics, MotorFromPreset, spec_dict
from ..base import Params

MotorDescription = MotorFromHarmonics | MotorFromPreset


def motor_spec(d: dict[str, Any]) -> dict[str, Any]:
    """The ``sim.spec`` document of a validated inline motor description."""
    model = MotorFromPreset if "preset" in d else MotorFromHarmonics
    return spec_dict(model.model_validate(d))


class FiniteParams(Params):
    """Parameters whose numbers must be finite: NaN or an infinity is "Input should be a
    finite number", not a range error. (A JSON body cannot carry them, ``server.limits``
    refuses it first; a Python caller can.)"""

    model_config = ConfigDict(allow_inf_nan=False)


class MotorChoice(FiniteParams):
    """The fields of a kind that runs on a motor: an inline description ``motor``
    (default the cdu preset) or a stored ``motor_id`` (``JobKind.motor_params``).

    The parameters of a job on a stored motor hold its ``motor_id`` and no ``motor``:
    the default description is not what ran."""

    motor: MotorDescription = Field(default_factory=lambda: MotorFromPreset(preset="cdu"))
    motor_id: int | None = Field(
        None, ge=1, le=2**63 - 1, description="A stored motor (instead of motor)."
    )

    @model_validator(mode="after")
    def one_motor(self):
        """Either a stored motor (motor_id) or an inline description (motor), not both."""
        if self.motor_id is not None and "motor" in self.model_fields_set:
            raise ValueError("give either motor (a description) or motor_id (a stored motor)")
        return self

    @model_serializer(mode="wrap")
    def _stored_motor_alone(self, handler):
        """The dump without ``motor`` when ``motor_id`` names the motor that runs."""
        d = handler(self)
        if self.motor_id is not None:
            d.pop("motor", None)
        return d


def job_motor(params: dict[str, Any], name: str = "motor") -> Motor:
    """The job's motor: a stored one (``<name>_id``, tables resolved by the API process)
    or the inline description ``<name>``."""
    files = params.get("files") or {}
    key = f"{name}_id"
    if params.get(key) is not None:
        return Motor(
            P=int(files[f"{key}.P"]),
            K=np.load(files[f"{key}.K"], allow_pickle=False),
            tau_cog=np.load(files[f"{key}.tau_cog"], allow_pickle=False),
            name=f"motor {params[key]}",
        )
    return motor_from_spec(motor_spec(params[name]))


@lru_cache(maxsize=32)
def _built(spec_json: str) -> Motor:
    return motor_from_spec(json.loads(spec_json))


def inline_motor(description) -> Motor:
    """The ``sim`` motor of an inline description, a validated model or its dict (cached
    by its JSON)."""
    d = motor_spec(description) if isinstance(description, dict) else spec_dict(description)
    return _built(json.dumps(d, sort_keys=True))


def check_rig_motor(
    motor: Motor,
    *,
    motor_field: str,
    speeds_hz: Iterable[float],
    torques: Iterable[float],
    speed_field: str,
    torque_field: str,
    campaign: bool = False,
) -> None:
    """What the rig cannot measure with ``motor`` (``sim.rig.limits``), as a ValueError
    naming the job parameter at fault and what to change (422 at submission)."""
    from ripplelab.sim.rig import check_rig_request, rig_for

    check_rig_request(
        pole_pairs=motor.P,
        n_enc=motor.n_enc,
        speeds_hz=list(speeds_hz),
        torques=list(torques),
        rig=rig_for(motor),
        K=motor.K if campaign else None,
        names={"speed": speed_field, "torque": torque_field, "motor": motor_field},
    )


class MethodRefusal(ValueError):
    """A method that cannot compute its reference current for a job's parameters, with
    the message ``POST /waveforms`` gives for the same input: a 422 on the parameters as a
    whole (the message names the field: ``K:``, ``N:``, ``L, N:``)."""


def method_computes(method: str, compute: Callable[[], object]) -> None:
    """Call ``compute()``; :class:`MethodRefusal` with ``sim``'s message when it fails, as
    ``POST /waveforms`` answers (a ValueError's own message, anything else named)."""
    try:
        compute()
    except ValueError as e:
        raise MethodRefusal(str(e)) from None
    except Exception as e:  # a (motor, method) pair sim cannot compute
        raise MethodRefusal(
            f"method {method!r} cannot be computed for this motor and torque "
            f"({type(e).__name__}: {e})"
        ) from None


def check_currents(
    motor: Motor, method: str, torques: Iterable[float], *, star: bool, **options
) -> None:
    """:class:`MethodRefusal` unless ``sim.methods.reference_current`` computes the
    method's table on ``motor`` (the controller's estimate) at every set-point, as the job
    will: eq. 2.27 on a back EMF that is zero somewhere, FDM limits that under-constrain
    eq. 2.16 or pass the encoder's electrical limit (§2.5.3), and the like."""
    from ripplelab.sim.methods import reference_current

    for tau in torques:
        method_computes(
            method, lambda tau=tau: reference_current(motor, method, tau, star=star, **options)
        )


def settings_error(e: ValueError) -> ValueError:
    """A ``sim.campaign`` settings error named as the job's parameters name it
    (``torques: ...``, not ``CampaignSettings.torques: ...``)."""
    return ValueError(str(e).replace("CampaignSettings.", "", 1))


def decoupling_note(settings: Any) -> dict[str, str]:
    """Which uncalibrated series a campaign's PTD decoupled (``CampaignSettings
    .decouple_with``) and why, for the job's summary."""
    name = settings.decouple_with
    if name == "TDM":
        why = "the uncalibrated TDM series, as the thesis decouples (§7.5.2)"
    else:
        why = (
            f"TDM is not among the configurations: the uncalibrated {name} series, the "
            "first PRCW configuration listed"
        )
    return {"configuration": name, "why": why}


def no_repeats(p: Params, names: tuple[str, ...] = ("speeds_hz", "torques", "configurations")):
    """ValueError when a grid parameter lists a value twice."""
    for name in names:
        v = getattr(p, name)
        if len(set(v)) != len(v):
            raise ValueError(f"{name}: values repeat: {v}")
