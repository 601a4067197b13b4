"""Motor descriptions from JSON-like specs and CSV tables.

A motor file (JSON) looks like::

    {
      "name": "my motor",
      "pole_pairs": 8,
      "encoder_states": 4096,
      "back_emf": {
        "harmonics": [{"order": 1, "amplitude": 0.13, "phase_deg": 0},
                      {"order": 3, "amplitude": 0.015}],
        "scale": [1.0, 0.99, 1.0],
        "shift_deg": [0.0, 1.5, 0.0]
      },
      "cogging": {"harmonics": [{"order": 6, "amplitude": 0.4}], "orders": "electrical"}
    }

``back_emf`` is one of ``{"harmonics": [...], "scale", "shift_deg"}``,
``{"trapezoidal": {"k_peak", "rise_deg", "n_max"}, "scale", "shift_deg"}``,
``{"sinusoidal": {"k_peak"}}`` or ``{"table": "emf.csv"}`` (CSV ``encoder,k_a,k_b,k_c``
in V·s/rad); ``cogging`` is ``{"harmonics": [...], "orders": "electrical"|"mechanical"}``
or ``{"table": "cog.csv"}`` (CSV ``encoder,tau_cog`` in Nm) or absent. Tables of another
encoder resolution are resampled (band-limited) to ``encoder_states``. ``{"preset": "cdu"}``
names a built-in motor. Relative table paths are read from the motor file's folder.
"""

from __future__ import annotations

import io
import json
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .motor import (
    PRESETS,
    Motor,
    cogging_from_harmonics,
    emf_from_harmonics,
    resample_periodic,
    trapezoid_harmonics,
)

EMF_COLUMNS = ("encoder", "k_a", "k_b", "k_c")
COGGING_COLUMNS = ("encoder", "tau_cog")


def _read_table(source, columns: tuple[str, ...], what: str) -> np.ndarray:
    """Read a CSV with a header into an array ordered by its ``encoder`` column."""
    if isinstance(source, bytes | bytearray):
        try:
            text = bytes(source).decode("utf-8")
        except UnicodeDecodeError:
            raise ValueError(f"{what}: the file is not UTF-8 text") from None
    elif isinstance(source, str) and "\n" in source:
        text = source
    else:
        try:
            text = Path(source).read_text(encoding="utf-8")
        except FileNotFoundError:
            raise ValueError(f"{what}: file not found: {source}") from None
        except UnicodeDecodeError:
            raise ValueError(f"{what}: the file is not UTF-8 text") from None
        except (OSError, TypeError) as e:
            raise ValueError(f"{what}: cannot read {source!r} ({e})") from None
    if "\x00" in text:
        raise ValueError(f"{what}: the file is binary, expected CSV text")
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ValueError(f"{what}: the file is empty")
    header = [h.strip().lower() for h in lines[0].split(",")]
    missing = [c for c in columns if c not in header]
    if missing:
        raise ValueError(
            f"{what}: missing column(s) {missing}; expected a header {','.join(columns)}"
        )
    idx = [header.index(c) for c in columns]
    if len(lines) < 2:
        raise ValueError(f"{what}: no data rows")
    try:
        data = np.loadtxt(io.StringIO("\n".join(lines[1:])), delimiter=",", ndmin=2)
    except ValueError as e:
        raise ValueError(f"{what}: a value is not a number ({e})") from None
    if data.size == 0:
        raise ValueError(f"{what}: no data rows")
    if data.shape[1] != len(header):
        raise ValueError(f"{what}: rows have {data.shape[1]} fields, the header {len(header)}")
    data = data[:, idx]
    if not np.all(np.isfinite(data)):
        rows = np.nonzero(~np.all(np.isfinite(data), axis=1))[0] + 2
        raise ValueError(f"{what}: NaN or infinite values on line(s) {rows[:5].tolist()}")
    enc = data[:, 0]
    n = enc.shape[0]
    if np.any(enc != np.round(enc)) or np.any(enc < 0):
        raise ValueError(f"{what}: the encoder column must hold non-negative integers")
    enc = enc.astype(int)
    if n < 8:
        raise ValueError(f"{what}: at least 8 encoder states are needed, got {n}")
    if np.unique(enc).size != n or enc.max() != n - 1:
        raise ValueError(
            f"{what}: the encoder column must list every state 0..{n - 1} exactly once "
            f"(got {np.unique(enc).size} distinct values from {enc.min()} to {enc.max()})"
        )
    out = np.empty((n, len(columns) - 1))
    out[enc] = data[:, 1:]
    return out


def read_emf_csv(source) -> np.ndarray:
    """Back-EMF table from CSV ``encoder,k_a,k_b,k_c`` (V·s/rad), shape (n, 3).

    ``source`` is a path, CSV text or bytes.
    """
    return _read_table(source, EMF_COLUMNS, "back-EMF table")


def read_cogging_csv(source) -> np.ndarray:
    """Cogging table from CSV ``encoder,tau_cog`` (Nm), shape (n,)."""
    return _read_table(source, COGGING_COLUMNS, "cogging table")[:, 0]


def write_emf_csv(K: np.ndarray) -> str:
    """CSV text ``encoder,k_a,k_b,k_c`` of a back-EMF table."""
    rows = [",".join(EMF_COLUMNS)]
    rows += [f"{i},{k[0]:.10g},{k[1]:.10g},{k[2]:.10g}" for i, k in enumerate(np.asarray(K))]
    return "\n".join(rows) + "\n"


def write_cogging_csv(tau_cog: np.ndarray) -> str:
    """CSV text ``encoder,tau_cog`` of a cogging table."""
    rows = [",".join(COGGING_COLUMNS)]
    rows += [f"{i},{t:.10g}" for i, t in enumerate(np.asarray(tau_cog))]
    return "\n".join(rows) + "\n"


MAX_ENCODER_STATES = 1 << 20

TOP_KEYS = {"name", "pole_pairs", "encoder_states", "back_emf", "cogging", "preset"}
EMF_KEYS = {"harmonics", "trapezoidal", "sinusoidal", "table", "scale", "shift_deg"}
COG_KEYS = {"harmonics", "orders", "table"}


def _int(spec: Mapping, key: str, default=None) -> int:
    v = spec.get(key, default)
    if v is None:
        raise ValueError(f"{key}: required")
    if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v) or int(v) != v:
        raise ValueError(f"{key}: must be an integer, got {v!r}")
    return int(v)


def _keys(d: Mapping, allowed: set, where: str) -> None:
    unknown = set(d) - allowed
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {sorted(unknown)}; known: {sorted(allowed)}")


def _table_path(base_dir, p, where: str) -> Path:
    if not isinstance(p, str) or not p:
        raise ValueError(f"{where}.table: a CSV file path is needed, got {p!r}")
    path = _path(base_dir, p)
    if path.is_dir():
        raise ValueError(f"{where}.table: {path} is a folder, not a CSV file")
    return path


def _path(base_dir, p) -> Path:
    p = Path(p)
    return p if p.is_absolute() or base_dir is None else Path(base_dir) / p


def motor_from_spec(spec: Mapping, base_dir: str | os.PathLike | None = None) -> Motor:
    """Build a :class:`Motor` from a JSON-like description (see the module docstring).

    Raises
    ------
    ValueError
        Naming the field that is wrong.
    """
    if not isinstance(spec, Mapping):
        raise ValueError("motor: the description must be a JSON object")
    _keys(spec, TOP_KEYS, "motor")
    if "preset" in spec:
        name = spec["preset"]
        if not isinstance(name, str) or name not in PRESETS:
            raise ValueError(f"preset: unknown preset {name!r}; known: {sorted(PRESETS)}")
        kw = {}
        if "encoder_states" in spec:
            n = _int(spec, "encoder_states")
            if not 64 <= n <= MAX_ENCODER_STATES or n % 8:
                raise ValueError(
                    f"encoder_states: the {name} preset (8 pole pairs) needs a multiple of 8 "
                    f"between 64 and {MAX_ENCODER_STATES}, got {n}"
                )
            kw["n_enc"] = n
        return PRESETS[name](**kw)
    P = _int(spec, "pole_pairs")
    if P <= 0:
        raise ValueError(f"pole_pairs: must be positive, got {P}")
    n_enc = _int(spec, "encoder_states", 4096)
    if not 8 <= n_enc <= MAX_ENCODER_STATES:
        raise ValueError(f"encoder_states: must be in 8..{MAX_ENCODER_STATES}, got {n_enc}")
    if n_enc % P:
        raise ValueError(f"encoder_states: {n_enc} states are not divisible by the {P} pole pairs")
    emf = spec.get("back_emf")
    if not isinstance(emf, Mapping):
        raise ValueError(
            "back_emf: required, an object with harmonics, trapezoidal, sinusoidal or table"
        )
    _keys(emf, EMF_KEYS, "back_emf")
    scale, shift = emf.get("scale"), emf.get("shift_deg")
    if "table" in emf:
        if scale is not None or shift is not None:
            raise ValueError("back_emf: scale and shift_deg apply to harmonics, not to a table")
        K = read_emf_csv(_table_path(base_dir, emf["table"], "back_emf"))
        if K.shape[0] != n_enc:
            K = resample_periodic(K, n_enc)
    elif "harmonics" in emf:
        try:
            K = emf_from_harmonics(
                P=P, harmonics=emf["harmonics"], n_enc=n_enc, scale=scale, shift_deg=shift
            )
        except ValueError as e:
            raise ValueError(f"back_emf.{e}") from None
    elif "trapezoidal" in emf:
        t = emf["trapezoidal"] or {}
        if not isinstance(t, Mapping):
            raise ValueError("back_emf.trapezoidal: must be an object")
        try:
            h = trapezoid_harmonics(
                k_peak=float(t.get("k_peak", 1.0)),
                rise_deg=float(t.get("rise_deg", 30.0)),
                n_max=t.get("n_max", 17),
            )
            K = emf_from_harmonics(P=P, harmonics=h, n_enc=n_enc, scale=scale, shift_deg=shift)
        except (TypeError, ValueError) as e:
            raise ValueError(f"back_emf.trapezoidal: {e}") from None
    elif "sinusoidal" in emf:
        t = emf["sinusoidal"] or {}
        k_peak = t.get("k_peak") if isinstance(t, Mapping) else None
        if not isinstance(k_peak, int | float) or isinstance(k_peak, bool):
            raise ValueError("back_emf.sinusoidal.k_peak: required number (V·s/rad)")
        K = emf_from_harmonics(
            P=P, harmonics=[(1, float(k_peak), 0.0)], n_enc=n_enc, scale=scale, shift_deg=shift
        )
    else:
        raise ValueError("back_emf: give one of harmonics, trapezoidal, sinusoidal or table")
    cog = spec.get("cogging")
    tau_cog = None
    if cog is not None:
        if not isinstance(cog, Mapping):
            raise ValueError("cogging: must be an object with harmonics or table")
        _keys(cog, COG_KEYS, "cogging")
        if "table" in cog:
            tau_cog = read_cogging_csv(_table_path(base_dir, cog["table"], "cogging"))
            if tau_cog.shape[0] != n_enc:
                tau_cog = resample_periodic(tau_cog, n_enc)
        elif "harmonics" in cog:
            try:
                tau_cog = cogging_from_harmonics(
                    P=P,
                    harmonics=cog["harmonics"],
                    n_enc=n_enc,
                    orders=cog.get("orders", "electrical"),
                )
            except ValueError as e:
                raise ValueError(f"cogging.{e}") from None
        else:
            raise ValueError("cogging: give harmonics or table")
    return Motor(P=P, K=K, tau_cog=tau_cog, name=str(spec.get("name", "motor")))


def load_motor(path: str | os.PathLike) -> Motor:
    """Read a motor file (JSON, see the module docstring)."""
    p = Path(path)
    try:
        spec = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"motor file not found: {p}") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"motor file {p}: not valid JSON ({e})") from None
    return motor_from_spec(spec, base_dir=p.parent)
