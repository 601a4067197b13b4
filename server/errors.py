"""Client errors: 422 with field errors for bad values, 400/413 for bad uploads."""

from __future__ import annotations

from collections.abc import Sequence

from fastapi import HTTPException
from fastapi.exceptions import RequestValidationError
from pydantic import ValidationError


def unprocessable(msg: str, loc: Sequence[str | int] = ("body",)) -> RequestValidationError:
    """A 422 in FastAPI's shape (``detail`` is a list of field errors)."""
    return RequestValidationError([{"type": "value_error", "loc": tuple(loc), "msg": msg}])


def from_validation_error(
    e: ValidationError, prefix: Sequence[str | int]
) -> RequestValidationError:
    """A pydantic error of a nested document as a 422 with ``prefix`` on every location."""
    errors = []
    for err in e.errors(include_url=False):
        err = dict(err)
        err["loc"] = (*prefix, *err.get("loc", ()))
        err.pop("ctx", None)  # may hold exceptions, which are not JSON
        errors.append(err)
    return RequestValidationError(errors)


def bad_upload(msg: str) -> HTTPException:
    return HTTPException(status_code=400, detail=msg)


def too_large(what: str, limit: int) -> HTTPException:
    return HTTPException(status_code=413, detail=f"{what} is larger than {limit} bytes")


def not_found(what: str, ident: object) -> HTTPException:
    return HTTPException(status_code=404, detail=f"{what} {ident} not found")
