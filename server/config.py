"""The server's configuration: one ``pydantic_settings.BaseSettings``.

Every field is read from the environment as ``RIPPLELAB_<NAME>`` (or from a ``.env`` file
in the working directory); the embedded defaults start a complete local server.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

from pydantic import AliasChoices, Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

ENV_PREFIX = "RIPPLELAB_"


def _default_workers() -> int:
    return max(1, min(4, os.cpu_count() or 1))


class Settings(BaseSettings):
    """Configuration of ``ripplelab serve`` (environment variables ``RIPPLELAB_*``)."""

    model_config = SettingsConfigDict(
        env_prefix=ENV_PREFIX,
        env_file=".env",
        env_file_encoding="utf-8",
        extra="ignore",
        populate_by_name=True,
    )

    host: str = Field("127.0.0.1", description="Address uvicorn binds to (keep it loopback).")
    port: int = Field(8000, ge=0, le=65535, description="HTTP port of the API.")
    viser_port: int = Field(
        8080,
        ge=0,
        le=65535,
        description="Port of the 3D rig viewer (viser); the next free one when it is taken.",
    )
    viser: bool = Field(True, description="Start the 3D rig viewer in the API process.")
    data_dir: Path = Field(
        Path("./ripplelab-data"),
        validation_alias=AliasChoices("data_dir", "RIPPLELAB_DATA"),
        description="Directory of the artifacts, and of the SQLite database unless "
        "RIPPLELAB_DATABASE_URL is set.",
    )
    database_url: str | None = Field(
        None,
        description="PostgreSQL database URL, e.g. "
        "postgresql+psycopg://user:password@host:5432/ripplelab.",
    )
    lease_s: float = Field(
        10.0,
        gt=0.5,
        le=3600,
        description="PostgreSQL: a server whose lease is older than this is dead and its "
        "jobs are requeued by the others, s.",
    )
    token: str | None = Field(
        None, description="API token that every mutating request must carry when it is set."
    )
    executor: Literal["process", "thread"] = Field(
        "process", description="Job pool: a local process pool, or threads (tests)."
    )
    workers: int = Field(
        default_factory=_default_workers, ge=1, le=64, description="Job pool size."
    )
    dask_scheduler: str | None = Field(
        None,
        pattern=r"^(tcp|tls)://[^/\s]+:[0-9]{1,5}$",
        description="Dask scheduler (tcp://HOST:PORT) that runs the jobs instead of the local "
        "pool; unset: the local pool (docs/scale.md).",
    )
    dask_local: int | None = Field(
        None,
        ge=1,
        le=64,
        description="Run the jobs on a Dask LocalCluster of this many worker processes "
        "started by the server (ripplelab serve --dask-local N); unset: no cluster.",
    )
    max_upload_bytes: int = Field(
        10_000_000, ge=1024, description="Largest request body (uploads included), bytes."
    )
    max_encoder_states: int = Field(
        65536,
        ge=8,
        le=65536,
        description="Largest motor table or log (encoder states per revolution, at most 65536).",
    )
    cors_origins: list[str] = Field(
        default_factory=list, description="Origins allowed by CORS (JSON list); closed if empty."
    )
    busy_timeout_ms: int = Field(5000, ge=0, description="SQLite busy timeout, ms.")
    record_retry_s: float = Field(
        90.0,
        gt=0,
        le=86400,
        description="How long the result of a job that finished while the database was "
        "unavailable is retried (with backoff) before the job is requeued to run again, s.",
    )
    poll_interval_s: float = Field(
        0.05, gt=0, le=5, description="How often job progress files are read, s."
    )
    log_level: Literal["critical", "error", "warning", "info", "debug"] = Field(
        "info", description="uvicorn log level."
    )

    @model_validator(mode="after")
    def _one_executor(self) -> Settings:
        if self.dask_scheduler and self.dask_local:
            raise ValueError("give RIPPLELAB_DASK_SCHEDULER or RIPPLELAB_DASK_LOCAL, not both")
        return self

    @property
    def db_path(self) -> Path:
        """The SQLite file (used when :attr:`database_url` is unset)."""
        return self.data_dir / "ripplelab.sqlite"

    @property
    def database(self) -> Path | str:
        """What :func:`server.db.make_engine` opens: the URL, or else the SQLite file."""
        return self.database_url or self.db_path

    @property
    def artifacts_dir(self) -> Path:
        """Root of every artifact file; artifact paths in the database are relative to it."""
        return self.data_dir / "artifacts"

    @property
    def jobs_dir(self) -> Path:
        """Per-job scratch: progress and cancel files of each attempt."""
        return self.data_dir / "jobs"


def env_name(field: str) -> str:
    """The environment variable of a settings field."""
    if field == "data_dir":
        return ENV_PREFIX + "DATA"
    return ENV_PREFIX + field.upper()


def config_help() -> str:
    """A table of the configuration for ``ripplelab serve --help``."""
    lines = ["configuration (environment or .env file):"]
    for name, info in Settings.model_fields.items():
        if name == "workers":
            default = "min(4, CPUs)"
        elif info.default_factory is not None:
            default = info.default_factory()
        else:
            default = info.default
        default = "unset" if default is None else default
        if name == "database_url":
            default = "unset: SQLite file ripplelab.sqlite in the data directory"
        lines.append(f"  {env_name(name):<30} {info.description} (default: {default})")
    return "\n".join(lines)
