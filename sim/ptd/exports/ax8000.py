"""``ax8000``: cogging compensation as the Beckhoff AX8000's coefficient sets.

CSV ``order,amplitude_Nm,phase_deg``: at most 10 coefficient sets (Coef 0–9) of
``-tau_cog*(psi) = sum r sin(n psi + phi)``, n an integer 0–200 (mechanical orders), phi
in [0, 360)°, r >= 0 Nm, the largest first. The same sets as the drive's startup list are
:mod:`.ax8000_startup`; the one-run check of the drive's conventions :mod:`.ax8000_check`.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field

import numpy as np

from ..compensate import Calibration
from ..firmware import AX8000_CONVENTIONS, AX8000Conventions
from .alignment import NO_ALIGNMENT, Alignment, alignment_note, device_table
from .base import ExportFile, ExportFormat, ExportOptions, cogging_compensation
from .fourier import fourier_terms, from_fourier_terms

AX8000_MAX_SETS = 10
AX8000_MAX_ORDER = 200


_CONVENTION_SHIFT = {"sin": 0.0, "cos": -90.0, "neg-sin": 180.0, "neg-cos": 90.0}
"""Phase added to a sine-form term so that ``sign·f(n psi + phi)`` gives it back."""


@dataclass(frozen=True, kw_only=True, slots=True)
class AX8000Terms:
    """Coefficient sets for the AX8000 and what they leave of the compensation.

    Parameters
    ----------
    terms : list of (int, float, float)
        ``(n, r Nm, phi deg)`` per set, Coef 0 first (the largest).
    residual_rel : float
        RMS of ``-tau_cog*`` minus the sets' sum, over RMS of ``-tau_cog*``.
    convention : str
        The form the phases are written for (``sin``, ``cos``, ``neg-sin``, ``neg-cos``).
    """

    terms: list = field(default_factory=list)
    residual_rel: float = 0.0
    convention: str = "sin"


def ax8000_terms(
    comp: np.ndarray,
    alignment: Alignment = NO_ALIGNMENT,
    *,
    n_terms: int = AX8000_MAX_SETS,
    convention: str = "sin",
) -> AX8000Terms:
    """The ``n_terms`` largest harmonics (orders 1–200) of the compensation on the device.

    ``comp`` is ``-tau_cog*`` (Nm) over the calibration's encoder states; it is aligned
    to the device, split into sine terms, and each phase shifted for ``convention``.
    """
    if not 1 <= int(n_terms) <= AX8000_MAX_SETS:
        raise ValueError(f"the AX8000 holds 1 to {AX8000_MAX_SETS} coefficient sets, got {n_terms}")
    if convention not in AX8000_CONVENTIONS:
        raise ValueError(
            f"convention must be one of {tuple(AX8000_CONVENTIONS)}, got {convention!r}"
        )
    comp = np.asarray(comp, dtype=float)
    n = comp.size
    dev = device_table(comp, np.arange(n) / n, alignment)
    allowed = [t for t in fourier_terms(dev, n_terms=None, rel_tol=0.0) if t[0] <= AX8000_MAX_ORDER]
    chosen = allowed[: int(n_terms)]
    rebuilt = from_fourier_terms(chosen, n)
    dev0 = dev - dev.mean()
    denom = float(np.sqrt(np.mean(dev0**2)))
    resid = float(np.sqrt(np.mean((dev0 - rebuilt) ** 2)) / denom) if denom > 0 else 0.0
    shift = _CONVENTION_SHIFT[convention]
    out = []
    for m, a, ph in chosen:
        p = round(float(np.mod(ph + shift, 360.0)), 6)
        out.append((int(m), float(a), 0.0 if p >= 360.0 else p))
    return AX8000Terms(terms=out, residual_rel=resid, convention=convention)


def ax8000_alignment(
    check: AX8000Conventions, alignment: Alignment = NO_ALIGNMENT
) -> tuple[Alignment, str]:
    """Export options that fit a drive whose conventions the one-run check decoded.

    ``alignment`` relates the drive's *position actual value* to the calibration (found
    as for any drive); ``check`` relates the drive's cogging angle to that position. The
    cogging angle is ``psi = dir (phi - zero)``; exporting with offset ``dir (X - zero)``,
    reverse ``sigma·dir = -1`` and the form's sign times ``dir`` gives the drive
    ``sigma·(-tau_cog*)(sigma (phi - X))`` on its position phi.
    """
    if check.basis != "mechanical":
        raise ValueError(
            "the drive reads the orders as electrical: the export writes mechanical orders"
        )
    d = int(check.direction)
    offset = d * (alignment.offset_deg - check.zero_deg)
    reverse = (alignment.sign * d) < 0
    form = check.convention.removeprefix("neg-")
    sign = (-1 if check.convention.startswith("neg-") else 1) * d
    return Alignment(offset_deg=offset, reverse=reverse), ("neg-" if sign < 0 else "") + form


def ax8000_sets(cal: Calibration, options: ExportOptions) -> tuple[AX8000Terms, tuple[str, ...]]:
    """The coefficient sets of a calibration on the device, and the export's notes."""
    res = ax8000_terms(
        cogging_compensation(cal),
        options.alignment,
        n_terms=options.n_terms,
        convention=options.convention,
    )
    notes = (
        alignment_note(options.alignment),
        f"{len(res.terms)} coefficient sets ({options.convention} form) leave "
        f"{100 * res.residual_rel:.2f} % RMS of the cogging compensation",
        "the drive's sine/cosine, sign and angle zero are undocumented: run the "
        "ax8000-check startup list once (docs/exports.md)",
    )
    return res, notes


def render(cal: Calibration, options: ExportOptions) -> ExportFile:
    """The coefficient sets as CSV, Coef 0 (the largest) first."""
    res, notes = ax8000_sets(cal, options)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["order", "amplitude_Nm", "phase_deg"])
    for m, a, ph in res.terms:
        w.writerow([m, f"{a:.9g}", f"{ph:.6f}"])
    return ExportFile(text=buf.getvalue(), notes=notes)


EXPORT = ExportFormat(name="ax8000", render=render)
