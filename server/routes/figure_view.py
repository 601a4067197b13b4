"""How the ``/figures`` endpoints send a FigureSet: the query that every one of them takes
(:class:`ripplelab.figures.resolution.View`) and the response.

- ``width`` (CSS pixels, default 1200): the width of the charts the figures are drawn in.
  Every plain line trace longer than two points a pixel column of its plot area is cut to
  the point of the smallest and of the largest value in each column (min/max decimation:
  peaks and dips drawn where they are); the chart says so (``"decimated": true`` and its
  ``"resolution"``). The dashboard sends the width of its charts.
- ``full=true``: every point (no trace cut); what a CSV download is made of.
- ``keys=a,b``: only these figures, no tables (404 for a key the set does not hold).
- ``first=N``: the first N figures in full, the others as stubs (``"stub": true`` with
  their key, title, thesis figure, height and ``wide``): the page lays out every card and
  asks for each chart (``keys=``) when it scrolls near.
- ``x0``, ``x1``: only the points of the cut traces between them, and one either side (a
  zoomed chart), cut to the width within that range: once the range holds no more than two
  points a pixel, every point of it.
"""

from __future__ import annotations

import json
import math
from typing import Annotated

from fastapi import Depends, HTTPException, Query
from fastapi.responses import Response

from ripplelab.figures import FigureSet
from ripplelab.figures.resolution import DEFAULT_WIDTH, MAX_WIDTH, MIN_WIDTH, View

from ..errors import unprocessable

KEYS_PATTERN = r"^[\w.*+()-]+(,[\w.*+()-]+)*$"


async def figure_view(
    width: Annotated[
        int | None,
        Query(
            ge=MIN_WIDTH,
            le=MAX_WIDTH,
            description="Width of the charts in CSS pixels (default "
            f"{DEFAULT_WIDTH}): each line trace is sent with at most two points a pixel "
            "column of its plot area (the smallest and the largest of each).",
        ),
    ] = None,
    full: Annotated[
        bool, Query(description="Every point of every trace (the width is not applied).")
    ] = False,
    keys: Annotated[
        str | None,
        Query(
            max_length=4000,
            pattern=KEYS_PATTERN,
            description="Only these figures (comma-separated keys), and no tables.",
        ),
    ] = None,
    first: Annotated[
        int | None,
        Query(ge=0, le=10_000, description="The first N figures in full, the rest as stubs."),
    ] = None,
    x0: Annotated[float | None, Query(description="Start of the x range (with x1).")] = None,
    x1: Annotated[float | None, Query(description="End of the x range (with x0).")] = None,
) -> View:
    """The query of every ``/figures`` endpoint as a :class:`View` (422 when it is not one);
    ``async``: it only reads the query (no thread-pool hop)."""
    x_range = None
    if x0 is not None or x1 is not None:
        if x0 is None or x1 is None:
            raise unprocessable("give both x0 and x1 for an x range", ("query", "x0"))
        if not (math.isfinite(x0) and math.isfinite(x1) and x0 < x1):
            raise unprocessable("the x range needs finite x0 < x1", ("query", "x0"))
        x_range = (x0, x1)
    return View(
        width=None if full else (width or DEFAULT_WIDTH),
        keys=tuple(keys.split(",")) if keys else None,
        first=first,
        x_range=x_range,
    )


FigureViewDep = Annotated[View, Depends(figure_view)]


def encode(fs: FigureSet, view: View | None = None) -> bytes:
    """The FigureSet's JSON, as ``view`` asks (every point without one); 404 for a figure
    key it does not hold."""
    try:
        doc = fs.to_dict(view)
    except KeyError as e:
        raise HTTPException(status_code=404, detail=str(e.args[0])) from None
    return json.dumps(doc, allow_nan=False).encode()


def send(fs: FigureSet, view: View | None = None) -> Response:
    """The FigureSet as a JSON response (:func:`encode`)."""
    return json_body(encode(fs, view))


def json_body(body: bytes) -> Response:
    """A JSON document already encoded, as the response."""
    return Response(body, media_type="application/json")
