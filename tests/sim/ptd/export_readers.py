"""Readers of the exports for the tests: each export read back as its device holds it.

The firmware reads the exports itself; these readers parse them back so that the tests
can compare each one with the calibration it came from.
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np

from ripplelab.sim.ptd.exports.ax8000 import AX8000_MAX_SETS
from ripplelab.sim.ptd.exports.ax8000_startup import AX8000_OBJECT
from ripplelab.sim.ptd.firmware import moteus_tables, moteus_write_config


def read_currents_csv(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read a ``currents-csv`` export: (tau_ref (n_sp,), I (n_sp, n, 3) A, counts)."""
    with Path(path).open(newline="") as f:
        rows = list(csv.DictReader(f))
    taus = list(dict.fromkeys(float(r["tau_ref"]) for r in rows))
    n = len(rows) // len(taus)
    I = np.array([[float(r[c]) for c in ("i_a", "i_b", "i_c")] for r in rows]).reshape(-1, n, 3)
    C = np.array([[int(r[c]) for c in ("adc_a", "adc_b", "adc_c")] for r in rows])
    return np.array(taus), I, C.reshape(-1, n, 3)


def read_c_header(path) -> tuple[np.ndarray, np.ndarray]:
    """Read the arrays of a ``currents-h`` export back: (I (n_sp, n, 3) A, counts)."""
    text = Path(path).read_text()
    n_sp = int(re.search(r"#define PTD_N_SETPOINTS (\d+)", text).group(1))
    n = int(re.search(r"#define PTD_N_ENC (\d+)", text).group(1))

    def block(name: str) -> np.ndarray:
        body = text.split(name, 1)[1].split("};", 1)[0].split("=", 1)[1]
        vals = re.findall(r"[-+]?\d*\.?\d+(?:[eE][-+]?\d+)?", body)
        return np.array([float(v) for v in vals]).reshape(n_sp, n, 3)

    return block("ptd_i_ref_A["), block("ptd_i_ref_adc[")


def read_odrive(path) -> np.ndarray:
    """Read an ``odrive`` export's map (Nm)."""
    return np.asarray(json.loads(Path(path).read_text())["cogging_map"], dtype=float)


def read_moteus(path) -> tuple[float, np.ndarray]:
    """Read a ``moteus`` export as the device holds it: (scale, int8[1024])."""
    return moteus_tables(moteus_write_config(Path(path).read_text()))


def read_ax8000(path) -> list[tuple[int, float, float]]:
    """Read an ``ax8000`` export's coefficient sets ``(n, r, phi_deg)``."""
    with Path(path).open(newline="") as f:
        rows = list(csv.DictReader(f))
    return [(int(r["order"]), float(r["amplitude_Nm"]), float(r["phase_deg"])) for r in rows]


def read_ax8000_startup(path) -> dict[tuple[int, int], str]:
    """Read an ``ax8000-startup`` / ``ax8000-check`` list: ``{(index, subindex): value}``."""
    with Path(path).open(newline="") as f:
        return {
            (int(r["index"], 16), int(r["subindex"], 16)): r["value"] for r in csv.DictReader(f)
        }


def startup_terms(writes: dict[tuple[int, int], str], channel: str = "A"):
    """The coefficient sets ``(n, r, phi)`` and gain a startup list writes (sets with n > 0)."""
    obj = AX8000_OBJECT[channel]
    terms = []
    for k in range(AX8000_MAX_SETS):
        b = 0x07 + 3 * k
        n = int(writes[(obj, b)])
        if n > 0:
            terms.append((n, float(writes[(obj, b + 2)]), float(writes[(obj, b + 1)])))
    return terms, float(writes[(obj, 0x02)])
