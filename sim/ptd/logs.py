"""Import of real-rig logs for PTD calibration (calibrated by :mod:`sim.ptd.log_calibration`).

Log CSV — one row per encoder state visited, any number of revolutions and runs, rows of a
run in the order they were logged (only needed to estimate epsilon)::

    run,encoder,i_a,i_b,i_c,torque

``run`` labels an operating point (any text or number); ``encoder`` is the mechanical
encoder state (integer, 0 .. n_enc-1); ``i_a, i_b, i_c`` the reference currents (A);
``torque`` the measured torque in Nm as scaled with the sensor's datasheet gain. Column
order is free, names are case-insensitive, extra columns are ignored. Each run must visit
every encoder state at least once; its samples are averaged per state (position-based
logs need no time alignment). The encoder resolution is the smallest power of two above
the largest state in the log, or given explicitly.

Back-EMF CSV — one row per encoder state, each state exactly once::

    encoder,k_a,k_b,k_c

with the normalised back EMF in V·s/rad (eq. 2.2). When its resolution differs from the
log's, it is resampled (band-limited) to the log's: the tables are indexed by the drive's
encoder.

Both are comma-separated UTF-8 text (a byte-order mark first is allowed). Values beyond
any motor or rig are refused with their line and column: back EMF beyond
±``sim.spec.K_LIMIT`` (1000 V·s/rad), currents beyond ±:data:`I_LIMIT` (10⁶ A), torques
beyond ±:data:`TAU_LIMIT` (10⁶ Nm).
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..spec import K_LIMIT, separator_message

LOG_COLUMNS = ("run", "encoder", "i_a", "i_b", "i_c", "torque")
EMF_COLUMNS = ("encoder", "k_a", "k_b", "k_c")
MAX_ENCODER_STATES = 1 << 20
"""Default limit of a log's encoder resolution (states per revolution); the tables are
sized from the log only after it is checked against the limit and the rows it holds."""
MAX_RUNS = 1000
"""Most runs (operating points) in one log."""
I_LIMIT = 1e6
"""Largest current a log may hold, |i| in A (what is beyond it is not a reading)."""
TAU_LIMIT = 1e6
"""Largest torque a log may hold, |tau| in Nm (the bound of a cogging table's values)."""
ENCODER_STATES_OPTION = "--encoder-states"
"""How :func:`read_log`'s messages name the encoder resolution by default (the CLI's
option; the REST API passes its field, ``encoder_states``)."""


@dataclass(frozen=True, kw_only=True, slots=True)
class RigLog:
    """A rig log averaged per encoder state, run by run.

    Parameters
    ----------
    runs : tuple of str
        Run labels in order of first appearance.
    n_enc : int
        Encoder states per revolution.
    I_ref : ndarray, shape (n_runs, n_enc, 3)
        Mean reference current per state (A).
    tau_meas : ndarray, shape (n_runs, n_enc)
        Mean measured torque per state (Nm).
    samples : ndarray of int, shape (n_runs,)
        Fewest samples of any state in each run (revolutions averaged).
    revolutions : tuple of (ndarray (k, n_enc, 3), ndarray (k, n_enc))
        Per run, the complete revolutions in logged order (for epsilon, §5.4).
    """

    runs: tuple[str, ...]
    n_enc: int
    I_ref: np.ndarray
    tau_meas: np.ndarray
    samples: np.ndarray
    revolutions: tuple[tuple[np.ndarray, np.ndarray], ...]


def _read_csv(path, required: Sequence[str], what: str) -> tuple[dict[str, list[str]], list[int]]:
    """The ``required`` columns of a CSV file as text, and each row's line number.

    UTF-8 (a byte-order mark first is allowed), comma-separated; blank lines are skipped.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{what} {path}: no such file")
    with path.open("rb") as f:
        if b"\x00" in f.read(1 << 16):
            raise ValueError(f"{what} {path}: the file is binary, expected CSV text")
    try:
        with path.open(newline="", encoding="utf-8-sig") as f:
            return _columns(csv.reader(f), required, f"{what} {path}")
    except UnicodeDecodeError:
        raise ValueError(f"{what} {path}: the file is not UTF-8 text, expected CSV") from None
    except csv.Error as e:
        raise ValueError(f"{what} {path}: not readable as CSV ({e})") from None


def _columns(reader, required: Sequence[str], where: str) -> tuple[dict[str, list[str]], list[int]]:
    try:
        header = next(reader)
    except StopIteration:
        raise ValueError(f"{where}: the file is empty") from None
    names = [h.strip().lower() for h in header]
    missing = [c for c in required if c not in names]
    if missing:
        sep = separator_message(where, header[0], ",".join(required)) if len(header) == 1 else None
        if sep:
            raise ValueError(sep)
        raise ValueError(
            f"{where}: missing column(s) {', '.join(missing)}; expected a header "
            f"with {','.join(required)} (found {','.join(names) or 'nothing'})"
        )
    idx = {c: names.index(c) for c in required}
    cols: dict[str, list[str]] = {c: [] for c in required}
    lines: list[int] = []
    for row in reader:
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) < len(names):
            raise ValueError(
                f"{where} line {reader.line_num}: {len(row)} fields, expected {len(names)}"
            )
        for c, i in idx.items():
            cols[c].append(row[i].strip())
        lines.append(reader.line_num)
    if not lines:
        raise ValueError(f"{where}: no data rows")
    return cols, lines


def _line_list(lines: Sequence[int]) -> str:
    """``line 6`` or ``lines 6, 9, ...`` (the first five)."""
    shown = ", ".join(str(n) for n in lines[:5]) + (" ..." if len(lines) > 5 else "")
    return f"line {shown}" if len(lines) == 1 else f"lines {shown}"


def _floats(
    values: list[str],
    name: str,
    where: str,
    lines: Sequence[int],
    *,
    limit: float | None = None,
    unit: str = "",
) -> np.ndarray:
    out = np.empty(len(values))
    bad = []
    for i, v in enumerate(values):
        try:
            out[i] = float(v)
        except ValueError:
            out[i] = np.nan
        if not np.isfinite(out[i]):
            bad.append(lines[i])
    if bad:
        raise ValueError(
            f"{where}: column {name} has {len(bad)} NaN, empty or non-numeric "
            f"value(s) ({_line_list(bad)})"
        )
    if limit is not None:
        beyond = np.flatnonzero(np.abs(out) > limit)
        if beyond.size:
            k = int(beyond[0])
            raise ValueError(
                f"{where} line {lines[k]}, column {name}: {out[k]:.6g} is beyond "
                f"±{limit:g} {unit}"
                + (
                    f" ({beyond.size} values are beyond it: "
                    f"{_line_list([lines[j] for j in beyond])})"
                    if beyond.size > 1
                    else ""
                )
            )
    return out


def _encoder(values: list[str], where: str, max_states: int, lines: Sequence[int]) -> np.ndarray:
    e = _floats(values, "encoder", where, lines)
    if np.any(e < 0) or np.any(e != np.rint(e)):
        raise ValueError(f"{where}: encoder states must be non-negative integers")
    top = float(e.max())
    if top >= max_states:  # before any table is sized from it
        raise ValueError(
            f"{where}: encoder state {top:.0f} is beyond the largest encoder this accepts "
            f"({max_states} states per revolution, states 0 .. {max_states - 1})"
        )
    return e.astype(np.int64)


def read_log(
    path,
    *,
    encoder_states: int | None = None,
    max_states: int = MAX_ENCODER_STATES,
    encoder_states_option: str = ENCODER_STATES_OPTION,
) -> RigLog:
    """Read a log CSV ``run,encoder,i_a,i_b,i_c,torque`` and average it per state.

    ``max_states`` bounds the encoder resolution; every size is checked (against it and
    against the rows the log holds: each run visits every state) before the per-state
    tables are allocated. Currents beyond ±:data:`I_LIMIT` A and torques beyond
    ±:data:`TAU_LIMIT` Nm are refused. ``encoder_states_option`` is how the messages
    name the encoder resolution to give (the caller's option or field).
    """
    cols, lines = _read_csv(path, LOG_COLUMNS, "log")
    n_rows = len(lines)
    where = f"log {path}"
    if encoder_states is not None and not 8 <= int(encoder_states) <= max_states:
        raise ValueError(f"{where}: {encoder_states} encoder states: give 8 to {max_states} states")
    empty = [lines[k] for k, x in enumerate(cols["run"]) if not x]
    if empty:
        raise ValueError(
            f"{where} {_line_list(empty)}: the run column is empty (each row names its run)"
        )
    enc = _encoder(cols["encoder"], where, max_states, lines)
    I = np.column_stack(
        [_floats(cols[c], c, where, lines, limit=I_LIMIT, unit="A") for c in ("i_a", "i_b", "i_c")]
    )
    tau = _floats(cols["torque"], "torque", where, lines, limit=TAU_LIMIT, unit="Nm")
    top = int(enc.max())
    if encoder_states is None:
        n = 1 << max(3, top.bit_length())  # smallest power of two above the top state
        if n > max_states:
            n = max_states
    else:
        n = int(encoder_states)
        if top >= n:
            raise ValueError(f"{where}: encoder state {top} does not fit {n} encoder states")
    labels = cols["run"]
    index: dict[str, int] = {}
    lab = np.empty(n_rows, dtype=np.int64)
    for k, x in enumerate(labels):
        lab[k] = index.setdefault(x, len(index))
        if len(index) > MAX_RUNS:
            raise ValueError(f"{where}: more than {MAX_RUNS} runs")
    runs = tuple(index)
    if n_rows < len(runs) * n:  # every run visits every state: checked before allocating
        raise ValueError(
            f"{where}: {n_rows} rows for {len(runs)} run(s) of {n} encoder states: a run "
            "that covers fewer states is shorter than a revolution (each run needs every "
            f"state at least once; give {encoder_states_option} if the encoder has fewer "
            "states)"
        )
    counts = []
    for r, name in enumerate(runs):
        count = np.bincount(enc[lab == r], minlength=n)
        if np.any(count == 0):
            raise ValueError(
                f"{where}: run {name!r} covers {int(np.count_nonzero(count))} of {n} encoder "
                "states — shorter than a revolution (each run needs every state at least "
                f"once; give {encoder_states_option} if the encoder has fewer states)"
            )
        counts.append(count)
    I_mean = np.empty((len(runs), n, 3))
    t_mean = np.empty((len(runs), n))
    samples = np.empty(len(runs), dtype=int)
    revs = []
    for r, count in enumerate(counts):
        sel = lab == r
        e = enc[sel]
        samples[r] = int(count.min())
        for p in range(3):
            I_mean[r, :, p] = np.bincount(e, weights=I[sel, p], minlength=n) / count
        t_mean[r] = np.bincount(e, weights=tau[sel], minlength=n) / count
        revs.append(_revolutions(e, I[sel], tau[sel], n))
    return RigLog(
        runs=runs, n_enc=n, I_ref=I_mean, tau_meas=t_mean, samples=samples, revolutions=tuple(revs)
    )


def _revolutions(e, I, tau, n):
    """Complete revolutions of a run in logged order (wraps of the encoder split them)."""
    cuts = np.flatnonzero(np.diff(e) < 0) + 1
    Is, ts = [], []
    for seg in np.split(np.arange(e.size), cuts):
        if seg.size == n and np.array_equal(np.sort(e[seg]), np.arange(n)):
            order = seg[np.argsort(e[seg])]
            Is.append(I[order])
            ts.append(tau[order])
    if not Is:
        return np.empty((0, n, 3)), np.empty((0, n))
    return np.stack(Is), np.stack(ts)


def read_emf(path, *, max_states: int = MAX_ENCODER_STATES) -> np.ndarray:
    """Read a back-EMF CSV ``encoder,k_a,k_b,k_c`` into K (n_enc, 3) V·s/rad; values
    beyond ±:data:`sim.spec.K_LIMIT` are refused."""
    cols, lines = _read_csv(path, EMF_COLUMNS, "back EMF")
    where = f"back EMF {path}"
    enc = _encoder(cols["encoder"], where, max_states, lines)
    K = np.column_stack(
        [
            _floats(cols[c], c, where, lines, limit=K_LIMIT, unit="V·s/rad")
            for c in ("k_a", "k_b", "k_c")
        ]
    )
    n = len(lines)
    if n < 8:
        raise ValueError(f"{where}: at least 8 encoder states are needed, got {n}")
    if int(enc.max()) >= n:  # a state beyond the rows: not one row per state
        raise ValueError(
            f"{where}: every encoder state 0 .. {n - 1} must appear exactly "
            f"once (one row per state); state {int(enc.max())} is beyond them"
        )
    count = np.bincount(enc, minlength=n)
    if count.size != n or np.any(count != 1):
        raise ValueError(
            f"{where}: every encoder state 0 .. {n - 1} must appear exactly "
            "once (one row per state)"
        )
    out = np.empty((n, 3))
    out[enc] = K
    return out


def detect_pole_pairs(K: np.ndarray) -> int:
    """Pole pairs from the back EMF: its strongest mechanical order (the fundamental)."""
    A = np.abs(np.fft.rfft(np.asarray(K, dtype=float)[:, 0]))
    return int(np.argmax(A[1:]) + 1)


def write_log(path, runs: Sequence[tuple[str, np.ndarray, np.ndarray, np.ndarray]]) -> None:
    """Write a log CSV from ``(run, encoder (m,), I_ref (m, 3), torque (m,))`` tuples."""
    with Path(path).open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(LOG_COLUMNS)
        for name, e, I, t in runs:
            for k in range(len(e)):
                w.writerow([name, int(e[k]), *(f"{x:.9g}" for x in I[k]), f"{t[k]:.9g}"])


def write_emf(path, K: np.ndarray) -> None:
    """Write a back-EMF CSV ``encoder,k_a,k_b,k_c``."""
    with Path(path).open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(EMF_COLUMNS)
        for k, row in enumerate(np.asarray(K)):
            w.writerow([k, *(f"{x:.10g}" for x in row)])
