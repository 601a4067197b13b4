"""``odrive``: ODrive 0.5.x's anticogging map, ``{"cogging_map": float[3600], ...}``.

The map is in Nm, ``-tau_cog*`` sampled at each bin's centre ``(i + 0.5)/3600`` of a turn,
where the firmware reads entry ``i`` (``(int)(pos_estimate · 3600)``, no interpolation).
Stock 0.5.x cannot load it (no writable ``cogging_map``): see :data:`ODRIVE_NOTE`.
"""

from __future__ import annotations

import json

import numpy as np

from ..compensate import Calibration
from ..firmware import ODRIVE_MAP_SIZE
from .alignment import NO_ALIGNMENT, Alignment, alignment_note, device_table
from .base import ExportFile, ExportFormat, ExportOptions

ODRIVE_NOTE = (
    "Stock ODrive firmware 0.5.x cannot load this map: its interface has no writable "
    "cogging_map (fw-v0.5.6 adds controller.get_anticogging_value(index), read-only); only "
    "its own start_anticogging_calibration() fills the map. Load it either with a firmware "
    "that adds a setter (see docs/exports.md) or apply it from the host as a torque "
    "feed-forward, writing map[int(pos_estimate * 3600) % 3600] (Python's int and %) to "
    "axis.controller.input_torque (Nm) in INPUT_MODE_PASSTHROUGH."
)


def odrive_map(tau_cog: np.ndarray, alignment: Alignment = NO_ALIGNMENT) -> np.ndarray:
    """ODrive's ``cogging_map``: float32[3600], Nm, ``-tau_cog*`` at the bins' centres.

    ODrive 0.5.x adds entry ``(int)(pos_estimate·3600) mod 3600`` without interpolation,
    so entry i serves ``[i, i+1)/3600`` of a turn and is sampled at ``(i + 0.5)/3600``.
    """
    phi = (np.arange(ODRIVE_MAP_SIZE) + 0.5) / ODRIVE_MAP_SIZE
    return device_table(-np.asarray(tau_cog, dtype=float), phi, alignment).astype(np.float32)


def render(cal: Calibration, options: ExportOptions) -> ExportFile:
    """The map as JSON, with where it loads and where not."""
    alignment = options.alignment
    m = odrive_map(cal.tau_cog, alignment)
    doc = {
        "cogging_map": [float(v) for v in m],
        "units": "Nm",
        "firmware": "ODrive 0.5.x, checked against fw-v0.5.1 .. fw-v0.5.6 "
        "(Firmware/MotorControl/controller.cpp, Controller::update)",
        "lookup": "torque += cogging_map[mod((int)(pos_estimate * 3600), 3600)] with "
        "pos_estimate the encoder's linear position in turns; no interpolation",
        "sampling": "entry i = -tau_cog* at the centre (i + 0.5)/3600 of its bin",
        "encoder_offset_deg": alignment.offset_deg,
        "reverse": alignment.reverse,
        "loads_into_stock_firmware": False,
        "how_to_load": ODRIVE_NOTE,
    }
    return ExportFile(text=json.dumps(doc), notes=(alignment_note(alignment), ODRIVE_NOTE))


EXPORT = ExportFormat(name="odrive", render=render)
