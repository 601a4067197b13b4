"""Client errors: 422 with field errors for bad values, 400/413 for bad uploads; and the
503 of a database that cannot serve (:func:`database_unavailable_handler`).

Every error body is JSON whatever the client sent: :func:`json_safe` turns what a field
error echoes back (raw bytes, a number that is not finite, text with lone surrogates) into
JSON text, so that answering a bad request can never fail in turn.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Sequence
from typing import Any

from fastapi import HTTPException, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import ValidationError

from .outage import retry_after, unavailable

log = logging.getLogger("ripplelab.server")

ECHO_LIMIT = 200
"""Longest text of a rejected input echoed back in an error (characters)."""


def json_safe(v: Any, *, max_chars: int | None = None, depth: int = 0) -> Any:
    """``v`` with everything JSON cannot carry replaced by text (for error bodies).

    Bytes are decoded with replacement characters, lone surrogates escaped, NaN and
    infinities written as text, texts cut at ``max_chars`` characters when given, and
    documents deeper than 16 levels cut off.
    """
    if depth > 16:
        return "..."
    if isinstance(v, bytes | bytearray):
        v = bytes(v if max_chars is None else v[: 4 * max_chars]).decode("utf-8", "replace")
    if isinstance(v, str):
        s = v.encode("utf-8", "backslashreplace").decode("utf-8")
        return s if max_chars is None or len(s) <= max_chars else s[:max_chars] + "..."
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    kw = {"max_chars": max_chars, "depth": depth + 1}
    if isinstance(v, dict):
        return {json_safe(k, **kw): json_safe(x, **kw) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [json_safe(x, **kw) for x in (v if max_chars is None else v[:100])]
    if v is None or isinstance(v, bool | int | float):
        return v
    return json_safe(str(v), **kw)


def _safe_errors(errors: Sequence[dict]) -> list[dict]:
    out = []
    for err in errors:
        err = {k: v for k, v in err.items() if k not in ("ctx", "url")}  # ctx: exceptions
        out.append(
            {
                k: json_safe(v, max_chars=ECHO_LIMIT if k == "input" else None)
                for k, v in err.items()
            }
        )
    return out


_NOT_A_DOCUMENT = {"model_attributes_type", "dict_type", "model_type"}
"""Error types of a body that was not read as a JSON object."""


def _explained(errors: list[dict], content_type: str) -> list[dict]:
    """The field errors in words a client can act on: pydantic's ``Value error, `` prefix
    dropped; a body that is not a JSON object because it was not sent as JSON said so
    (with the content type it came as); a file field sent as a plain form field said so,
    without echoing the file back."""
    json_sent = "json" in content_type.lower()
    out = []
    for err in errors:
        err = dict(err)
        msg = err.get("msg")
        if isinstance(msg, str):
            err["msg"] = msg.removeprefix("Value error, ")
        loc = tuple(err.get("loc", ()))
        if err.get("type") in _NOT_A_DOCUMENT and loc[:1] == ("body",) and not json_sent:
            sent = content_type or "no content type"
            err["msg"] = (
                f"the body must be a JSON object sent with Content-Type: application/json; "
                f"it came as {sent}"
            )
        elif isinstance(msg, str) and "Expected UploadFile" in msg:
            field = loc[-1] if loc else "the file"
            err["msg"] = (
                f"{field} must be sent as a file part with a filename "
                f"(curl -F {field}=@FILE.csv), not as a form field"
            )
            err.pop("input", None)
        out.append(err)
    return out


async def validation_error_handler(request: Request, exc: RequestValidationError):
    """FastAPI's 422 (``detail``: the field errors) with every echoed input made JSON and
    the messages explained (:func:`_explained`)."""
    errors = _explained(list(exc.errors()), request.headers.get("content-type", ""))
    return JSONResponse(status_code=422, content={"detail": _safe_errors(errors)})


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
        errors.append(err)
    return RequestValidationError(_safe_errors(errors))


def bad_upload(msg: str) -> HTTPException:
    return HTTPException(status_code=400, detail=msg)


def too_large(what: str, limit: int) -> HTTPException:
    return HTTPException(status_code=413, detail=f"{what} is larger than {limit} bytes")


def not_found(what: str, ident: object) -> HTTPException:
    return HTTPException(status_code=404, detail=f"{what} {ident} not found")


_last_logged: dict[str, float] = {}
_log_lock = threading.Lock()
LOG_EVERY_S = 30.0
"""An outage is logged once, then at most this often while it lasts."""


async def database_unavailable_handler(request: Request, exc: Exception):
    """A database that cannot serve (:func:`server.outage.unavailable`: an outage, a lost
    connection, SQLite locked beyond its busy timeout, no free connection) is a 503 whose
    ``detail`` names the cause, with ``Retry-After``; any other database error goes on to
    the server's 500."""
    reason = unavailable(exc)
    if reason is None:
        raise exc
    now = time.monotonic()
    with _log_lock:
        if now - _last_logged.get(reason, -LOG_EVERY_S) >= LOG_EVERY_S:
            _last_logged[reason] = now
            where = f"{request.method} {request.url.path}"
            log.warning("the database is unavailable: %s (%s)", reason, where)
    return JSONResponse(
        status_code=503,
        content={"detail": f"the database is unavailable: {json_safe(reason)}; retry later"},
        headers={"Retry-After": str(retry_after(reason))},
    )
