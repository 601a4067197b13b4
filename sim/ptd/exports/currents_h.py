"""``currents-h``: a C99 / C++ header with the calibrated tables (§6.4.3).

The tables of ``currents-csv`` as ``float`` (A) and ``uint16_t`` (ADC counts) arrays
``[N_SETPOINTS][N_ENC][3]``, the DSP's lookup form: ``static const``, marked unused for
GCC and Clang, behind an include guard.
"""

from __future__ import annotations

import numpy as np

from ..compensate import Calibration, to_adc
from .alignment import Alignment, aligned_currents, alignment_note, reversed_currents_note
from .base import ExportFile, ExportFormat, ExportOptions


def render(cal: Calibration, options: ExportOptions) -> ExportFile:
    """The header of the tables by device state."""
    alignment = options.alignment
    taus, I = aligned_currents(cal, alignment)
    counts = to_adc(I, counts_per_A=cal.counts_per_A, offset=cal.offset_counts)
    notes = (alignment_note(alignment), *reversed_currents_note(cal, alignment))
    return ExportFile(text=c_header(cal, taus, I, counts, alignment), notes=notes)


EXPORT = ExportFormat(name="currents-h", render=render)


def _c_float(v: float) -> str:
    """A C float literal: ``1.0f``, ``-2.5e-07f`` (``1f`` is not one)."""
    s = f"{float(np.float32(v)):.9g}"
    if "e" not in s and "." not in s:
        s += ".0"
    return s + "f"


def _c_array(values, fmt) -> str:
    return ", ".join(fmt(v) for v in values)


def c_header(
    cal: Calibration, taus, I: np.ndarray, counts: np.ndarray, alignment: Alignment
) -> str:
    """The header's text: tables ``I`` (A) and ``counts`` by set-point ``taus`` (Nm) and
    device encoder state, with the calibration and the alignment in its comment."""
    n_sp, n = I.shape[:2]
    out = [
        "/* ripplelab PTD calibration (Heins 2008, eq. 5.15): reference current tables",
        f" * method {cal.method}{'*' if cal.star else ''}, P = {cal.P}, sensor {cal.sensor};",
        f" * alpha = {np.array2string(cal.alpha, precision=6)},"
        f" beta = {np.array2string(cal.beta, precision=6)} A;",
        f" * ADC: {cal.counts_per_A} counts/A about {cal.offset_counts} counts (eqs 7.16, 7.19).",
        " * Indexed [set-point][device encoder state][phase a, b, c]; state 0 of the",
        f" * calibration is device state {round(alignment.offset_turns * n) % n}"
        + (
            ", the states run reversed and the set-points are the torque along the"
            " device's direction (-tau_ref of the calibration)."
            if alignment.reverse
            else "."
        ),
        " * C99 and C++: static const tables, marked unused for GCC and Clang. */",
        "#ifndef RIPPLELAB_PTD_TABLES_H",
        "#define RIPPLELAB_PTD_TABLES_H",
        "#include <stdint.h>",
        "#if defined(__GNUC__) || defined(__clang__)",
        "#define PTD_TABLE_ATTR __attribute__((unused))",
        "#else",
        "#define PTD_TABLE_ATTR",
        "#endif",
        f"#define PTD_N_SETPOINTS {n_sp}",
        f"#define PTD_N_ENC {n}",
        "static const float ptd_tau_ref_Nm[PTD_N_SETPOINTS] PTD_TABLE_ATTR = "
        f"{{{_c_array(taus, _c_float)}}};",
        "static const float ptd_i_ref_A[PTD_N_SETPOINTS][PTD_N_ENC][3] PTD_TABLE_ATTR = {",
    ]
    for s in range(n_sp):
        rows = ",\n".join(f"  {{{_c_array(r, _c_float)}}}" for r in I[s])
        out.append(f" {{\n{rows}\n }}" + ("," if s < n_sp - 1 else ""))
    out.append("};")
    out.append(
        "static const uint16_t ptd_i_ref_adc[PTD_N_SETPOINTS][PTD_N_ENC][3] PTD_TABLE_ATTR = {"
    )
    for s in range(n_sp):
        rows = ",\n".join(f"  {{{_c_array(r, lambda c: f'{int(c):d}u')}}}" for r in counts[s])
        out.append(f" {{\n{rows}\n }}" + ("," if s < n_sp - 1 else ""))
    out.append("};")
    out.append("#endif /* RIPPLELAB_PTD_TABLES_H */")
    return "\n".join(out) + "\n"
