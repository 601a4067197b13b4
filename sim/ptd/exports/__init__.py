"""Exports of a calibration for firmware, one module per format (docs/exports.md).

Every export is aligned to the device (:class:`~.alignment.Alignment`). The formats, in
the order :data:`FORMATS` lists them:

- ``currents-csv`` (:mod:`.currents_csv`): the calibrated per-phase tables in A and in
  ADC counts, one row per set-point and device encoder state.
- ``currents-h`` (:mod:`.currents_h`): a C99 / C++ header with the same tables.
- ``odrive`` (:mod:`.odrive`): ODrive 0.5.x's anticogging map (Nm, float[3600]).
- ``moteus`` (:mod:`.moteus`): ``conf set`` lines of moteus's q-current cogging table.
- ``ax8000`` (:mod:`.ax8000`): at most 10 coefficient sets ``(n, r, phi)`` of the
  Beckhoff AX8000's cogging compensation.
- ``ax8000-startup`` (:mod:`.ax8000_startup`): the same sets as CoE writes for the drive's
  startup list.
- ``ax8000-check`` (:mod:`.ax8000_check`): the startup list of the one-run check of the
  drive's conventions.

:data:`BUILTIN` is the one list of the formats; each module's ``EXPORT`` is in it, and
:func:`render_export` looks a format up by its name.
"""

from __future__ import annotations

from pathlib import Path

from ..compensate import Calibration
from . import ax8000, ax8000_check, ax8000_startup, currents_csv, currents_h, moteus, odrive
from .alignment import NO_ALIGNMENT, Alignment
from .ax8000 import AX8000_MAX_SETS
from .base import ExportFile, ExportFormat, ExportOptions

BUILTIN: tuple[ExportFormat, ...] = (
    currents_csv.EXPORT,
    currents_h.EXPORT,
    odrive.EXPORT,
    moteus.EXPORT,
    ax8000.EXPORT,
    ax8000_startup.EXPORT,
    ax8000_check.EXPORT,
)
"""The export formats, in the order the command line and the API list them."""

EXPORTS: dict[str, ExportFormat] = {e.name: e for e in BUILTIN}
FORMATS: tuple[str, ...] = tuple(EXPORTS)
"""The export formats' names."""


def get_export(fmt: str) -> ExportFormat:
    """The export format ``fmt``; ValueError naming the formats otherwise."""
    try:
        return EXPORTS[fmt]
    except KeyError:
        raise ValueError(
            f"format: unknown export format {fmt!r}; choose one of {FORMATS}"
        ) from None


def render_export(
    cal: Calibration,
    fmt: str,
    *,
    alignment: Alignment = NO_ALIGNMENT,
    n_terms: int = AX8000_MAX_SETS,
    convention: str = "sin",
    channel: str = "A",
) -> ExportFile:
    """One export format (see the module docstring) as text, with notes for the user.

    Parameters
    ----------
    cal : Calibration
        The calibration; its cogging estimate ``tau_cog*`` (Nm) and tables (A).
    fmt : str
        One of :data:`FORMATS`.
    alignment : Alignment
        The device's position zero and direction against the calibration's.
    n_terms : int
        AX8000 coefficient sets, 1–10 (the largest harmonics).
    convention : str
        AX8000 form of a set: ``sin``, ``cos``, ``neg-sin`` or ``neg-cos``.
    channel : str
        AX8000 drive channel, ``A`` (0x32CB) or ``B`` (0x36CB).

    Raises
    ------
    ValueError
        Unknown format, a table outside the ADC's range, an offset that is not a whole
        number of states for the current tables, options outside the drive's ranges.
    """
    export = get_export(fmt)
    options = ExportOptions(
        alignment=alignment, n_terms=n_terms, convention=convention, channel=channel
    )
    return export.render(cal, options)


def export_calibration(
    cal: Calibration,
    fmt: str,
    path,
    *,
    alignment: Alignment = NO_ALIGNMENT,
    n_terms: int = AX8000_MAX_SETS,
    convention: str = "sin",
    channel: str = "A",
) -> Path:
    """Write one export format (see the module docstring) and return its path."""
    out = render_export(
        cal, fmt, alignment=alignment, n_terms=n_terms, convention=convention, channel=channel
    )
    path = Path(path)
    path.write_text(out.text)
    return path


__all__ = [
    "AX8000_MAX_SETS",
    "BUILTIN",
    "EXPORTS",
    "FORMATS",
    "NO_ALIGNMENT",
    "Alignment",
    "ExportFile",
    "ExportFormat",
    "ExportOptions",
    "export_calibration",
    "get_export",
    "render_export",
]
