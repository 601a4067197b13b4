"""Request and response models that are not tables: motor descriptions, waveforms.

The motor description is the JSON motor file of ``sim.spec`` (the same document can be
posted as is), restricted to what a client may send: no ``table`` paths (tables are
uploaded as files instead, so a client never names a file on the server). The models
check types and ranges (422 with the field errors); ``sim.spec.motor_from_spec`` builds
the motor and checks the physics.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, model_validator

from ripplelab.sim.methods import METHODS
from ripplelab.sim.motor import PRESETS

MAX_ENCODER_STATES = 65536
MAX_HARMONICS = 100

Finite = Annotated[float, Field(allow_inf_nan=False, ge=-1e6, le=1e6)]
PerPhase = Annotated[list[Finite], Field(min_length=3, max_length=3)]


class _Strict(BaseModel):
    """Request bodies: unknown fields, coercions (``true`` for a number) and numbers that
    are not finite (from Python callers; JSON bodies are checked by ``server.limits``)
    are errors."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


def check_method_options(method: str, L: int | None, N: int | None) -> None:
    """ValueError unless the FDM's harmonic limits ``L``, ``N`` (§2.5.3) are given to the
    fdm method only (``POST /waveforms`` and rig jobs say the same)."""
    if (L is not None or N is not None) and method != "fdm":
        raise ValueError("L and N are options of the fdm method only")


class HarmonicIn(_Strict):
    """One term ``amplitude * sin(order * angle + phase)``."""

    order: int = Field(ge=0, le=10_000, description="Harmonic order.")
    amplitude: Finite = Field(description="Peak amplitude (V·s/rad, or Nm for cogging).")
    phase_deg: Finite = Field(0.0, description="Phase (degrees of the harmonic's period).")


class HarmonicsEmf(_Strict):
    """Back EMF from electrical harmonics, with per-phase imbalance (§4.3.3)."""

    harmonics: list[HarmonicIn] = Field(min_length=1, max_length=MAX_HARMONICS)
    scale: PerPhase | None = Field(None, description="Per-phase magnitude factor.")
    shift_deg: PerPhase | None = Field(None, description="Per-phase shift, electrical deg.")


class TrapezoidIn(_Strict):
    k_peak: float = Field(gt=0, le=1e3, description="Peak back EMF (V·s/rad), required.")
    rise_deg: float = Field(30.0, gt=0, le=90, description="Rise, electrical degrees.")
    n_max: int = Field(17, ge=1, le=199, description="Highest odd harmonic kept.")


class TrapezoidalEmf(_Strict):
    """Trapezoidal back EMF as odd harmonics up to ``n_max`` (§4.3.2)."""

    trapezoidal: TrapezoidIn
    scale: PerPhase | None = None
    shift_deg: PerPhase | None = None


class SinusoidIn(_Strict):
    k_peak: float = Field(gt=0, le=1e3, description="Peak back EMF (V·s/rad).")


class SinusoidalEmf(_Strict):
    """Balanced sinusoidal back EMF (§4.3.1)."""

    sinusoidal: SinusoidIn
    scale: PerPhase | None = None
    shift_deg: PerPhase | None = None


class CoggingIn(_Strict):
    harmonics: list[HarmonicIn] = Field(min_length=1, max_length=MAX_HARMONICS)
    orders: Literal["electrical", "mechanical"] = "electrical"


def _shape(tags: dict[str, str], default: str):
    """A discriminator: the variant of the first key of ``tags`` the object holds
    (``default`` when it holds none), so that a description is checked against the one
    variant it names and its errors are that variant's alone (an unknown key is named
    once, not once per variant)."""

    def pick(v: Any) -> str:
        d = v if isinstance(v, dict) else getattr(v, "__dict__", {})
        return next((t for k, t in tags.items() if k in d), default)

    return Discriminator(pick)


BackEmfIn = Annotated[
    Annotated[HarmonicsEmf, Tag("HarmonicsEmf")]
    | Annotated[TrapezoidalEmf, Tag("TrapezoidalEmf")]
    | Annotated[SinusoidalEmf, Tag("SinusoidalEmf")],
    _shape(
        {
            "harmonics": "HarmonicsEmf",
            "trapezoidal": "TrapezoidalEmf",
            "sinusoidal": "SinusoidalEmf",
        },
        "HarmonicsEmf",
    ),
]


class MotorFromHarmonics(_Strict):
    """A motor described by harmonics (the JSON motor file of ``sim.spec``)."""

    name: str = Field("motor", min_length=1, max_length=100)
    pole_pairs: int = Field(ge=1, le=64)
    encoder_states: int = Field(4096, ge=8, le=MAX_ENCODER_STATES)
    back_emf: BackEmfIn
    cogging: CoggingIn | None = None


class MotorFromPreset(_Strict):
    """A built-in motor (``sim.motor.PRESETS``)."""

    preset: Literal[tuple(PRESETS)]  # type: ignore[valid-type]
    name: str | None = Field(None, min_length=1, max_length=100)
    encoder_states: int | None = Field(None, ge=8, le=MAX_ENCODER_STATES)


MotorCreate = Annotated[
    Annotated[MotorFromHarmonics, Tag("MotorFromHarmonics")]
    | Annotated[MotorFromPreset, Tag("MotorFromPreset")],
    _shape({"preset": "MotorFromPreset"}, "MotorFromHarmonics"),
]
"""Request body of ``POST /motors``: a preset or a harmonic description."""


def spec_dict(spec: MotorFromHarmonics | MotorFromPreset) -> dict[str, Any]:
    """The ``sim.spec`` document of a validated description."""
    d = spec.model_dump(exclude_none=True)
    if isinstance(spec, MotorFromPreset):
        d.pop("name", None)
    return d


class MotorTable(BaseModel):
    """A motor's tables, indexed ``[enc, phase]``."""

    motor_id: int
    pole_pairs: int
    encoder_states: int
    theta: list[float] = Field(description="Mechanical angle of each state (rad).")
    K: list[list[float]] = Field(description="Normalised back EMF k_p (V·s/rad), (n_enc, 3).")
    tau_cog: list[float] = Field(description="Cogging torque (Nm), (n_enc,).")


class MotorSpectrum(BaseModel):
    """Single-sided amplitude spectra of a motor's tables (peak amplitudes)."""

    motor_id: int
    orders: Literal["electrical", "mechanical"]
    order: list[int]
    K: list[list[float]] = Field(description="Back-EMF amplitude per order and phase.")
    tau_cog: list[float] = Field(description="Cogging amplitude per order (Nm).")


class PresetsPublic(BaseModel):
    data: list[str]


class WaveformRequest(_Strict):
    """A reference current to compute (synchronous)."""

    motor_id: int | None = Field(None, ge=1, le=2**63 - 1, description="A stored motor...")
    motor: MotorCreate | None = Field(None, description="...or one described inline.")
    estimate_id: int | None = Field(
        None,
        ge=1,
        le=2**63 - 1,
        description="The controller's estimate of the motor (default: the motor itself).",
    )
    method: Literal[tuple(METHODS)] = Field(  # type: ignore[valid-type]
        description="PRCW method: " + ", ".join(METHODS)
    )
    star: bool = Field(False, description="Impose the star constraint (eq. 2.28).")
    tau_ref: float = Field(allow_inf_nan=False, ge=-1e4, le=1e4, description="Torque, Nm.")
    cogging: bool = Field(True, description="Compensate the cogging torque.")
    full_scale: Literal["reference", "t_max"] = Field(
        "reference", description="Full scale of the pulsating torque %."
    )
    L: int | None = Field(None, ge=1, le=1000, description="FDM back-EMF harmonic limit.")
    N: int | None = Field(None, ge=1, le=1000, description="FDM current harmonic limit.")
    tables: bool = Field(True, description="Return the current and torque tables.")

    @model_validator(mode="after")
    def _one_motor(self) -> WaveformRequest:
        if (self.motor_id is None) == (self.motor is None):
            raise ValueError("give exactly one of motor_id and motor")
        check_method_options(self.method, self.L, self.N)
        return self


class WaveformPublic(BaseModel):
    """The current table and what it does on the motor."""

    motor_id: int | None
    motor_name: str
    pole_pairs: int
    encoder_states: int
    method: str
    star: bool
    tau_ref: float
    cogging: bool
    metrics: dict[str, bool | int | float | str | None] = Field(
        description="label (TDM* only with the star constraint imposed; SIN and PLM are "
        "balanced by construction), tau_mean (Nm), pulsating_pct (% of full_scale, Nm), "
        "pulsating_rms (Nm), rms_current (A, three-phase RMS: sqrt of the sum of the phase "
        "RMS squared, the copper-loss measure), rms_current_a/_b/_c (A, per phase), "
        "peak_current (A), increase_over_mcm_pct and increase_over_sin_pct (% of the "
        "baseline's three-phase RMS current), for the FDM the limits L, N, M used, and a note "
        "when the average torque misses tau_ref by more than 1 % (why: the FDM's balanced-"
        "phase assumption of §2.5.1, or an estimate that differs from the motor)."
    )
    I_ref: list[list[float]] | None = Field(description="Reference current (A), (n_enc, 3).")
    tau: list[float] | None = Field(description="Torque on the motor, eq. 2.3 (Nm), (n_enc,).")


class ViewerStatus(BaseModel):
    running: bool = Field(description="The 3D rig viewer (viser) is serving.")
    port: int | None = Field(description="The port it got (viser moves on from a taken one).")
    url: str | None = Field(description="Its page, bound like the API.")
    error: str | None = Field(description="Why it is not running.")


class HealthPublic(BaseModel):
    status: Literal["ok", "unavailable"] = Field(
        description="ok (200), or unavailable (503: see detail)."
    )
    version: str
    database: str = Field(
        description="The backend (sqlite, postgresql), or unavailable when it does not answer."
    )
    journal_mode: str | None = Field(description="wal; null when the database does not answer.")
    executor: str
    workers: int
    active_jobs: int
    kinds: list[str]
    viewer: ViewerStatus


class HealthUnavailable(HealthPublic):
    """The 503 of ``GET /health``: the database does not answer, or the job monitor stopped."""

    detail: str = Field(description="What is wrong, in a few words.")


class KindPublic(BaseModel):
    name: str
    title: str
    description: str
    params_schema: dict[str, Any]
    page: str | None = Field(
        None, description="The dashboard page that shows a succeeded job of this kind."
    )
    figures: bool = Field(False, description="Whether GET /figures/jobs/{id} draws its results.")


class KindsPublic(BaseModel):
    data: list[KindPublic]


class ArrayJson(BaseModel):
    """An ``.npy`` artifact as JSON."""

    artifact_id: int
    dtype: str
    shape: list[int]
    data: Any
