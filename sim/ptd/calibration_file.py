"""The calibration file: a :class:`~sim.ptd.compensate.Calibration` as JSON, and back.

``"format": "ripplelab-calibration"``, ``"version": 1``: ``P``, ``n_enc``, ``method``,
``star``, ``sensor``, ``alpha`` [3], ``beta`` [3] (A), ``epsilon`` (or null), ``tau_ref``
[n_sp] (Nm), ``tau_cog`` [n_enc] (Nm, the cogging estimate), ``K`` [n_enc][3] (V·s/rad),
``I_ref`` [n_sp][n_enc][3] (A, eq. 5.15), ``adc`` {``counts_per_A``, ``offset``} (eqs 7.16,
7.19), ``residual_rms`` (Nm). The exports for firmware are :mod:`sim.ptd.exports`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .compensate import Calibration

FORMAT_NAME = "ripplelab-calibration"
FORMAT_VERSION = 1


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
