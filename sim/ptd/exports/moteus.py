"""``moteus``: ``conf set`` lines for ``moteus_tool --write-config``.

``motor.cogging_dq_scale`` (float, A) and ``motor.cogging_dq_comp.0`` .. ``.1023`` (int8):
the q-axis current = entry × scale at ``i/1024`` of the commutation encoder's turn,
linearly interpolated by the firmware; then ``conf write``. The current is
``-tau_cog* / K_t`` with ``K_t = 3/2 mean(k_q)`` (eq. 2.42), the scale ``max|i_q| / 127``.
"""

from __future__ import annotations

import numpy as np

from ..compensate import Calibration
from ..firmware import MOTEUS_TABLE_SIZE
from .alignment import NO_ALIGNMENT, Alignment, alignment_note, device_table
from .base import ExportFile, ExportFormat, ExportOptions, cogging_compensation


def moteus_table(
    current_A: np.ndarray, alignment: Alignment = NO_ALIGNMENT
) -> tuple[float, np.ndarray]:
    """moteus's cogging table: (scale A, int8[1024]), q current = entry × scale at i/1024.

    moteus interpolates linearly between entries i and i+1 over ``[i, i+1)/1024`` of the
    commutation encoder's turn, so entry i is the value at ``i/1024``.
    """
    phi = np.arange(MOTEUS_TABLE_SIZE) / MOTEUS_TABLE_SIZE
    c = device_table(np.asarray(current_A, dtype=float), phi, alignment)
    peak = float(np.max(np.abs(c)))
    scale = float(np.float32(peak / 127.0)) if peak > 0 else 0.0
    q = (
        np.zeros(MOTEUS_TABLE_SIZE, np.int8)
        if scale == 0
        else np.clip(np.rint(c / scale), -127, 127).astype(np.int8)
    )
    return scale, q


def render(cal: Calibration, options: ExportOptions) -> ExportFile:
    """The configuration lines, with the table's scale and how to load it."""
    kt = cal.torque_constant()
    scale, q = moteus_table(cogging_compensation(cal) / kt, options.alignment)
    lines = [f"conf set motor.cogging_dq_scale {_positional(scale)}"]
    lines += [f"conf set motor.cogging_dq_comp.{i} {int(v)}" for i, v in enumerate(q)]
    lines.append("conf write")
    return ExportFile(
        text="\n".join(lines) + "\n",
        notes=(
            alignment_note(options.alignment),
            f"q current = entry × {_positional(scale)} A; K_t = {kt:.6g} Nm/A (eq. 2.42)",
            "load with: moteus_tool -t ID --write-config FILE (moteus firmware/v1.0.0); "
            "moteus applies it in the position modes only",
        ),
    )


EXPORT = ExportFormat(name="moteus", render=render)


def _positional(x: float) -> str:
    """A float32 value in positional notation (no exponent for the device's parser)."""
    return np.format_float_positional(np.float32(x), unique=True, trim="0")
