"""``ax8000-startup``: the AX8000's coefficient sets as CoE writes for its startup list.

``index,subindex,name,datatype,value``: object 0x32CB (channel A) or 0x36CB (channel B),
'SynchronousMotor cogging compensation'.
"""

from __future__ import annotations

import csv
import io
import math

from ..compensate import Calibration
from .ax8000 import AX8000_MAX_ORDER, AX8000_MAX_SETS, ax8000_sets
from .base import ExportFile, ExportFormat, ExportOptions

AX8000_OBJECT = {"A": 0x32CB, "B": 0x36CB}
"""Beckhoff AX8xxx object 'SynchronousMotor cogging compensation' per channel."""
AX8000_SOURCE_STARTUP_LIST = 3
"""0x32CB:01 Cogging compensation control: 3 = Use_startuplist_cogging_comp_para."""


def ax8000_startup_rows(terms, *, gain: float = 1.0, channel: str = "A") -> list[tuple]:
    """CoE writes ``(index, subindex, name, datatype, value)`` of coefficient sets.

    0x32CB:01 = 3 (the startup list's parameters), 0x32CB:02 the gain (0–2), then Coef
    k's n, phi, r at subindices 0x07 + 3k, 0x08 + 3k, 0x09 + 3k; sets beyond ``terms`` are
    written as zero so that none is left from an earlier list.
    """
    if channel not in AX8000_OBJECT:
        raise ValueError(f"channel must be A or B, got {channel!r}")
    if not (math.isfinite(gain) and 0.0 <= gain <= 2.0):
        raise ValueError(f"the AX8000's cogging compensation gain is 0.0–2.0, got {gain!r}")
    if len(terms) > AX8000_MAX_SETS:
        raise ValueError(f"at most {AX8000_MAX_SETS} coefficient sets, got {len(terms)}")
    obj = AX8000_OBJECT[channel]
    rows = [
        (obj, 0x01, "Cogging compensation control", "INT16", str(AX8000_SOURCE_STARTUP_LIST)),
        (obj, 0x02, "Cogging compensation gain", "REAL32", f"{gain:.9g}"),
    ]
    for k in range(AX8000_MAX_SETS):
        n, r, ph = terms[k] if k < len(terms) else (0, 0.0, 0.0)
        if not (0 <= int(n) <= AX8000_MAX_ORDER and r >= 0 and 0.0 <= ph <= 360.0):
            raise ValueError(f"coefficient set {k} ({n}, {r}, {ph}) is outside the drive's ranges")
        base = 0x07 + 3 * k
        rows += [
            (obj, base, f"Cogging compensation Coef {k} n", "UINT32", str(int(n))),
            (obj, base + 1, f"Cogging compensation Coef {k} phi", "REAL32", f"{ph:.6f}"),
            (obj, base + 2, f"Cogging compensation Coef {k} r", "REAL32", f"{r:.9g}"),
        ]
    return rows


def startup_list_csv(rows) -> str:
    """The startup list's CSV of CoE writes ``(index, subindex, name, datatype, value)``."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["index", "subindex", "name", "datatype", "value"])
    for obj, sub, name, dt, val in rows:
        w.writerow([f"0x{obj:04X}", f"0x{sub:02X}", name, dt, val])
    return buf.getvalue()


def render(cal: Calibration, options: ExportOptions) -> ExportFile:
    """The startup list of the coefficient sets on ``options.channel``."""
    res, notes = ax8000_sets(cal, options)
    rows = ax8000_startup_rows(res.terms, channel=options.channel)
    return ExportFile(text=startup_list_csv(rows), notes=notes)


EXPORT = ExportFormat(name="ax8000-startup", render=render)
