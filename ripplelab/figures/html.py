"""A FigureSet as one self-contained HTML page: the CLI's ``--plot FILE.html`` (plotly's
own export with its bundle inlined once, the tables above the charts; works offline)."""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

import plotly.graph_objects as go

from ._common import FigureSet, Table, cell


def _table_html(t: Table) -> str:
    def fmt(v: Any) -> str:
        v = cell(v)
        if v is None:
            return "–"
        if isinstance(v, float):
            return f"{v:.4g}"
        return html.escape(str(v))

    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in t.columns)
    body = "".join("<tr>" + "".join(f"<td>{fmt(v)}</td>" for v in r) + "</tr>" for r in t.rows)
    return (
        f"<h2>{html.escape(t.title)}</h2><table><thead><tr>{head}</tr></thead>"
        f"<tbody>{body}</tbody></table>"
    )


def to_html(fs: FigureSet, title: str) -> str:
    """One self-contained HTML page of a FigureSet: the plotly bundle inlined once."""
    parts = []
    for k, c in enumerate(fs.figures):
        parts.append(
            c.figure.to_html(
                full_html=False,
                include_plotlyjs=(k == 0),
                include_mathjax=False,
                config={"displaylogo": False, "responsive": True},
            )
        )
    if not fs.figures:  # tables only: still a plotly page, for one format
        parts.append(go.Figure().to_html(full_html=False, include_plotlyjs=True))
    tables = "".join(_table_html(t) for t in fs.tables)
    style = (
        "body{font-family:sans-serif;margin:1.5em;max-width:1200px}"
        "table{border-collapse:collapse;margin:0 0 1.5em}"
        "td,th{border:1px solid #ccc;padding:2px 8px;text-align:right}"
        "th{background:#f3f3f3}"
    )
    return (
        "<!DOCTYPE html><html><head><meta charset='utf-8'>"
        f"<title>{html.escape(title)}</title><style>{style}</style></head><body>"
        f"<h1>{html.escape(title)}</h1>{tables}{''.join(parts)}</body></html>"
    )


def write_html(fs: FigureSet, path: str | Path, title: str) -> Path:
    """Write :func:`to_html` to ``path`` (the CLI's ``--plot FILE.html``)."""
    p = Path(path)
    p.write_text(to_html(fs, title), encoding="utf-8")
    return p
