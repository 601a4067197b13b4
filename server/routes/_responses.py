"""Documented error responses (so the OpenAPI schema lists every status a route returns)."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import Path, Query
from pydantic import BaseModel, Field

MAX_ID = 2**63 - 1
"""Largest SQLite integer: ids above it are refused as 422, never an overflow."""

IdPath = Annotated[int, Path(ge=1, le=MAX_ID)]
IdQuery = Annotated[int | None, Query(ge=1, le=MAX_ID)]
IdItem = Annotated[int, Field(ge=1, le=MAX_ID)]


class Message(BaseModel):
    detail: str


def errors(*codes: int) -> dict[int | str, dict[str, Any]]:
    text = {
        400: "Malformed upload or request",
        401: "Missing or wrong API token (RIPPLELAB_TOKEN)",
        404: "Not found",
        409: "Conflict with the current state",
        413: "Request body larger than the upload limit",
    }
    return {c: {"model": Message, "description": text[c]} for c in codes}
