"""``--plot FILE.html``: the dashboard's figures of a command's result as one offline HTML
file (plotly's own export with its bundled script inlined; no network needed to view it)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from ._files import writing


def add_plot_argument(parser) -> None:
    parser.add_argument(
        "--plot",
        metavar="FILE.html",
        default=None,
        help="also write the figures as a self-contained HTML file (works offline)",
    )


def check_plot_path(path: str | None) -> Path | None:
    """The ``--plot`` path, refused before any computation if it cannot be written."""
    if path is None:
        return None
    p = Path(path)
    if p.suffix.lower() not in (".html", ".htm"):
        raise ValueError(f"--plot {path}: the file name must end in .html")
    if not p.parent.is_dir():
        raise ValueError(f"--plot {path}: directory {p.parent} does not exist")
    if p.is_dir():
        raise ValueError(f"--plot {path}: is a directory")
    if not os.access(p.parent, os.W_OK):
        raise ValueError(f"--plot {path}: directory {p.parent} is not writable")
    return p


def write_plot(fs, path: Path | None, title: str) -> None:
    """Write the FigureSet to ``path`` (if given); say so on stderr (stdout may be JSON)."""
    if path is None:
        return
    from ripplelab.figures import write_html

    with writing("--plot", path):
        write_html(fs, path, title)
    print(f"figures written to {path}", file=sys.stderr)
