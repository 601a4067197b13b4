"""``study``: the chapter 4 studies (``sim.studies``)."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import Field

from ripplelab.sim.studies import STUDIES
from ripplelab.sim.studies import run_study as _run_study

from ..base import JobKind, JobOutput, Page, Params, Progress

StudyName = Literal[tuple(STUDIES)]  # type: ignore[valid-type]


class StudyParams(Params):
    name: StudyName = Field(description="The study: " + ", ".join(STUDIES))


def _label(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def _flatten_rows(columns: list[str], rows: list[Any]) -> dict[str, float]:
    """Numeric cells of a study table as ``"<row label>/<column>"`` metrics.

    A study's row starts with its label or x value (``sim.studies.StudyResult``).
    """
    out: dict[str, float] = {}
    for row in rows:
        if not isinstance(row, list | tuple) or not row:
            continue
        label = _label(row[0])
        for col, v in zip(columns[1:], row[1:], strict=False):
            if isinstance(v, bool) or not isinstance(v, int | float | np.number):
                continue
            out[f"{label}/{col}"] = float(v)
    return out


def run_study(params: dict[str, Any], progress: Progress) -> JobOutput:
    """Run one of the chapter 4 studies (``sim.studies.run_study``).

    The table goes to the summary and its cells to metrics; the plotted series become
    ``.npy`` artifacts.
    """
    progress(0.0, f"running {params['name']}")
    result = _run_study(params["name"])
    progress(0.9, "storing")
    summary = result.to_dict(series=False)
    metrics = _flatten_rows(list(summary["columns"]), list(summary["rows"]))
    arrays = {}
    for k, v in (result.series or {}).items():
        a = np.asarray(v)
        if a.dtype != object and a.size:
            arrays[str(k)] = a
    return JobOutput(metrics=metrics, arrays=arrays, summary=summary)


DISK_BYTES = 128 * 1024
"""The most bytes a study's artifacts take: the largest measured is table-4.3's 89 481
(the tables' series at 512 encoder states); the figures' studies store about 7 kB."""


KIND = JobKind(
    name="study",
    title="Chapter 4 study",
    params=StudyParams,
    run=run_study,
    description="A table or figure of chapter 4 (Table 4.1–4.3, Figs 4.3–4.7).",
    page=Page(name="studies", title="Studies"),
    figures="ripplelab.figures.studies:job_figures",
    disk_bytes=DISK_BYTES,
)
