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

Keys, with defaults where a key may be left out (every other key is required; an
unknown key anywhere is an error naming it):

- top level: ``name`` ("motor"), ``pole_pairs``, ``encoder_states`` (4096, divisible by
  ``pole_pairs``), ``back_emf``, ``cogging`` (none);
- ``back_emf``, exactly one of ``harmonics`` (a list), ``trapezoidal``
  ``{"k_peak", "rise_deg" (30), "n_max" (17)}`` (§4.3.2), ``sinusoidal`` ``{"k_peak"}``
  (V·s/rad) or ``table`` (CSV ``encoder,k_a,k_b,k_c`` in V·s/rad); with the first three
  optionally ``scale`` ([1, 1, 1]) and ``shift_deg`` ([0, 0, 0], electrical degrees);
- ``cogging``, exactly one of ``harmonics`` with ``orders`` ("electrical" or
  "mechanical", default "electrical") or ``table`` (CSV ``encoder,tau_cog`` in Nm);
- a harmonic: ``{"order", "amplitude", "phase_deg" (0)}`` or ``[order, amplitude,
  phase_deg]``;
- ``{"preset": "cdu"}`` names a built-in motor, with ``name`` and ``encoder_states``
  optional.

Tables of another encoder resolution are resampled (band-limited) to
``encoder_states``. Relative table paths are read from the motor file's folder. A table
is comma-separated UTF-8 text (a byte-order mark first is allowed) whose values stay
within ±:data:`K_LIMIT` V·s/rad (back EMF) and ±:data:`TAU_COG_LIMIT` Nm (cogging).
"""

from __future__ import annotations

import io
import json
import math
import os
from collections.abc import Mapping, Sequence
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
K_LIMIT = 1e3
"""Largest back EMF a table may hold, |k| in V·s/rad: the bound of ``k_peak`` in a motor
description; the largest direct-drive torque motors are of order 10–100 V·s/rad."""
TAU_COG_LIMIT = 1e6
"""Largest cogging torque a table may hold, |tau_cog| in Nm: the bound of a harmonic's
amplitude in a motor description."""
BOM = "\ufeff"
"""The byte-order mark Excel's "CSV UTF-8" writes first; it is not part of the header."""


def other_separator(header: str) -> str | None:
    """What a CSV header that holds no comma is separated by (``"';'"``, ``"tabs"``), or
    None: a file of semicolon- or tab-separated values read as comma-separated has every
    column missing."""
    if "," in header:
        return None
    if ";" in header:
        return "';'"
    if "\t" in header:
        return "tabs"
    return None


def separator_message(what: str, header: str, expected: str) -> str | None:
    """The error of a header (a file's first line) without the expected columns when the
    file is separated by something other than commas, else None."""
    sep = other_separator(header)
    if sep is None:
        return None
    return (
        f"{what}: the file is separated by {sep}; ripplelab reads comma-separated values "
        f"(expected a header {expected})"
    )


def _text(source, what: str) -> str:
    if isinstance(source, bytes | bytearray):
        try:
            return bytes(source).decode("utf-8-sig")
        except UnicodeDecodeError:
            raise ValueError(f"{what}: the file is not UTF-8 text") from None
    if isinstance(source, str) and "\n" in source:
        return source.removeprefix(BOM)
    try:
        return Path(source).read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise ValueError(f"{what}: file not found: {source}") from None
    except UnicodeDecodeError:
        raise ValueError(f"{what}: the file is not UTF-8 text") from None
    except (OSError, TypeError) as e:
        raise ValueError(f"{what}: cannot read {source!r} ({e})") from None


def _read_table(
    source, columns: tuple[str, ...], what: str, *, limit: float, unit: str
) -> np.ndarray:
    """Read a CSV with a header into an array ordered by its ``encoder`` column; values
    beyond ``limit`` (in ``unit``) are refused, naming their line and column."""
    text = _text(source, what)
    if "\x00" in text:
        raise ValueError(f"{what}: the file is binary, expected CSV text")
    numbered = [
        (k, ln)
        for k, ln in enumerate(text.splitlines(), start=1)
        if ln.strip() and not ln.lstrip().startswith("#")
    ]
    if not numbered:
        raise ValueError(f"{what}: the file is empty")
    line_no = [k for k, _ in numbered[1:]]
    lines = [ln for _, ln in numbered]
    header = [h.strip().lower() for h in lines[0].split(",")]
    missing = [c for c in columns if c not in header]
    if missing:
        expected = ",".join(columns)
        raise ValueError(
            separator_message(what, lines[0], expected)
            or f"{what}: missing column(s) {missing}; expected a header {expected}"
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
        rows = np.nonzero(~np.all(np.isfinite(data), axis=1))[0]
        bad = [line_no[r] for r in rows[:5]]
        raise ValueError(f"{what}: NaN or infinite values on line(s) {bad}")
    beyond = np.abs(data[:, 1:]) > limit
    if np.any(beyond):
        r, c = np.argwhere(beyond)[0]
        n = int(np.count_nonzero(beyond))
        raise ValueError(
            f"{what}: line {line_no[r]}, column {columns[1 + c]}: {data[r, 1 + c]:.6g} is "
            f"beyond ±{limit:g} {unit}, the most a motor's table may hold"
            + (f"; {n} values are beyond it" if n > 1 else "")
        )
    enc = data[:, 0]
    n = enc.shape[0]
    if np.any(enc != np.round(enc)) or np.any(enc < 0):
        raise ValueError(f"{what}: the encoder column must hold non-negative integers")
    if enc.max() >= n:  # checked before the states are used as indices
        raise ValueError(
            f"{what}: the encoder column must list every state 0..{n - 1} exactly once, one "
            f"row per state (got state {enc.max():.0f})"
        )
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

    ``source`` is a path, CSV text or bytes (UTF-8, a byte-order mark allowed); values
    beyond ±:data:`K_LIMIT` are refused.
    """
    return _read_table(source, EMF_COLUMNS, "back-EMF table", limit=K_LIMIT, unit="V·s/rad")


def read_cogging_csv(source) -> np.ndarray:
    """Cogging table from CSV ``encoder,tau_cog`` (Nm), shape (n,); values beyond
    ±:data:`TAU_COG_LIMIT` are refused."""
    return _read_table(source, COGGING_COLUMNS, "cogging table", limit=TAU_COG_LIMIT, unit="Nm")[
        :, 0
    ]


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
"""Largest motor table ``sim.spec`` builds (encoder states per revolution)."""

PRESET_KEYS = {"preset": True, "name": False, "encoder_states": False}
TOP_KEYS = {
    "name": False,
    "pole_pairs": True,
    "encoder_states": False,
    "back_emf": True,
    "cogging": False,
}
EMF_SHAPES = ("harmonics", "trapezoidal", "sinusoidal", "table")
EMF_KEYS = {**{k: False for k in EMF_SHAPES}, "scale": False, "shift_deg": False}
TRAPEZOID_KEYS = {"k_peak": True, "rise_deg": False, "n_max": False}
SINUSOID_KEYS = {"k_peak": True}
COG_SHAPES = ("harmonics", "table")
COG_KEYS = {"harmonics": False, "table": False, "orders": False}
HARMONIC_KEYS = {"order": True, "amplitude": True, "phase_deg": False}
"""Known keys of each object of a motor description; ``True`` marks the required ones."""


def _int(spec: Mapping, key: str, default=None, where: str = "") -> int:
    v = spec.get(key, default)
    name = f"{where}{key}"
    if v is None:
        raise ValueError(f"{name}: required")
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ValueError(f"{name}: must be an integer, got {v!r}")
    if int(v) != v:
        raise ValueError(f"{name}: must be an integer, got {v!r}")
    return int(v)


def _num(d: Mapping, key: str, where: str, default: float | None = None) -> float:
    v = d.get(key, default)
    if v is None:
        raise ValueError(f"{where}.{key}: required, a number")
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ValueError(f"{where}.{key}: must be a number, got {v!r}")
    try:
        x = float(v)
    except OverflowError:
        raise ValueError(f"{where}.{key}: {v!r} is too large for a number") from None
    if not math.isfinite(x):
        raise ValueError(f"{where}.{key}: must be finite, got {v!r}")
    return x


def _keys(d: Mapping, known: Mapping[str, bool], where: str) -> None:
    """Unknown keys (named) and missing required keys of one object are errors."""
    unknown = [k for k in d if k not in known]
    if unknown:
        raise ValueError(
            f"{where}: unknown key(s) {', '.join(repr(k) for k in unknown)}; "
            f"known: {', '.join(known)}"
        )
    missing = [k for k, required in known.items() if required and k not in d]
    if missing:
        raise ValueError(f"{where}: missing required key(s) {', '.join(map(repr, missing))}")


def _one_of(d: Mapping, shapes: Sequence[str], where: str) -> str:
    given = [k for k in shapes if k in d]
    if len(given) != 1:
        what = "none" if not given else " and ".join(given)
        raise ValueError(f"{where}: give exactly one of {', '.join(shapes)} (got {what})")
    return given[0]


def _object(v, where: str) -> Mapping:
    if not isinstance(v, Mapping):
        raise ValueError(f"{where}: must be an object, got {v!r}"[:200])
    return v


def _check_harmonic_keys(terms, where: str) -> None:
    if isinstance(terms, list | tuple):
        for i, t in enumerate(terms):
            if isinstance(t, Mapping):
                _keys(t, HARMONIC_KEYS, f"{where}[{i}]")


def check_keys(spec: Mapping) -> None:
    """Check every object of a motor description for unknown and missing keys.

    Walks the whole description before anything is built, so that a misspelt key
    anywhere (``{"trapezoidal": {"kpeak": 0.2}}``) is the error, named, rather than a
    default taking its place.
    """
    if not isinstance(spec, Mapping):
        raise ValueError("motor: the description must be a JSON object")
    if "preset" in spec:
        _keys(spec, PRESET_KEYS, "motor (preset)")
        return
    _keys(spec, TOP_KEYS, "motor")
    emf = _object(spec["back_emf"], "back_emf")
    _keys(emf, EMF_KEYS, "back_emf")
    _check_harmonic_keys(emf.get("harmonics"), "back_emf.harmonics")
    for shape, known in (("trapezoidal", TRAPEZOID_KEYS), ("sinusoidal", SINUSOID_KEYS)):
        if shape in emf:
            _keys(_object(emf[shape], f"back_emf.{shape}"), known, f"back_emf.{shape}")
    cog = spec.get("cogging")
    if cog is not None:
        _keys(_object(cog, "cogging"), COG_KEYS, "cogging")
        _check_harmonic_keys(cog.get("harmonics"), "cogging.harmonics")


def _name(spec: Mapping, default: str) -> str:
    v = spec.get("name", default)
    if not isinstance(v, str) or not v or len(v) > 100:
        raise ValueError(f"name: a text of 1 to 100 characters, got {v!r}"[:200])
    return v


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


def _preset(spec: Mapping) -> Motor:
    _keys(spec, PRESET_KEYS, "motor (preset)")
    name = spec["preset"]
    if not isinstance(name, str) or name not in PRESETS:
        raise ValueError(f"preset: unknown preset {name!r}; known: {sorted(PRESETS)}"[:300])
    kw = {}
    if "encoder_states" in spec:
        n = _int(spec, "encoder_states")
        if not 64 <= n <= MAX_ENCODER_STATES or n % 8:
            raise ValueError(
                f"encoder_states: the {name} preset (8 pole pairs) needs a multiple of 8 "
                f"between 64 and {MAX_ENCODER_STATES}, got {n}"
            )
        kw["n_enc"] = n
    m = PRESETS[name](**kw)
    return m.replace(name=_name(spec, m.name)) if "name" in spec else m


def _back_emf(emf: Mapping, *, P: int, n_enc: int, base_dir) -> np.ndarray:
    _keys(emf, EMF_KEYS, "back_emf")
    shape = _one_of(emf, EMF_SHAPES, "back_emf")
    scale, shift = emf.get("scale"), emf.get("shift_deg")
    if shape == "table":
        if scale is not None or shift is not None:
            raise ValueError("back_emf: scale and shift_deg apply to harmonics, not to a table")
        K = read_emf_csv(_table_path(base_dir, emf["table"], "back_emf"))
        return K if K.shape[0] == n_enc else resample_periodic(K, n_enc)
    if shape == "harmonics":
        h = emf["harmonics"]
    elif shape == "trapezoidal":
        where = "back_emf.trapezoidal"
        t = _object(emf["trapezoidal"], where)
        _keys(t, TRAPEZOID_KEYS, where)
        try:
            h = trapezoid_harmonics(
                k_peak=_num(t, "k_peak", where),
                rise_deg=_num(t, "rise_deg", where, 30.0),
                n_max=_int(t, "n_max", 17, where=f"{where}."),
            )
        except ValueError as e:
            raise ValueError(f"{where}: {e}") from None
    else:
        where = "back_emf.sinusoidal"
        t = _object(emf["sinusoidal"], where)
        _keys(t, SINUSOID_KEYS, where)
        h = [(1, _num(t, "k_peak", where), 0.0)]
    try:
        return emf_from_harmonics(P=P, harmonics=h, n_enc=n_enc, scale=scale, shift_deg=shift)
    except ValueError as e:
        raise ValueError(f"back_emf.{e}") from None


def _cogging(cog: Mapping, *, P: int, n_enc: int, base_dir) -> np.ndarray:
    _keys(cog, COG_KEYS, "cogging")
    shape = _one_of(cog, COG_SHAPES, "cogging")
    if shape == "table":
        if "orders" in cog:
            raise ValueError("cogging: orders applies to harmonics, not to a table")
        tau_cog = read_cogging_csv(_table_path(base_dir, cog["table"], "cogging"))
        return tau_cog if tau_cog.shape[0] == n_enc else resample_periodic(tau_cog, n_enc)
    try:
        return cogging_from_harmonics(
            P=P, harmonics=cog["harmonics"], n_enc=n_enc, orders=cog.get("orders", "electrical")
        )
    except ValueError as e:
        raise ValueError(f"cogging.{e}") from None


def motor_from_spec(spec: Mapping, base_dir: str | os.PathLike | None = None) -> Motor:
    """Build a :class:`Motor` from a JSON-like description (see the module docstring).

    Every object of the description is checked for unknown keys (named in the error) and
    for its required keys before anything is built.

    Raises
    ------
    ValueError
        Naming the field that is wrong.
    """
    check_keys(spec)
    if "preset" in spec:
        return _preset(spec)
    P = _int(spec, "pole_pairs")
    if P <= 0:
        raise ValueError(f"pole_pairs: must be positive, got {P}")
    n_enc = _int(spec, "encoder_states", 4096)
    if not 8 <= n_enc <= MAX_ENCODER_STATES:
        raise ValueError(f"encoder_states: must be in 8..{MAX_ENCODER_STATES}, got {n_enc}")
    if n_enc % P:
        raise ValueError(f"encoder_states: {n_enc} states are not divisible by the {P} pole pairs")
    name = _name(spec, "motor")
    emf = _object(spec["back_emf"], "back_emf")
    cog = spec.get("cogging")
    K = _back_emf(emf, P=P, n_enc=n_enc, base_dir=base_dir)
    tau_cog = None if cog is None else _cogging(cog, P=P, n_enc=n_enc, base_dir=base_dir)
    # the bounds of the tables (read_emf_csv, read_cogging_csv), so that every motor a
    # description makes can be written as tables and read back
    for what, a, limit, unit in (
        ("back_emf", K, K_LIMIT, "V·s/rad"),
        ("cogging", tau_cog, TAU_COG_LIMIT, "Nm"),
    ):
        if a is not None and np.size(a) and float(np.max(np.abs(a))) > limit:
            raise ValueError(
                f"{what}: the table reaches {float(np.max(np.abs(a))):.4g} {unit}, beyond "
                f"±{limit:g} {unit} (docs/motor-files.md)"
            )
    return Motor(P=P, K=K, tau_cog=tau_cog, name=name)


def load_motor(path: str | os.PathLike) -> Motor:
    """Read a motor file (JSON, see the module docstring)."""
    p = Path(path)
    try:
        spec = json.loads(p.read_text(encoding="utf-8-sig"))
    except FileNotFoundError:
        raise ValueError(f"motor file not found: {p}") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"motor file {p}: not valid JSON ({e})") from None
    return motor_from_spec(spec, base_dir=p.parent)
