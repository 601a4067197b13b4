"""Request limits and hygiene, checked before a route sees the request.

- The body limit (``RIPPLELAB_MAX_UPLOAD_BYTES``): 413 with a JSON message. A declared
  ``Content-Length`` above the limit is refused before the body is read; a streamed body
  is counted as it arrives and refused as soon as it passes the limit (raised as an
  ``HTTPException`` so FastAPI answers with its usual JSON error).
- JSON bodies hold only what JSON and the API can carry: a number that is not finite
  (``NaN``, ``Infinity``, or a literal such as ``1e999`` that overflows a double), a
  string with a lone UTF-16 surrogate (``"\\ud800"``, not Unicode text), an integer of
  more than :data:`MAX_INT_DIGITS` digits or nesting deeper than :data:`MAX_DEPTH` is a
  422 naming where it sits (FastAPI's error shape), before anything is parsed into a model
  or written.
  A JSON body that is not UTF-8 text is a 400.
- The headers the API reads (``Authorization``, ``Idempotency-Key``, ``If-None-Match``)
  must be UTF-8 text without control characters: 400 naming the header otherwise.
"""

from __future__ import annotations

import json
import math
from typing import Any

from starlette.exceptions import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

MAX_DEPTH = 64
"""Deepest nesting of arrays and objects in a JSON body (the API's documents need 8)."""
MAX_INT_DIGITS = 400
"""Most digits of an integer literal in a JSON body (every integer field is far smaller)."""
CHECKED_HEADERS = (b"authorization", b"idempotency-key", b"if-none-match")


class BodyTooLarge(HTTPException):
    def __init__(self, limit: int) -> None:
        super().__init__(
            status_code=413, detail=f"request body larger than the limit of {limit} bytes"
        )


class _Bad:
    """A value of a JSON document that the API refuses (kept as a marker while parsing)."""

    __slots__ = ("msg",)

    def __init__(self, msg: str) -> None:
        self.msg = msg


def _constant(name: str) -> _Bad:
    return _Bad(f"{name} is not a finite number; JSON numbers must be finite")


def _float(text: str) -> float | _Bad:
    x = float(text)
    if not math.isfinite(x):
        return _Bad(f"the number {text[:40]} overflows a double; numbers must be finite")
    return x


def _int(text: str) -> int | _Bad:
    if len(text.lstrip("-")) > MAX_INT_DIGITS:
        return _Bad(f"an integer of {len(text.lstrip('-'))} digits is too large")
    return int(text)


def _is_text(s: str) -> bool:
    try:
        s.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def json_problems(body: bytes) -> list[dict[str, Any]]:
    """What a JSON body holds that the API refuses, as FastAPI-style field errors.

    Returns an empty list for a body that is clean, and also for one that is not JSON at
    all (the route's own parsing reports that). ``body`` must be UTF-8 text.
    """
    text = body.decode("utf-8")
    try:
        doc = json.loads(text, parse_constant=_constant, parse_float=_float, parse_int=_int)
    except RecursionError:
        return [_error(("body",), f"the JSON document nests deeper than {MAX_DEPTH} levels")]
    except ValueError:
        return []  # not JSON: FastAPI's json_invalid error
    problems: list[dict[str, Any]] = []
    stack: list[tuple[tuple, Any, int]] = [(("body",), doc, 0)]
    while stack and len(problems) < 20:
        loc, v, depth = stack.pop()
        if depth > MAX_DEPTH:
            msg = f"the JSON document nests deeper than {MAX_DEPTH} levels"
            problems.append(_error(loc[:8], msg))
            break
        if isinstance(v, _Bad):
            problems.append(_error(loc, v.msg))
        elif isinstance(v, str):
            if not _is_text(v):
                problems.append(
                    _error(loc, "the text holds a lone UTF-16 surrogate (not Unicode text)")
                )
        elif isinstance(v, dict):
            for k, x in v.items():
                key = k if _is_text(k) else k.encode("utf-8", "backslashreplace").decode()
                if key is not k:
                    problems.append(
                        _error(
                            (*loc, key), "the key holds a lone UTF-16 surrogate (not Unicode text)"
                        )
                    )
                stack.append(((*loc, key), x, depth + 1))
        elif isinstance(v, list):
            stack.extend(((*loc, i), x, depth + 1) for i, x in enumerate(v))
    problems.sort(key=lambda e: [str(p) for p in e["loc"]])
    return problems


def _error(loc: tuple, msg: str) -> dict[str, Any]:
    return {"type": "value_error", "loc": list(loc), "msg": msg}


def _header_problem(scope: Scope) -> str | None:
    for k, v in scope.get("headers", ()):
        if k not in CHECKED_HEADERS:
            continue
        name = k.decode("latin-1").title()
        try:
            s = v.decode("utf-8")
        except UnicodeDecodeError:
            return f"header {name}: not UTF-8 text"
        if any(ord(c) < 32 or ord(c) == 127 for c in s):
            return f"header {name}: control characters are not allowed"
    return None


def _is_json(scope: Scope) -> bool:
    """Whether FastAPI reads the body as JSON: a JSON media type, or none given."""
    for k, v in scope.get("headers", ()):
        if k == b"content-type":
            media = v.split(b";", 1)[0].strip().lower()
            return media == b"application/json" or media.endswith(b"+json")
    return True


class BodyLimitMiddleware:
    """The body limit, the JSON body checks and the header checks (module docstring)."""

    def __init__(self, app: ASGIApp, max_body_size: int) -> None:
        self.app = app
        self.max_body_size = max_body_size

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        problem = _header_problem(scope)
        if problem is not None:
            await _send_json(send, 400, {"detail": problem})
            return
        limit = self.max_body_size
        declared = None
        for k, v in scope.get("headers", ()):
            if k == b"content-length":
                try:
                    declared = int(v)
                except ValueError:
                    declared = None
        if declared is not None and declared > limit:
            await _send_413(send, limit)
            return
        if _is_json(scope) and scope.get("method") in ("POST", "PUT", "PATCH"):
            await self._json(scope, receive, send, limit)
            return
        total = 0

        async def limited() -> Message:
            nonlocal total
            message = await receive()
            if message["type"] == "http.request":
                total += len(message.get("body", b""))
                if total > limit:
                    raise BodyTooLarge(limit)
            return message

        await self.app(scope, limited, send)

    async def _json(self, scope: Scope, receive: Receive, send: Send, limit: int) -> None:
        """Read the whole (bounded) JSON body, check it, and hand it on unchanged."""
        chunks, total = [], 0
        while True:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            body = message.get("body", b"")
            total += len(body)
            if total > limit:
                await _send_413(send, limit)
                return
            chunks.append(body)
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        try:
            body.decode("utf-8")
        except UnicodeDecodeError as e:
            detail = f"the JSON body is not UTF-8 text (byte {e.start}); JSON is UTF-8"
            await _send_json(send, 400, {"detail": detail})
            return
        problems = json_problems(body)
        if problems:
            await _send_json(send, 422, {"detail": problems})
            return
        sent = False

        async def replay() -> Message:
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)


async def _send_413(send: Send, limit: int) -> None:
    detail = f"request body larger than the limit of {limit} bytes"
    await _send_json(send, 413, {"detail": detail}, close=True)


async def _send_json(send: Send, status: int, doc: dict, *, close: bool = False) -> None:
    body = json.dumps(doc, allow_nan=False).encode()
    headers = [
        (b"content-type", b"application/json"),
        (b"content-length", str(len(body)).encode()),
    ]
    if close:
        headers.append((b"connection", b"close"))
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})
