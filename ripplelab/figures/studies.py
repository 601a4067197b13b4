"""Studies page: chapter 4's tables with the thesis's numbers beside, and its figures
(Tables 4.1–4.3, figs 4.1–4.7).

The input is a study's document, ``sim.studies.StudyResult.to_dict()`` (what a ``study``
job stores as ``summary.json``), with its ``series`` (a study job's ``.npy`` arrays).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ._common import METHOD_COLOURS, FigureSet, axis_title, bars, figure, line
from .stored import StoredJob

METHODS = ("fdm", "tdm", "plm", "sin", "mcm")
PRCW = ("fdm", "tdm", "plm")
THESIS_REF = {
    "table-4.1": "Table 4.1, fig. 4.1",
    "table-4.2": "Table 4.2, fig. 4.2",
    "table-4.3": "Table 4.3, fig. 4.6",
    "fig-4.3": "fig. 4.3",
    "fig-4.4": "fig. 4.4",
    "fig-4.5": "fig. 4.5",
    "fig-4.7": "fig. 4.7",
}
SWEEP_PANELS = (
    ("avg torque %", "average torque", "% of reference"),
    ("pulsating %", "pulsating torque", "% of full scale"),
    ("current increase %", "current increase over MCM", "%"),
)


def _colour(m: str) -> str | None:
    return METHOD_COLOURS.get(m.upper())


def _table_with_thesis(fs: FigureSet, d: Mapping[str, Any], ref: str) -> None:
    """The study's table, each computed row followed by the thesis's row."""
    cols = list(d["columns"])
    thesis = d.get("thesis") or {}
    rows: list[list[Any]] = []
    for r in d["rows"]:
        rows.append(["ripplelab", *r])
        t = thesis.get(r[0]) if isinstance(r[0], str) else None
        if isinstance(t, list | tuple):
            rows.append(["thesis", r[0], *t])
    full_scale = d.get("full_scale")
    note = f" — pulsating torque in % of {full_scale}" if full_scale else ""
    fs.table(d["name"], d["title"] + note, ref, ["source", *cols], rows)
    extra = {k: v for k, v in thesis.items() if not isinstance(v, list | tuple)}
    if extra or d.get("notes"):
        fs.table(
            f"{d['name']}-notes",
            f"{d['title']}: the thesis's statements and the notes",
            ref,
            ["what", "text"],
            [[f"thesis: {k}", v] for k, v in extra.items()]
            + [["note", n] for n in d.get("notes") or []],
        )


def _performance(fs: FigureSet, d: Mapping[str, Any], ref: str, fig_ref: str) -> None:
    s = d.get("series") or {}
    if "theta_e_deg" not in s:
        return
    x = np.asarray(s["theta_e_deg"], dtype=float)
    present = [m for m in METHODS if f"i_a_{m}" in s]
    xe = ("electrical angle", "deg")
    fs.add(
        f"{d['name']}-current",
        fig_ref,
        figure(
            [
                line(
                    x,
                    s[f"i_a_{m}"],
                    m.upper(),
                    x_label=xe[0],
                    x_unit=xe[1],
                    y_label="i_a",
                    y_unit="A",
                    colour=_colour(m),
                )
                for m in present
            ],
            title=f"Phase a current, one electrical revolution ({fig_ref})",
            x=axis_title(*xe),
            y=axis_title("phase a current", "A"),
        ),
    )
    fs.add(
        f"{d['name']}-torque",
        fig_ref,
        figure(
            [
                line(
                    x,
                    s[f"tau_{m}"],
                    m.upper(),
                    x_label=xe[0],
                    x_unit=xe[1],
                    y_label="torque",
                    y_unit="Nm",
                    colour=_colour(m),
                )
                for m in present
                if f"tau_{m}" in s
            ],
            title=f"Torque output, one electrical revolution ({fig_ref})",
            x=axis_title(*xe),
            y=axis_title("torque", "Nm"),
        ),
    )


def _star(fs: FigureSet, d: Mapping[str, Any]) -> None:
    s = d.get("series") or {}
    traces = []
    n = None
    for m in PRCW:
        for free in ("star", "free"):
            key = f"i_{m}_{free}_a"
            if key not in s:
                continue
            y = np.asarray(s[key], dtype=float)
            n = y.size
            x = np.arange(n) * (360.0 / n)
            traces.append(
                line(
                    x,
                    y,
                    f"{m.upper()}{'*' if free == 'star' else ''} i_a",
                    x_label="electrical angle",
                    x_unit="deg",
                    y_label="i_a",
                    y_unit="A",
                    colour=_colour(m),
                    dash="solid" if free == "star" else "dash",
                )
            )
    if traces:
        fs.add(
            "table-4.3-current",
            "fig. 4.6",
            figure(
                traces,
                title="Phase a current with (*) and without the star constraint (fig. 4.6)",
                x=axis_title("electrical angle", "deg"),
                y=axis_title("phase a current", "A"),
            ),
        )
    sums = [m for m in PRCW if f"sum_{m}" in s]
    if sums and n:
        x = np.arange(n) * (360.0 / n)
        fs.add(
            "table-4.3-sum",
            "fig. 4.6",
            figure(
                [
                    line(
                        x,
                        s[f"sum_{m}"],
                        f"{m.upper()}* i_a + i_b + i_c",
                        x_label="electrical angle",
                        x_unit="deg",
                        y_label="sum",
                        y_unit="A",
                        colour=_colour(m),
                    )
                    for m in sums
                ],
                title="Sum of the phase currents with the star constraint (eq. 2.28, fig. 4.6)",
                x=axis_title("electrical angle", "deg"),
                y=axis_title("i_a + i_b + i_c", "A"),
            ),
        )


def _sweep(fs: FigureSet, d: Mapping[str, Any], ref: str) -> None:
    cols = list(d["columns"])
    rows = [list(r) for r in d["rows"]]
    x = np.array([r[0] for r in rows], dtype=float)
    x_label = cols[0]
    unit = "%" if "%" in x_label else "deg"
    x_name = x_label.replace(" %", "").replace(" (mechanical deg)", ", mechanical")
    for key, what, y_unit in SWEEP_PANELS:
        traces = []
        for m in PRCW:
            c = f"{m.upper()} {key}"
            if c in cols:
                i = cols.index(c)
                traces.append(
                    line(
                        x,
                        [r[i] for r in rows],
                        m.upper(),
                        x_label=x_name,
                        x_unit=unit,
                        y_label=what,
                        y_unit=y_unit,
                        colour=_colour(m),
                        mode="lines+markers",
                    )
                )
        fs.add(
            f"{d['name']}-{key.split()[0]}",
            ref,
            figure(
                traces,
                title=f"{what[0].upper() + what[1:]}: {d['title']}",
                x=axis_title(x_name, unit),
                y=axis_title(what, y_unit),
                height=340,
            ),
        )


def _cogging(fs: FigureSet, d: Mapping[str, Any]) -> None:
    cols = list(d["columns"])
    rows = [list(r) for r in d["rows"]]
    h = [int(r[0]) for r in rows]
    for key, what, y_unit in (
        ("pulsating %", "pulsating torque", "% of full scale"),
        ("current increase %", "current increase over MCM", "%"),
    ):
        traces = []
        for m in PRCW:
            c = f"{m.upper()} {key}"
            if c in cols:
                i = cols.index(c)
                y = np.array([np.nan if r[i] is None else r[i] for r in rows], dtype=float)
                if key.startswith("current"):  # log axis: the FDM's current reaches ~1e5 %
                    y = np.where(y > 0, y, np.nan)
                traces.append(
                    line(
                        h,
                        y,
                        m.upper(),
                        x_label="cogging harmonic",
                        x_unit="electrical order",
                        y_label=what,
                        y_unit=y_unit,
                        colour=_colour(m),
                        mode="lines+markers",
                    )
                )
        fs.add(
            f"fig-4.5-{key.split()[0]}",
            "fig. 4.5",
            figure(
                traces,
                title=f"{what[0].upper() + what[1:]} compensating 1 Nm of cogging at one harmonic "
                "(fig. 4.5)",
                x=axis_title("cogging harmonic", "electrical order"),
                y=axis_title(what, y_unit),
                yaxis_type="log" if key.startswith("current") else "linear",
                yaxis_exponentformat="power",
                height=360,
            ),
        )


def _harmonics(fs: FigureSet, d: Mapping[str, Any]) -> None:
    cols = list(d["columns"])
    rows = [list(r) for r in d["rows"]]
    h = [int(r[0]) for r in rows]
    traces = [
        bars(
            h,
            [r[cols.index(m.upper())] for r in rows],
            m.upper(),
            x_label="harmonic",
            x_unit="electrical order",
            y_label="amplitude",
            y_unit="% of fundamental",
            marker_color=_colour(m),
        )
        for m in PRCW
        if m.upper() in cols
    ]
    fs.add(
        "fig-4.7",
        "fig. 4.7",
        figure(
            traces,
            title="Phase a current harmonics above the 17th, trapezoidal EMF (fig. 4.7)",
            x=axis_title("current harmonic", "electrical order"),
            y=axis_title("amplitude", "% of the fundamental"),
            barmode="group",
        ),
    )


def study_figures(d: Mapping[str, Any]) -> FigureSet:
    """Figures and tables of one chapter 4 study document (``StudyResult.to_dict()``)."""
    name = d.get("name")
    if name not in THESIS_REF:
        raise ValueError(f"unknown study {name!r}; known: {sorted(THESIS_REF)}")
    ref = THESIS_REF[name]
    fs = FigureSet()
    _table_with_thesis(fs, d, ref)
    if name in ("table-4.1", "table-4.2"):
        _performance(fs, d, ref, "fig. 4.1" if name == "table-4.1" else "fig. 4.2")
    elif name == "table-4.3":
        _star(fs, d)
    elif name in ("fig-4.3", "fig-4.4"):
        _sweep(fs, d, ref)
    elif name == "fig-4.5":
        _cogging(fs, d)
    elif name == "fig-4.7":
        _harmonics(fs, d)
    return fs


def studies_figures(docs: Mapping[str, Mapping[str, Any]]) -> FigureSet:
    """Every study's figures and tables, in the thesis's order."""
    fs = FigureSet()
    for name in THESIS_REF:
        if name in docs:
            fs.extend(study_figures(docs[name]))
    return fs


def job_figures(job: StoredJob) -> FigureSet:
    """A ``study`` job's figures: its summary, with every array it stores as the
    document's ``series``."""
    doc = dict(job.summary())
    doc["series"] = {k: v.tolist() for k, v in job.all_arrays().items()}
    return study_figures(doc)
