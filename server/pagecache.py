"""Serialised pages kept until the next change of the rows they show.

Used from the event loop only. A page is computed once per (version, key): concurrent
requests for a page being computed wait for that computation instead of repeating it.
"""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable, Hashable


class PageCache:
    """Response bodies by key, valid for one version of the data (see
    ``JobManager.version``); a new version drops every older page."""

    def __init__(self, size: int = 256) -> None:
        self.size = size
        self._version: int | None = None
        self._pages: dict[Hashable, bytes] = {}
        self._inflight: dict[tuple[int, Hashable], asyncio.Future] = {}

    async def get(
        self, version: int, key: Hashable, compute: Callable[[], Awaitable[bytes]]
    ) -> bytes:
        if version == self._version and key in self._pages:
            return self._pages[key]
        pending = self._inflight.get((version, key))
        if pending is not None:
            return await asyncio.shield(pending)
        fut = asyncio.get_running_loop().create_future()
        self._inflight[(version, key)] = fut
        try:
            body = await compute()
        except BaseException as e:
            fut.set_exception(e)
            fut.exception()  # retrieved: no "never retrieved" warning without waiters
            raise
        finally:
            self._inflight.pop((version, key), None)
        fut.set_result(body)
        self._put(version, key, body)
        return body

    def _put(self, version: int, key: Hashable, body: bytes) -> None:
        if self._version is None or version > self._version:
            self._version = version
            self._pages = {}
        elif version < self._version:
            return  # computed for an older version: not worth keeping
        if len(self._pages) >= self.size:
            self._pages.pop(next(iter(self._pages)))
        self._pages[key] = body
