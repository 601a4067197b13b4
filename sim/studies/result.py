"""Plain result object of a study: a table, the thesis's numbers beside it, and series."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..plain import plain


def _plain(x):
    """JSON-able copy: arrays to lists, numpy scalars to Python, NaN/inf to None."""
    return plain(x, finite=True)


@dataclass(frozen=True, kw_only=True, slots=True)
class StudyResult:
    """What a study returns.

    Parameters
    ----------
    name : str
        Registry name, e.g. ``"table-4.2"``.
    title : str
    section : str
        Thesis section reproduced.
    columns : list of str
    rows : list of list
        The table, one list per row, first entry the row label or x value.
    thesis : dict
        The thesis's published numbers for comparison.
    full_scale : str
        What the pulsating-torque percentages are relative to.
    units : str
        What the table's numbers are, when not pulsating torque and current increase.
    notes : list of str
        Definitions used and differences from the thesis.
    series : dict of str to list
        Curves for plotting (e.g. one electrical revolution of current).
    """

    name: str
    title: str
    section: str
    columns: list
    rows: list
    thesis: dict = field(default_factory=dict)
    full_scale: str = ""
    units: str = ""
    notes: list = field(default_factory=list)
    series: dict = field(default_factory=dict)

    def to_dict(self, *, series: bool = True) -> dict:
        """JSON-able data."""
        d = {
            "name": self.name,
            "title": self.title,
            "section": self.section,
            "columns": list(self.columns),
            "rows": _plain(self.rows),
            "thesis": _plain(self.thesis),
            "full_scale": self.full_scale,
            "units": self.units,
            "notes": list(self.notes),
        }
        if series:
            d["series"] = _plain(self.series)
        return d

    def column(self, name: str) -> list:
        """One column of the table by its header."""
        i = self.columns.index(name)
        return [r[i] for r in self.rows]

    def cell(self, row_label, column: str):
        """The value in the row whose first entry is ``row_label``."""
        i = self.columns.index(column)
        for r in self.rows:
            if r[0] == row_label:
                return r[i]
        raise KeyError(row_label)

    def to_text(self) -> str:
        """A fixed-width table for the terminal."""

        def fmt(v):
            if isinstance(v, float):
                return "nan" if math.isnan(v) else f"{v + 0.0:.2f}".replace("-0.00", "0.00")
            return str(v)

        table = [list(map(str, self.columns))] + [[fmt(v) for v in r] for r in self.rows]
        widths = [max(len(r[i]) for r in table) for i in range(len(self.columns))]
        lines = [f"{self.title}  [{self.section}]"]
        if self.full_scale:
            lines.append(f"pulsating torque in % of {self.full_scale}")
        if self.units:
            lines.append(self.units)
        for j, r in enumerate(table):
            lines.append(
                "  ".join(
                    c.rjust(w) if k else c.ljust(w)
                    for k, (c, w) in enumerate(zip(r, widths, strict=True))
                )
            )
            if j == 0:
                lines.append("  ".join("-" * w for w in widths))
        if self.thesis:
            lines.append("thesis:")
            for k, v in self.thesis.items():
                lines.append(f"  {k}: {v}")
        for n in self.notes:
            lines.append(f"note: {n}")
        return "\n".join(lines)
