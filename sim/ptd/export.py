"""The calibration file and exports for firmware.

Calibration file (JSON, ``"format": "ripplelab-calibration"``, ``"version": 1``): ``P``,
``n_enc``, ``method``, ``star``, ``sensor``, ``alpha`` [3], ``beta`` [3] (A), ``epsilon``
(or null), ``tau_ref`` [n_sp] (Nm), ``tau_cog`` [n_enc] (Nm, the cogging estimate),
``K`` [n_enc][3] (V·s/rad), ``I_ref`` [n_sp][n_enc][3] (A, eq. 5.15), ``adc``
{``counts_per_A``, ``offset``} (eqs 7.16, 7.19), ``residual_rms`` (Nm).

Exports (``FORMATS``):

- ``currents-csv``: ``tau_ref,encoder,i_a,i_b,i_c,adc_a,adc_b,adc_c`` — the calibrated
  per-phase tables in A and in ADC counts, one row per set-point and encoder state.
- ``currents-h``: a C header with the same tables as ``float`` and ``uint16_t`` arrays
  ``[N_SETPOINTS][N_ENC][3]`` (the DSP's lookup form, §6.4.3).
- ``odrive``: JSON ``{"cogging_map": float[3600], ...}`` — ODrive's anticogging map:
  3600 entries over one mechanical revolution (entry ``i`` at ``i/3600`` of a turn) of the
  torque feed-forward added to the torque command, in Nm: ``-tau_cog*``.
- ``moteus``: ``conf set`` lines for moteus: ``motor.cogging_dq_scale`` (float, A) and
  ``motor.cogging_dq_comp.0`` .. ``.1023`` (int8), the q-axis current added over one
  revolution = entry × scale; the current is ``-tau_cog* / K_t`` with ``K_t = 3/2 mean(k_q)``
  (eq. 2.42) from the back EMF, the scale ``max|current| / 127``.
- ``ax8000``: CSV ``order,amplitude_Nm,phase_deg`` — Fourier terms of the compensation
  torque ``-tau_cog*(θ) = sum amplitude sin(order θ + phase)`` in mechanical orders (as
  Beckhoff's AX8000 cogging compensation is parametrised), largest terms first.
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np

from .compensate import Calibration

FORMAT_NAME = "ripplelab-calibration"
FORMAT_VERSION = 1
FORMATS = ("currents-csv", "currents-h", "odrive", "moteus", "ax8000")
ODRIVE_MAP_SIZE = 3600
MOTEUS_TABLE_SIZE = 1024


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
# Cogging-compensation forms


def resample_map(x: np.ndarray, n_out: int) -> np.ndarray:
    """Band-limited resampling of one revolution to ``n_out`` positions (entry i at i/n)."""
    from ..motor import resample_periodic

    return resample_periodic(np.asarray(x, dtype=float), int(n_out))


def odrive_map(tau_cog: np.ndarray) -> np.ndarray:
    """ODrive's anticogging map: float32[3600] of the torque to add (Nm) = -tau_cog*."""
    return resample_map(-np.asarray(tau_cog, dtype=float), ODRIVE_MAP_SIZE).astype(np.float32)


def moteus_table(current_A: np.ndarray) -> tuple[float, np.ndarray]:
    """moteus's cogging table: (scale A, int8[1024]) with current = entry × scale."""
    c = resample_map(current_A, MOTEUS_TABLE_SIZE)
    peak = float(np.max(np.abs(c)))
    scale = peak / 127.0 if peak > 0 else 0.0
    q = (
        np.zeros(MOTEUS_TABLE_SIZE, np.int8)
        if scale == 0
        else np.clip(np.rint(c / scale), -127, 127).astype(np.int8)
    )
    return scale, q


def fourier_terms(x: np.ndarray, *, n_terms: int | None = 32, rel_tol: float = 1e-4):
    """Fourier terms ``(order, amplitude, phase_deg)`` of one revolution, largest first.

    ``x(θ) = sum amplitude sin(order θ + phase)`` (mechanical orders; the mean is dropped);
    terms below ``rel_tol`` of the largest are left out, at most ``n_terms``.
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    X = np.fft.rfft(x) / n
    order = np.arange(X.size)
    amp = 2.0 * np.abs(X)
    if n % 2 == 0:
        amp[-1] /= 2.0
    # A sin(mθ + φ) has X_m = A exp(jφ) / 2j, so φ = angle(j X_m)
    phase = np.rad2deg(np.angle(1j * X))
    keep = (order > 0) & (amp > rel_tol * max(float(amp[1:].max(initial=0.0)), 1e-300))
    idx = order[keep][np.argsort(-amp[keep], kind="stable")]
    if n_terms is not None:
        idx = idx[: int(n_terms)]
    return [(int(m), float(amp[m]), float(phase[m])) for m in idx]


def from_fourier_terms(terms, n_enc: int) -> np.ndarray:
    """Rebuild one revolution from ``(order, amplitude, phase_deg)`` terms."""
    theta = 2.0 * np.pi * np.arange(n_enc) / n_enc
    x = np.zeros(n_enc)
    for m, a, ph in terms:
        x += a * np.sin(m * theta + np.deg2rad(ph))
    return x


# ----------------------------------------------------------------------------------------
# Writers and readers


def export_calibration(cal: Calibration, fmt: str, path, *, n_terms: int = 32) -> Path:
    """Write one export format (see module docstring) and return its path."""
    path = Path(path)
    if fmt not in FORMATS:
        raise ValueError(f"format: unknown export format {fmt!r}; choose one of {FORMATS}")
    if fmt == "currents-csv":
        counts = cal.adc_counts()
        with path.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["tau_ref", "encoder", "i_a", "i_b", "i_c", "adc_a", "adc_b", "adc_c"])
            for s, t in enumerate(cal.tau_ref):
                for e in range(cal.n_enc):
                    w.writerow(
                        [
                            f"{t:.6g}",
                            e,
                            *(f"{v:.9g}" for v in cal.I_ref[s, e]),
                            *(int(c) for c in counts[s, e]),
                        ]
                    )
    elif fmt == "currents-h":
        path.write_text(_c_header(cal))
    elif fmt == "odrive":
        m = odrive_map(cal.tau_cog)
        path.write_text(
            json.dumps(
                {
                    "cogging_map": [float(v) for v in m],
                    "units": "Nm",
                    "positions_per_revolution": ODRIVE_MAP_SIZE,
                    "meaning": "torque added to the torque command at position i/3600 of a "
                    "mechanical revolution (= -cogging estimate)",
                }
            )
        )
    elif fmt == "moteus":
        kt = cal.torque_constant()
        scale, q = moteus_table(-cal.tau_cog / kt)
        lines = [
            f"# ripplelab PTD cogging compensation: q current (A) = entry * scale; "
            f"K_t = {kt:.6g} Nm/A (eq. 2.42)",
            f"conf set motor.cogging_dq_scale {scale:.9g}",
        ]
        lines += [f"conf set motor.cogging_dq_comp.{i} {int(v)}" for i, v in enumerate(q)]
        lines.append("conf write")
        path.write_text("\n".join(lines) + "\n")
    else:  # ax8000
        terms = fourier_terms(-cal.tau_cog, n_terms=n_terms)
        with path.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["order", "amplitude_Nm", "phase_deg"])
            for m, a, ph in terms:
                w.writerow([m, f"{a:.9g}", f"{ph:.6f}"])
    return path


def _c_array(values, fmt: str) -> str:
    return ", ".join(fmt.format(v) for v in values)


def _c_header(cal: Calibration) -> str:
    counts = cal.adc_counts()
    n_sp, n = cal.I_ref.shape[:2]
    out = [
        "/* ripplelab PTD calibration (Heins 2008, eq. 5.15): reference current tables",
        f" * method {cal.method}{'*' if cal.star else ''}, P = {cal.P}, sensor {cal.sensor};",
        f" * alpha = {np.array2string(cal.alpha, precision=6)},"
        f" beta = {np.array2string(cal.beta, precision=6)} A;",
        f" * ADC: {cal.counts_per_A} counts/A about {cal.offset_counts} counts (eqs 7.16, 7.19).",
        " * Indexed [set-point][encoder state][phase a, b, c]. */",
        "#ifndef RIPPLELAB_PTD_TABLES_H",
        "#define RIPPLELAB_PTD_TABLES_H",
        "#include <stdint.h>",
        f"#define PTD_N_SETPOINTS {n_sp}",
        f"#define PTD_N_ENC {n}",
        "static const float ptd_tau_ref_Nm[PTD_N_SETPOINTS] = "
        f"{{{_c_array(cal.tau_ref, '{:.6g}f')}}};",
        "static const float ptd_i_ref_A[PTD_N_SETPOINTS][PTD_N_ENC][3] = {",
    ]
    for s in range(n_sp):
        rows = ",\n".join(f"  {{{_c_array(r, '{:.7g}f')}}}" for r in cal.I_ref[s])
        out.append(f" {{\n{rows}\n }}" + ("," if s < n_sp - 1 else ""))
    out.append("};")
    out.append("static const uint16_t ptd_i_ref_adc[PTD_N_SETPOINTS][PTD_N_ENC][3] = {")
    for s in range(n_sp):
        rows = ",\n".join(f"  {{{_c_array(r, '{:d}')}}}" for r in counts[s])
        out.append(f" {{\n{rows}\n }}" + ("," if s < n_sp - 1 else ""))
    out.append("};")
    out.append("#endif /* RIPPLELAB_PTD_TABLES_H */")
    return "\n".join(out) + "\n"


def read_currents_csv(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read a ``currents-csv`` export: (tau_ref (n_sp,), I (n_sp, n, 3) A, counts)."""
    rows = list(csv.DictReader(Path(path).open(newline="")))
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
    """Read a ``moteus`` export: (scale, int8[1024])."""
    scale, table = None, np.zeros(MOTEUS_TABLE_SIZE, np.int8)
    for line in Path(path).read_text().splitlines():
        m = re.match(r"conf set motor\.cogging_dq_scale (\S+)", line)
        if m:
            scale = float(m.group(1))
        m = re.match(r"conf set motor\.cogging_dq_comp\.(\d+) (-?\d+)", line)
        if m:
            table[int(m.group(1))] = int(m.group(2))
    if scale is None:
        raise ValueError(f"{path}: no motor.cogging_dq_scale line")
    return scale, table


def read_ax8000(path) -> list[tuple[int, float, float]]:
    """Read an ``ax8000`` export's Fourier terms."""
    rows = csv.DictReader(Path(path).open(newline=""))
    return [(int(r["order"]), float(r["amplitude_Nm"]), float(r["phase_deg"])) for r in rows]
