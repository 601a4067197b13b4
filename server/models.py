"""SQLModel tables and their API families (FastAPI full-stack template shape).

Per entity: ``XBase`` (shared fields), ``XCreate`` (request), ``X`` (``table=True``),
``XPublic`` (response), ``XsPublic`` (``data``, ``count``). Times are UTC. Scalar metrics
live in rows (``Metric``) for cheap comparison tables; arrays are files referenced by
``Artifact`` rows (path relative to the artifact root, sha256, dtype, shape) — never
blobs in rows.
"""

from __future__ import annotations

from datetime import UTC, datetime
from enum import StrEnum
from typing import Any

from pydantic import field_validator
from sqlalchemy import JSON, Index, UniqueConstraint
from sqlmodel import Field, SQLModel


def utcnow() -> datetime:
    """Now, UTC (timezone-aware)."""
    return datetime.now(UTC)


class JobState(StrEnum):
    """The closed set of a job's states (MLflow's run status)."""

    queued = "queued"
    running = "running"
    succeeded = "succeeded"
    failed = "failed"
    cancelled = "cancelled"


ACTIVE_STATES = (JobState.queued, JobState.running)
FINAL_STATES = (JobState.succeeded, JobState.failed, JobState.cancelled)


# ----------------------------------------------------------------------------------------
# Artifacts


class ArtifactBase(SQLModel):
    name: str = Field(max_length=200, description="File name, e.g. 'I_ref.npy'.")
    media_type: str = Field(max_length=100)
    dtype: str | None = Field(default=None, max_length=40, description="numpy dtype.")
    shape: list[int] | None = Field(default=None, sa_type=JSON, description="Array shape.")
    sha256: str = Field(max_length=64)
    size_bytes: int


class Artifact(ArtifactBase, table=True):
    id: int | None = Field(default=None, primary_key=True)
    path: str = Field(max_length=500, description="Relative to the artifact root.")
    job_id: int | None = Field(default=None, foreign_key="job.id", index=True)
    motor_id: int | None = Field(default=None, index=True)
    calibration_id: int | None = Field(default=None, index=True)
    created_at: datetime = Field(default_factory=utcnow)


class ArtifactPublic(ArtifactBase):
    id: int
    job_id: int | None
    motor_id: int | None
    calibration_id: int | None
    created_at: datetime
    url: str


class ArtifactsPublic(SQLModel):
    data: list[ArtifactPublic]
    count: int


def artifact_public(a: Artifact) -> ArtifactPublic:
    return ArtifactPublic(**a.model_dump(exclude={"path"}), url=f"/api/v1/artifacts/{a.id}")


# ----------------------------------------------------------------------------------------
# Motors


class MotorBase(SQLModel):
    name: str = Field(min_length=1, max_length=100)


class Motor(MotorBase, table=True):
    id: int | None = Field(default=None, primary_key=True)
    pole_pairs: int
    encoder_states: int
    source: str = Field(max_length=20, description="preset, spec or upload.")
    spec: dict[str, Any] = Field(default_factory=dict, sa_type=JSON)
    emf_artifact_id: int = Field(foreign_key="artifact.id")
    cogging_artifact_id: int = Field(foreign_key="artifact.id")
    created_at: datetime = Field(default_factory=utcnow)


class MotorPublic(MotorBase):
    id: int
    pole_pairs: int
    encoder_states: int
    source: str
    spec: dict[str, Any]
    emf_artifact_id: int
    cogging_artifact_id: int
    created_at: datetime


class MotorsPublic(SQLModel):
    data: list[MotorPublic]
    count: int


# ----------------------------------------------------------------------------------------
# Jobs


class JobBase(SQLModel):
    kind: str = Field(max_length=40, description="A registered job kind (GET /jobs/kinds).")
    seed: int | None = Field(
        default=None,
        ge=0,
        le=2**31 - 1,
        description="Seed of the run; drawn by the server when omitted, so reruns repeat.",
    )


class JobCreate(JobBase):
    model_config = {"strict": True, "extra": "forbid"}

    params: dict[str, Any] = Field(default_factory=dict, description="The kind's parameters.")
    idempotency_key: str | None = Field(
        default=None,
        min_length=1,
        max_length=200,
        description="Submitting the same key again returns the first job (also the "
        "Idempotency-Key header).",
    )

    @field_validator("kind")
    @classmethod
    def _kind_text(cls, v: str) -> str:
        return v.strip()


class Job(JobBase, table=True):
    __table_args__ = (
        Index("ix_job_state_id", "state", "id"),
        Index("ix_job_kind_id", "kind", "id"),
    )

    id: int | None = Field(default=None, primary_key=True)
    params: dict[str, Any] = Field(default_factory=dict, sa_type=JSON)
    state: JobState = Field(default=JobState.queued, max_length=12)
    progress: float = Field(default=0.0, description="0–100 %.")
    message: str = Field(default="", max_length=500)
    error: str | None = Field(default=None)
    traceback: str | None = Field(default=None)
    attempt: int = Field(default=1, description="1, then +1 for every restart that reran it.")
    cancel_requested: bool = Field(default=False)
    idempotency_key: str | None = Field(default=None, max_length=200, unique=True)
    created_at: datetime = Field(default_factory=utcnow)
    started_at: datetime | None = None
    finished_at: datetime | None = None
    updated_at: datetime = Field(default_factory=utcnow)
    owner: str | None = Field(
        default=None,
        max_length=40,
        index=True,
        description="The server (ServerLease.id) that claimed the job to run it; None while "
        "no server has.",
    )


class ServerLease(SQLModel, table=True):
    """A running server process on the database: who owns which jobs, and whether it lives.

    A server inserts its row at start and renews ``heartbeat_at`` (the database's clock)
    while it runs; a row older than the lease, or gone, marks a dead server whose jobs
    another server requeues (:class:`server.jobs.manager.JobManager`).
    """

    __tablename__ = "server_lease"

    id: str = Field(primary_key=True, max_length=40, description="The server's boot id.")
    host: str = Field(max_length=255)
    pid: int
    started_at: datetime = Field(default_factory=utcnow)
    heartbeat_at: datetime = Field(default_factory=utcnow)


class JobPublic(JobBase):
    id: int
    seed: int | None
    params: dict[str, Any]
    state: JobState
    progress: float
    message: str
    error: str | None
    traceback: str | None = Field(description="Of a failed job; null in listings.")
    attempt: int
    cancel_requested: bool
    idempotency_key: str | None
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    updated_at: datetime


class JobsPublic(SQLModel):
    data: list[JobPublic]
    count: int


# ----------------------------------------------------------------------------------------
# Results: scalar metrics in rows


class MetricBase(SQLModel):
    key: str = Field(max_length=200)
    value: float | None = Field(default=None, description="None for NaN or infinite values.")


class Metric(MetricBase, table=True):
    __table_args__ = (UniqueConstraint("job_id", "key"), Index("ix_metric_key", "key"))

    id: int | None = Field(default=None, primary_key=True)
    job_id: int = Field(foreign_key="job.id", index=True)


class MetricPublic(MetricBase):
    job_id: int
    kind: str


class MetricsPublic(SQLModel):
    data: list[MetricPublic]
    count: int


class ResultPublic(SQLModel):
    """A job's outcome: its metrics, its artifacts and its JSON summary (if any)."""

    job: JobPublic
    metrics: dict[str, float | None]
    artifacts: list[ArtifactPublic]
    summary: dict[str, Any] | None


class ComparisonPublic(SQLModel):
    """Metrics of several jobs side by side: one row per job, one column per key."""

    columns: list[str]
    rows: list[dict[str, Any]]


# ----------------------------------------------------------------------------------------
# Calibrations (PTD, chapter 5)


ALPHA_DOC = (
    "Current scaling error per phase, referred to the torque sensor (eqs 5.1-5.2): the "
    "current chain's error times the sensor's gain u/u*. The calibration file hands it on "
    "in true units (divided by epsilon, for a dynamic sensor)."
)
BETA_DOC = (
    "Current offset error per phase (A), referred to the torque sensor (eqs 5.1-5.2). The "
    "calibration file hands it on in true units (divided by epsilon, for a dynamic sensor)."
)
EPSILON_DOC = (
    "System gain (eq. 5.24): the torque sensor's gain times the current chains' common "
    "gain; alpha, beta and the cogging divided by it are in true units. Null for a full "
    "(static) sensor."
)
COGGING_DOC = (
    "The cogging estimate (Nm, .npy) as the calibration file hands it on: in true units "
    "(divided by epsilon) for a dynamic sensor, referred to the sensor otherwise."
)
FILE_DOC = (
    "The ripplelab-calibration file: alpha, beta, cogging and tables handed on in true "
    "units (divided by epsilon) for a dynamic sensor."
)


class CalibrationBase(SQLModel):
    name: str = Field(min_length=1, max_length=100)


class Calibration(CalibrationBase, table=True):
    id: int | None = Field(default=None, primary_key=True)
    source: str = Field(max_length=20, description="campaign or upload.")
    job_id: int | None = Field(default=None, foreign_key="job.id", index=True)
    motor_id: int | None = Field(default=None, foreign_key="motor.id")
    alpha: list[float] = Field(sa_type=JSON, description=ALPHA_DOC)
    beta: list[float] = Field(sa_type=JSON, description=BETA_DOC)
    epsilon: float | None = Field(default=None, description=EPSILON_DOC)
    metrics: dict[str, Any] = Field(default_factory=dict, sa_type=JSON)
    cogging_artifact_id: int | None = Field(
        default=None, foreign_key="artifact.id", description=COGGING_DOC
    )
    file_artifact_id: int | None = Field(
        default=None, foreign_key="artifact.id", description=FILE_DOC
    )
    created_at: datetime = Field(default_factory=utcnow)


class CalibrationPublic(CalibrationBase):
    id: int
    source: str
    job_id: int | None
    motor_id: int | None
    alpha: list[float] = Field(description=ALPHA_DOC)
    beta: list[float] = Field(description=BETA_DOC)
    epsilon: float | None = Field(description=EPSILON_DOC)
    metrics: dict[str, Any]
    cogging_artifact_id: int | None = Field(description=COGGING_DOC)
    file_artifact_id: int | None = Field(description=FILE_DOC)
    created_at: datetime


class CalibrationsPublic(SQLModel):
    data: list[CalibrationPublic]
    count: int
