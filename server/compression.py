"""Responses sent compressed: the app's gzip settings (``GZipMiddleware`` in
``server.main`` compresses a response of at least :data:`GZIP_MIN_SIZE` bytes for a client
that accepts gzip, an event stream excepted) and bodies kept to be sent again with their
gzip made once (:class:`KeptBody`: the views of ``server.figurecache``)."""

from __future__ import annotations

import gzip

from fastapi import Request
from fastapi.responses import Response

GZIP_MIN_SIZE = 1024
"""The smallest body sent gzipped (the app's GZipMiddleware's ``minimum_size``)."""
GZIP_LEVEL = 6
"""zlib's compression level (the middleware's and :class:`KeptBody`'s)."""


class KeptBody:
    """A JSON document kept to be sent again (a view of a figure set in
    ``server.figurecache``), kept gzipped: compressed once, when it is made, and sent as it
    is to a client that accepts gzip (nearly every one), unzipped for one that does not. A
    page shown again costs the server no compression (a calibration's first view, 578 kB
    of JSON, takes 8.5 ms to gzip), and the kept views take a fraction of their JSON's
    memory."""

    __slots__ = ("gz", "size")

    def __init__(self, raw: bytes) -> None:
        self.gz = gzip.compress(raw, compresslevel=GZIP_LEVEL, mtime=0)
        self.size = len(raw)

    @property
    def raw(self) -> bytes:
        """The JSON (unzipped for each call)."""
        return gzip.decompress(self.gz)


def accepts_gzip(request: Request) -> bool:
    """The rule of Starlette's GZipMiddleware: ``gzip`` in the ``Accept-Encoding`` header."""
    return "gzip" in request.headers.get("accept-encoding", "")


def kept_response(body: KeptBody, request: Request) -> Response:
    """A kept JSON document as the response: its gzip for a client that accepts gzip (the
    middleware leaves a response that has its ``Content-Encoding``), else the JSON."""
    if body.size < GZIP_MIN_SIZE or not accepts_gzip(request):
        return Response(body.raw, media_type="application/json")
    return Response(
        body.gz,
        media_type="application/json",
        headers={"Content-Encoding": "gzip", "Vary": "Accept-Encoding"},
    )
