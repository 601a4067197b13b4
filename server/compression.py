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
    page shown again costs the server no compression (the 555 kB of JSON of a default
    campaign's fig. 7.21 take about 8 ms to gzip), and the kept views take a fraction of
    their JSON's memory. A document under :data:`GZIP_MIN_SIZE` is kept and sent as it is,
    as the middleware leaves it."""

    __slots__ = ("_raw", "gz", "size")

    def __init__(self, raw: bytes) -> None:
        self.size = len(raw)
        small = self.size < GZIP_MIN_SIZE
        self._raw = raw if small else None
        self.gz = None if small else gzip.compress(raw, compresslevel=GZIP_LEVEL, mtime=0)

    @property
    def raw(self) -> bytes:
        """The JSON (unzipped at each call when it is kept gzipped)."""
        return self._raw if self._raw is not None else gzip.decompress(self.gz)


def accepts_gzip(request: Request) -> bool:
    """The rule of Starlette's GZipMiddleware: ``gzip`` in the ``Accept-Encoding`` header."""
    return "gzip" in request.headers.get("accept-encoding", "")


def kept_response(body: KeptBody | bytes, request: Request) -> Response:
    """A JSON document as the response: a kept one's gzip for a client that accepts gzip
    (the middleware leaves a response that has its ``Content-Encoding``), else its JSON;
    plain bytes (a document not kept) as they are, for the middleware to compress."""
    if isinstance(body, bytes):
        return Response(body, media_type="application/json")
    if body.gz is None or not accepts_gzip(request):
        return Response(body.raw, media_type="application/json")
    return Response(
        body.gz,
        media_type="application/json",
        headers={"Content-Encoding": "gzip", "Vary": "Accept-Encoding"},
    )
