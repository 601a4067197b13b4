"""The calibration file and exports for firmware (docs/exports.md: loading each one).

Calibration file (JSON, ``"format": "ripplelab-calibration"``, ``"version": 1``): ``P``,
``n_enc``, ``method``, ``star``, ``sensor``, ``alpha`` [3], ``beta`` [3] (A), ``epsilon``
(or null), ``tau_ref`` [n_sp] (Nm), ``tau_cog`` [n_enc] (Nm, the cogging estimate),
``K`` [n_enc][3] (V·s/rad), ``I_ref`` [n_sp][n_enc][3] (A, eq. 5.15), ``adc``
{``counts_per_A``, ``offset``} (eqs 7.16, 7.19), ``residual_rms`` (Nm).

Every export is aligned to the device (:class:`Alignment`): ``offset_deg`` is the
device's position (degrees, mechanical) with the rotor at the calibration's encoder state
0, ``reverse`` says the device's position runs against the calibration's. A device's
positive torque acts along its positive position, so a reversed device gets the torque
(and q-current) tables mirrored *and* negated; per-phase current tables are mirrored, and
their set-points become ``-tau_ref`` (the torque they make along the device's direction).

Exports (``FORMATS``):

- ``currents-csv``: ``tau_ref,encoder,i_a,i_b,i_c,adc_a,adc_b,adc_c`` — the calibrated
  per-phase tables in A and in ADC counts, one row per set-point and device encoder state.
- ``currents-h``: a C99 / C++ header with the same tables as ``float`` and ``uint16_t``
  arrays ``[N_SETPOINTS][N_ENC][3]`` (the DSP's lookup form, §6.4.3).
- ``odrive``: JSON ``{"cogging_map": float[3600], ...}`` — ODrive 0.5.x's anticogging
  map in Nm, ``-tau_cog*`` sampled at each bin's centre ``(i + 0.5)/3600`` of a turn,
  where the firmware reads entry ``i`` (``(int)(pos_estimate · 3600)``, no interpolation).
  Stock 0.5.x cannot load it (no writable ``cogging_map``): see :data:`ODRIVE_NOTE`.
- ``moteus``: ``conf set`` lines for ``moteus_tool --write-config``:
  ``motor.cogging_dq_scale`` (float, A) and ``motor.cogging_dq_comp.0`` .. ``.1023``
  (int8) — the q-axis current = entry × scale at ``i/1024`` of the commutation encoder's
  turn, linearly interpolated by the firmware — then ``conf write``. The current is
  ``-tau_cog* / K_t`` with ``K_t = 3/2 mean(k_q)`` (eq. 2.42), the scale ``max|i_q| / 127``.
- ``ax8000``: CSV ``order,amplitude_Nm,phase_deg`` — at most 10 coefficient sets (Coef
  0–9) of ``-tau_cog*(psi) = sum r sin(n psi + phi)``, n an integer 0–200 (mechanical
  orders), phi in [0, 360)°, r >= 0 Nm, the largest first.
- ``ax8000-startup``: the CoE writes of the same sets for the drive's startup list:
  ``index,subindex,name,datatype,value`` (0x32CB channel A, 0x36CB channel B).
- ``ax8000-check``: the startup list of the one-run convention check
  (:data:`sim.ptd.firmware.AX8000_CHECK_TERMS`, decoded by
  :func:`sim.ptd.firmware.decode_ax8000_check`).
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .compensate import Calibration, to_adc
from .firmware import (
    AX8000_CHECK_TERMS,
    AX8000_CONVENTIONS,
    MOTEUS_TABLE_SIZE,
    ODRIVE_MAP_SIZE,
    AX8000Conventions,
)

FORMAT_NAME = "ripplelab-calibration"
FORMAT_VERSION = 1
FORMATS = (
    "currents-csv",
    "currents-h",
    "odrive",
    "moteus",
    "ax8000",
    "ax8000-startup",
    "ax8000-check",
)
MAX_OFFSET_DEG = 1e6
"""Largest ``|--encoder-offset|`` taken (degrees); the API's query bound is the same."""
AX8000_MAX_SETS = 10
AX8000_MAX_ORDER = 200
AX8000_OBJECT = {"A": 0x32CB, "B": 0x36CB}
"""Beckhoff AX8xxx object 'SynchronousMotor cogging compensation' per channel."""
AX8000_SOURCE_STARTUP_LIST = 3
"""0x32CB:01 Cogging compensation control: 3 = Use_startuplist_cogging_comp_para."""
ODRIVE_NOTE = (
    "Stock ODrive firmware 0.5.x cannot load this map: its interface has no writable "
    "cogging_map (fw-v0.5.6 adds controller.get_anticogging_value(index), read-only); only "
    "its own start_anticogging_calibration() fills the map. Load it either with a firmware "
    "that adds a setter (see docs/exports.md) or apply it from the host as a torque "
    "feed-forward, writing map[int(pos_estimate * 3600) % 3600] (Python's int and %) to "
    "axis.controller.input_torque (Nm) in INPUT_MODE_PASSTHROUGH."
)
# ----------------------------------------------------------------------------------------
# Calibration file


def calibration_to_dict(cal: Calibration) -> dict:
    """The calibration file's content as a plain dict."""
    return {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "P": cal.P,
        "n_enc": cal.n_enc,
        "method": cal.method,
        "star": cal.star,
        "sensor": cal.sensor,
        "alpha": cal.alpha.tolist(),
        "beta": cal.beta.tolist(),
        "epsilon": cal.epsilon,
        "units": cal.units,
        "tau_ref": list(cal.tau_ref),
        "residual_rms": None if not np.isfinite(cal.residual_rms) else cal.residual_rms,
        "adc": {"counts_per_A": cal.counts_per_A, "offset": cal.offset_counts},
        "tau_cog": cal.tau_cog.tolist(),
        "K": cal.K.tolist(),
        "I_ref": cal.I_ref.tolist(),
    }


def save_calibration(cal: Calibration, path) -> None:
    """Write the calibration file (JSON)."""
    Path(path).write_text(json.dumps(calibration_to_dict(cal)))


def load_calibration(path) -> Calibration:
    """Read and check a calibration file."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"calibration {path}: no such file")
    try:
        d = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"calibration {path}: not JSON ({e.msg}, line {e.lineno})") from None
    if not isinstance(d, dict) or d.get("format") != FORMAT_NAME:
        raise ValueError(f"calibration {path}: not a {FORMAT_NAME} file")
    if d.get("version") != FORMAT_VERSION:
        raise ValueError(f"calibration {path}: version {d.get('version')!r} is not supported")
    need = ("P", "method", "star", "sensor", "alpha", "beta", "tau_ref", "tau_cog", "K", "I_ref")
    missing = [k for k in need if k not in d]
    if missing:
        raise ValueError(f"calibration {path}: missing key(s) {', '.join(missing)}")
    try:
        K = np.asarray(d["K"], dtype=float)
        n = K.shape[0]
        I = np.asarray(d["I_ref"], dtype=float)
        cog = np.asarray(d["tau_cog"], dtype=float)
        alpha = np.asarray(d["alpha"], dtype=float)
        beta = np.asarray(d["beta"], dtype=float)
    except (TypeError, ValueError) as e:
        raise ValueError(f"calibration {path}: malformed arrays ({e})") from None
    if K.ndim != 2 or K.shape[1] != 3 or cog.shape != (n,) or I.shape != (len(d["tau_ref"]), n, 3):
        raise ValueError(f"calibration {path}: array shapes do not agree with n_enc = {n}")
    if alpha.shape != (3,) or beta.shape != (3,):
        raise ValueError(f"calibration {path}: alpha and beta need three values")
    for name, a in (("K", K), ("I_ref", I), ("tau_cog", cog), ("alpha", alpha), ("beta", beta)):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"calibration {path}: {name} has NaN values")
    adc = d.get("adc") or {}
    units = d.get("units", "sensor")
    if units not in ("sensor", "true"):
        raise ValueError(f"calibration {path}: units must be 'sensor' or 'true', got {units!r}")
    return Calibration(
        P=int(d["P"]),
        K=K,
        alpha=alpha,
        beta=beta,
        epsilon=None if d.get("epsilon") is None else float(d["epsilon"]),
        tau_cog=cog,
        method=str(d["method"]),
        star=bool(d["star"]),
        sensor=str(d["sensor"]),
        tau_ref=tuple(float(t) for t in d["tau_ref"]),
        I_ref=I,
        residual_rms=float("nan") if d.get("residual_rms") is None else float(d["residual_rms"]),
        units=units,
        counts_per_A=float(adc.get("counts_per_A", 22.8)),
        offset_counts=float(adc.get("offset", 2276.0)),
    )


# ----------------------------------------------------------------------------------------
# Alignment to the device


@dataclass(frozen=True, kw_only=True, slots=True)
class Alignment:
    """Where the device's position zero is and which way it runs.

    Parameters
    ----------
    offset_deg : float
        The device's position (degrees, mechanical, in its own direction) with the rotor
        at the calibration's encoder state 0.
    reverse : bool
        The device's position increases where the calibration's decreases.
    """

    offset_deg: float = 0.0
    reverse: bool = False

    def __post_init__(self) -> None:
        if not math.isfinite(self.offset_deg):
            raise ValueError(f"encoder offset must be a finite angle, got {self.offset_deg!r}")
        if abs(self.offset_deg) > MAX_OFFSET_DEG:
            raise ValueError(
                f"encoder offset must lie within ±{MAX_OFFSET_DEG:g}° (the device's position "
                f"mod 360° is what counts), got {self.offset_deg:g}°"
            )

    @property
    def offset_turns(self) -> float:
        """The offset in turns, reduced to [0, 1) (``math.fmod`` is exact)."""
        return math.fmod(math.fmod(self.offset_deg, 360.0) + 360.0, 360.0) / 360.0

    @property
    def sign(self) -> float:
        """-1 for a reversed device: its positive torque acts along the calibration's -θ."""
        return -1.0 if self.reverse else 1.0

    def to_calibration(self, phi_turns) -> np.ndarray:
        """Calibration angle θ (turns) at device position φ (turns)."""
        phi = np.asarray(phi_turns, dtype=float)
        off = self.offset_turns
        return off - phi if self.reverse else phi - off

    def to_device(self, theta_turns) -> np.ndarray:
        """Device position φ (turns) at calibration angle θ (turns)."""
        theta = np.asarray(theta_turns, dtype=float)
        off = self.offset_turns
        return off - theta if self.reverse else off + theta


NO_ALIGNMENT = Alignment()


def sample_periodic(x: np.ndarray, t_turns) -> np.ndarray:
    """One revolution ``x`` (samples at ``k/n``) evaluated at ``t_turns`` by its Fourier series.

    Trigonometric interpolation: exact for a table whose harmonics lie below n/2, which
    the calibrated cogging is (its orders are multiples of the 2nd electrical, §7.5.2).
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    X = np.fft.rfft(x) / n
    k = np.arange(X.size)
    w = np.full(X.size, 2.0)
    w[0] = 1.0
    if n % 2 == 0:
        w[-1] = 1.0
    keep = np.abs(X) > 0
    c, k = (w * X)[keep], k[keep]
    t = np.atleast_1d(np.asarray(t_turns, dtype=float))
    out = np.empty(t.shape)
    flat_t, flat_o = t.ravel(), out.reshape(-1)
    for a in range(0, flat_t.size, 512):
        ph = np.exp(2j * np.pi * np.outer(np.mod(flat_t[a : a + 512], 1.0), k))
        flat_o[a : a + 512] = (ph @ c).real
    return out.reshape(np.shape(t_turns)) if np.ndim(t_turns) else out[0]


def device_table(x: np.ndarray, phi_turns, alignment: Alignment = NO_ALIGNMENT) -> np.ndarray:
    """A torque-like table (signed along θ) as the device must apply it at its positions."""
    return alignment.sign * sample_periodic(x, alignment.to_calibration(phi_turns))


def resample_map(x: np.ndarray, n_out: int) -> np.ndarray:
    """Band-limited resampling of one revolution to ``n_out`` positions (entry i at i/n)."""
    from ..motor import resample_periodic

    return resample_periodic(np.asarray(x, dtype=float), int(n_out))


def aligned_currents(
    cal: Calibration, alignment: Alignment = NO_ALIGNMENT
) -> tuple[tuple[float, ...], np.ndarray]:
    """The eq. 5.15 tables re-indexed by the device's encoder state, and their set-points.

    The device's state s is at ``s/n_enc`` of its turn; the offset must be a whole number
    of states (the DSP indexes the table, §6.4.3). Currents are positional, so a reversed
    device gets the rows mirrored, not negated; but the torque they make acts along the
    calibration's θ, which is the reversed device's -φ: a table calibrated for ``tau_ref``
    gives ``-tau_ref`` along the device's own direction. The set-points are returned in
    the device's sense, ascending (a reversed export lists ``-tau_ref`` from the largest
    calibrated set-point down).

    Returns
    -------
    tau_ref : tuple of float
        Set-points (Nm, along the device's positive direction), shape (n_sp,).
    I : ndarray, shape (n_sp, n_enc, 3)
        Reference currents (A) by set-point and device encoder state.
    """
    n = cal.n_enc
    states = alignment.offset_turns * n
    k = int(round(states))
    if abs(states - k) > 1e-6:
        step = 360.0 / n
        raise ValueError(
            f"encoder offset {alignment.offset_deg:g}° is not a whole number of the table's "
            f"{n} encoder states ({step:.6g}° each); nearest: "
            f"{alignment.offset_deg + (k - states) * step:.9g}°"
        )
    s = np.arange(n)
    e = np.mod(k - s, n) if alignment.reverse else np.mod(s - k, n)
    I = cal.I_ref[:, e, :]
    tau = [float(t) for t in cal.tau_ref]
    if alignment.reverse:
        order = np.argsort([-t for t in tau], kind="stable")
        return tuple(-tau[i] + 0.0 for i in order), I[order]
    return tuple(tau), I


# ----------------------------------------------------------------------------------------
# Cogging-compensation forms


def odrive_map(tau_cog: np.ndarray, alignment: Alignment = NO_ALIGNMENT) -> np.ndarray:
    """ODrive's ``cogging_map``: float32[3600], Nm, ``-tau_cog*`` at the bins' centres.

    ODrive 0.5.x adds entry ``(int)(pos_estimate·3600) mod 3600`` without interpolation,
    so entry i serves ``[i, i+1)/3600`` of a turn and is sampled at ``(i + 0.5)/3600``.
    """
    phi = (np.arange(ODRIVE_MAP_SIZE) + 0.5) / ODRIVE_MAP_SIZE
    return device_table(-np.asarray(tau_cog, dtype=float), phi, alignment).astype(np.float32)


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


def fourier_terms(x: np.ndarray, *, n_terms: int | None = 32, rel_tol: float = 1e-4):
    """Fourier terms ``(order, amplitude, phase_deg)`` of one revolution, largest first.

    ``x(θ) = sum amplitude sin(order θ + phase)`` (mechanical orders; the mean is dropped);
    terms below ``rel_tol`` of the largest are left out, at most ``n_terms``; the phase
    lies in [0, 360).
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    X = np.fft.rfft(x) / n
    order = np.arange(X.size)
    amp = 2.0 * np.abs(X)
    if n % 2 == 0:
        amp[-1] /= 2.0
    # A sin(mθ + φ) has X_m = A exp(jφ) / 2j, so φ = angle(j X_m)
    phase = np.mod(np.rad2deg(np.angle(1j * X)), 360.0)
    keep = (order > 0) & (amp > rel_tol * max(float(amp[1:].max(initial=0.0)), 1e-300))
    idx = order[keep][np.argsort(-amp[keep], kind="stable")]
    if n_terms is not None:
        idx = idx[: int(n_terms)]
    return [(int(m), float(amp[m]), float(phase[m])) for m in idx]


def from_fourier_terms(terms, n_enc: int) -> np.ndarray:
    """Rebuild one revolution from ``(order, amplitude, phase_deg)`` terms (sine form)."""
    theta = 2.0 * np.pi * np.arange(n_enc) / n_enc
    x = np.zeros(n_enc)
    for m, a, ph in terms:
        x += a * np.sin(m * theta + np.deg2rad(ph))
    return x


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


def _startup_csv(rows) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["index", "subindex", "name", "datatype", "value"])
    for obj, sub, name, dt, val in rows:
        w.writerow([f"0x{obj:04X}", f"0x{sub:02X}", name, dt, val])
    return buf.getvalue()


# ----------------------------------------------------------------------------------------
# Writers and readers


@dataclass(frozen=True, kw_only=True, slots=True)
class ExportFile:
    """One rendered export: its text and what the user needs to know of it."""

    text: str
    notes: tuple[str, ...] = ()


def render_export(
    cal: Calibration,
    fmt: str,
    *,
    alignment: Alignment = NO_ALIGNMENT,
    n_terms: int = AX8000_MAX_SETS,
    convention: str = "sin",
    channel: str = "A",
) -> ExportFile:
    """One export format (see module docstring) as text, with notes for the user.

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
    if fmt not in FORMATS:
        raise ValueError(f"format: unknown export format {fmt!r}; choose one of {FORMATS}")
    al = f"encoder offset {alignment.offset_deg:g}° mech" + (
        ", reversed" if alignment.reverse else ""
    )
    if fmt in ("currents-csv", "currents-h"):
        taus, I = aligned_currents(cal, alignment)
        counts = to_adc(I, counts_per_A=cal.counts_per_A, offset=cal.offset_counts)
        sense = (
            (
                f"reversed device: the tables calibrated for {_nm_list(cal.tau_ref)} Nm along "
                f"θ give {_nm_list(-t for t in cal.tau_ref)} Nm along the device's direction "
                "and are labelled so, in ascending order",
            )
            if alignment.reverse
            else ()
        )
        if fmt == "currents-csv":
            buf = io.StringIO()
            w = csv.writer(buf, lineterminator="\n")
            w.writerow(["tau_ref", "encoder", "i_a", "i_b", "i_c", "adc_a", "adc_b", "adc_c"])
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
            return ExportFile(text=buf.getvalue(), notes=(f"tables by device state, {al}", *sense))
        return ExportFile(text=_c_header(cal, taus, I, counts, alignment), notes=(al, *sense))
    comp = -np.asarray(cal.tau_cog, dtype=float)  # eq. 5.12: the torque that cancels tau_cog*
    if fmt == "odrive":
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
        return ExportFile(text=json.dumps(doc), notes=(al, ODRIVE_NOTE))
    if fmt == "moteus":
        kt = cal.torque_constant()
        scale, q = moteus_table(comp / kt, alignment)
        lines = [f"conf set motor.cogging_dq_scale {_positional(scale)}"]
        lines += [f"conf set motor.cogging_dq_comp.{i} {int(v)}" for i, v in enumerate(q)]
        lines.append("conf write")
        return ExportFile(
            text="\n".join(lines) + "\n",
            notes=(
                al,
                f"q current = entry × {_positional(scale)} A; K_t = {kt:.6g} Nm/A (eq. 2.42)",
                "load with: moteus_tool -t ID --write-config FILE (moteus firmware/v1.0.0); "
                "moteus applies it in the position modes only",
            ),
        )
    if fmt == "ax8000-check":
        if alignment != NO_ALIGNMENT:
            raise ValueError(
                "ax8000-check is not aligned: its sets measure the drive's own cogging angle; "
                "give the encoder offset and direction (encoder_offset / reverse in the API, "
                "--encoder-offset / --reverse on the command line) to the ax8000 and "
                "ax8000-startup exports"
            )
        r = float(np.sqrt(np.mean(comp**2))) or 0.1
        terms = [(n, r, ph) for n, ph in AX8000_CHECK_TERMS]
        fine = ax8000_terms(comp, n_terms=1).terms[0][0]
        if fine > 3:  # the compensation's main order sets the zero to its period
            terms.append((fine, r, 0.0))
        rows = ax8000_startup_rows(terms, channel=channel)
        orders = ", ".join(str(t[0]) for t in terms)
        return ExportFile(
            text=_startup_csv(rows),
            notes=(
                f"check sets: orders {orders} at phases "
                + ", ".join(f"{t[2]:g}" for t in terms)
                + f"° and r = {r:.4g} Nm each; log 0x3241:0C with the position actual value "
                "over one slow revolution and decode with "
                "ripplelab.sim.ptd.firmware.decode_ax8000_check(position_deg, demand_Nm, "
                f"P={cal.P}" + (f", fine_order={fine})" if fine > 3 else ")"),
            ),
        )
    res = ax8000_terms(comp, alignment, n_terms=n_terms, convention=convention)
    notes = (
        al,
        f"{len(res.terms)} coefficient sets ({convention} form) leave "
        f"{100 * res.residual_rel:.2f} % RMS of the cogging compensation",
        "the drive's sine/cosine, sign and angle zero are undocumented: run the "
        "ax8000-check startup list once (docs/exports.md)",
    )
    if fmt == "ax8000":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["order", "amplitude_Nm", "phase_deg"])
        for m, a, ph in res.terms:
            w.writerow([m, f"{a:.9g}", f"{ph:.6f}"])
        return ExportFile(text=buf.getvalue(), notes=notes)
    return ExportFile(
        text=_startup_csv(ax8000_startup_rows(res.terms, channel=channel)), notes=notes
    )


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
    """Write one export format (see module docstring) and return its path."""
    out = render_export(
        cal, fmt, alignment=alignment, n_terms=n_terms, convention=convention, channel=channel
    )
    path = Path(path)
    path.write_text(out.text)
    return path


def _positional(x: float) -> str:
    """A float32 value in positional notation (no exponent for the device's parser)."""
    return np.format_float_positional(np.float32(x), unique=True, trim="0")


def _c_float(v: float) -> str:
    """A C float literal: ``1.0f``, ``-2.5e-07f`` (``1f`` is not one)."""
    s = f"{float(np.float32(v)):.9g}"
    if "e" not in s and "." not in s:
        s += ".0"
    return s + "f"


def _c_array(values, fmt) -> str:
    return ", ".join(fmt(v) for v in values)


def _nm_list(taus) -> str:
    return ", ".join(f"{t:g}" for t in taus)


def _c_header(
    cal: Calibration, taus, I: np.ndarray, counts: np.ndarray, alignment: Alignment
) -> str:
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
    from .firmware import moteus_tables, moteus_write_config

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
