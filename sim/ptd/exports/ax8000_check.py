"""``ax8000-check``: the startup list of the one-run check of the AX8000's conventions.

The sets :data:`sim.ptd.firmware.AX8000_CHECK_TERMS` (and the compensation's main order,
which refines the angle zero), each of the compensation's RMS amplitude; the logged run
is decoded by :func:`sim.ptd.firmware.decode_ax8000_check`. Not aligned: the sets measure
the drive's own cogging angle.
"""

from __future__ import annotations

import numpy as np

from ..compensate import Calibration
from ..firmware import AX8000_CHECK_TERMS
from .alignment import NO_ALIGNMENT
from .ax8000 import ax8000_terms
from .ax8000_startup import ax8000_startup_rows, startup_list_csv
from .base import ExportFile, ExportFormat, ExportOptions, cogging_compensation


def render(cal: Calibration, options: ExportOptions) -> ExportFile:
    """The check's startup list on ``options.channel``, with how to decode the run."""
    if options.alignment != NO_ALIGNMENT:
        raise ValueError(
            "ax8000-check is not aligned: its sets measure the drive's own cogging angle; "
            "give the encoder offset and direction (encoder_offset / reverse in the API, "
            "--encoder-offset / --reverse on the command line) to the ax8000 and "
            "ax8000-startup exports"
        )
    comp = cogging_compensation(cal)
    r = float(np.sqrt(np.mean(comp**2))) or 0.1
    terms = [(n, r, ph) for n, ph in AX8000_CHECK_TERMS]
    fine = ax8000_terms(comp, n_terms=1).terms[0][0]
    if fine > 3:  # the compensation's main order sets the zero to its period
        terms.append((fine, r, 0.0))
    rows = ax8000_startup_rows(terms, channel=options.channel)
    orders = ", ".join(str(t[0]) for t in terms)
    return ExportFile(
        text=startup_list_csv(rows),
        notes=(
            f"check sets: orders {orders} at phases "
            + ", ".join(f"{t[2]:g}" for t in terms)
            + f"° and r = {r:.4g} Nm each; log 0x3241:0C with the position actual value "
            "over one slow revolution and decode with "
            "ripplelab.sim.ptd.firmware.decode_ax8000_check(position_deg, demand_Nm, "
            f"P={cal.P}" + (f", fine_order={fine})" if fine > 3 else ")"),
        ),
    )


EXPORT = ExportFormat(name="ax8000-check", render=render)
