"""``currents-csv``: the calibrated per-phase tables in A and in ADC counts.

``tau_ref,encoder,i_a,i_b,i_c,adc_a,adc_b,adc_c``, one row per set-point and device
encoder state (eq. 5.15; the counts of eqs 7.16, 7.19).
"""

from __future__ import annotations

import csv
import io

from ..compensate import Calibration, to_adc
from .alignment import aligned_currents, alignment_note, reversed_currents_note
from .base import ExportFile, ExportFormat, ExportOptions

COLUMNS = ("tau_ref", "encoder", "i_a", "i_b", "i_c", "adc_a", "adc_b", "adc_c")


def render(cal: Calibration, options: ExportOptions) -> ExportFile:
    """The tables by device state, labelled with the set-points along the device."""
    alignment = options.alignment
    taus, I = aligned_currents(cal, alignment)
    counts = to_adc(I, counts_per_A=cal.counts_per_A, offset=cal.offset_counts)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(list(COLUMNS))
    for s, t in enumerate(taus):
        for e in range(cal.n_enc):
            w.writerow(
                [
                    f"{t:.6g}",
                    e,
                    *(f"{v:.9g}" for v in I[s, e]),
                    *(int(c) for c in counts[s, e]),
                ]
            )
    notes = (
        f"tables by device state, {alignment_note(alignment)}",
        *reversed_currents_note(cal, alignment),
    )
    return ExportFile(text=buf.getvalue(), notes=notes)


EXPORT = ExportFormat(name="currents-csv", render=render)
