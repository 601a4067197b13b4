"""Checks shared by the figure tests (no tests here): what every chart must carry."""

from __future__ import annotations

import json
import re

import numpy as np
import plotly.graph_objects as go

from ripplelab.figures import FigureSet, values

THESIS_REF = re.compile(r"(fig\.|figs|Table|Tables|§|eq\.|appendix)")
UNIT = re.compile(r"\(.+\)")


def axis_titles(layout: dict) -> list[tuple[str, str]]:
    """(axis name, title) of every axis a figure draws: x/y, or a 3-D scene's x/y/z."""
    out = []
    has_scene_trace = False
    for name, ax in layout.items():
        if re.fullmatch(r"[xy]axis\d*", name):
            out.append((name, ((ax.get("title") or {}).get("text")) or ""))
        if re.fullmatch(r"scene\d*", name):
            has_scene_trace = True
            for a in ("xaxis", "yaxis", "zaxis"):
                out.append((f"{name}.{a}", ((ax.get(a) or {}).get("title") or {}).get("text", "")))
    return out if out or has_scene_trace else [("xaxis", ""), ("yaxis", "")]


def check_figure_set(fs: FigureSet) -> dict:
    """Every chart: a title naming its thesis figure/table, units on every axis, named
    traces with hover values and real data; valid plotly JSON. Returns the JSON."""
    d = json.loads(json.dumps(fs.to_dict(), allow_nan=False))
    assert d["figures"] or d["tables"]
    for f in d["figures"]:
        title = f["title"]
        assert THESIS_REF.search(title), f"{f['key']}: title names no thesis figure: {title!r}"
        assert f["thesis"], f["key"]
        fig = f["figure"]
        for name, t in axis_titles(fig["layout"]):
            assert UNIT.search(t), f"{f['key']}: axis {name} has no unit: {t!r}"
        assert fig["data"], f"{f['key']}: no traces"
        for tr in fig["data"]:
            assert tr.get("name"), f"{f['key']}: a trace without a name"
            assert "%{" in tr.get("hovertemplate", ""), f"{f['key']}: no hover values"
            for k in ("x", "y", "z"):
                if k in tr and not isinstance(tr[k], list):
                    a = values(tr[k])
                    assert a.size and np.any(np.isfinite(a)), f"{f['key']}: empty {k}"
        go.Figure(fig)  # plotly validates every property of the JSON
    for t in d["tables"]:
        assert t["columns"] and all(len(r) == len(t["columns"]) for r in t["rows"]), t["key"]
    return d


def trace(d: dict, key: str, name: str) -> dict:
    """A trace of a figure of a FigureSet's JSON, by figure key and trace name; a member of
    a bundle (one trace of several lines, each point's member named in its ``text``) as
    the points of that member."""
    for f in d["figures"]:
        if f["key"] == key:
            for tr in f["figure"]["data"]:
                if tr["name"] == name:
                    return tr
            for tr in f["figure"]["data"]:
                text = tr.get("text")
                if isinstance(text, list) and name in text:
                    at = np.flatnonzero(np.asarray(text, dtype=object) == name)
                    return {**tr, "name": name, "x": values(tr["x"])[at], "y": values(tr["y"])[at]}
            raise KeyError(f"{key}: no trace {name!r}: {[t['name'] for t in f['figure']['data']]}")
    raise KeyError(f"no figure {key!r}: {[f['key'] for f in d['figures']]}")


def figure_of(d: dict, key: str) -> dict:
    for f in d["figures"]:
        if f["key"] == key:
            return f
    raise KeyError(f"no figure {key!r}: {[f['key'] for f in d['figures']]}")


def table_of(d: dict, key: str) -> dict:
    for t in d["tables"]:
        if t["key"] == key:
            return t
    raise KeyError(f"no table {key!r}: {[t['key'] for t in d['tables']]}")
