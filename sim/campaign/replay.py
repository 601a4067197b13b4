"""The runs a campaign keeps for the 3D replay: one logged revolution of each (§6.5.1)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..rig import OperatingPoint

REPLAY_F_HZ = 1.0
"""Speed whose runs the campaign keeps for the 3D replay: the top of the thesis's
operating range (0.5–1 Hz, §7.4); the campaign's speed nearest it."""
REPLAY_LOGS = ("t", "omega", "tau_meas", "i_ref", "i_true")


def replay_logs(
    stage_runs: Sequence[Sequence[Sequence]],
    configurations: Sequence[str],
    ops: Sequence[OperatingPoint],
    *,
    f_hz: float = REPLAY_F_HZ,
) -> dict[str, np.ndarray]:
    """The last logged revolution of every run at one speed, as float32 (§6.5.1 logs).

    Parameters
    ----------
    stage_runs : sequence
        ``[stage][configuration][operating point]`` of ``RigRun``.
    configurations : sequence of str
    ops : sequence of OperatingPoint
        The operating points of each series, in run order.
    f_hz : float
        The speed kept: the operating points at the campaign's speed nearest it.

    Returns
    -------
    dict
        ``t`` (edge times from the revolution's first edge, s), ``omega`` (rad/s),
        ``tau_meas`` (Nm), each ``(n_runs, 1, n_enc)``; ``i_ref``, ``i_true`` (A)
        ``(n_runs, 1, n_enc, 3)``; and the run index: ``stage`` (0 uncalibrated, 1
        calibrated), ``configuration`` (index into ``configurations``), ``tau_ref``
        (Nm) and ``f_hz`` (Hz), each ``(n_runs,)``.
    """
    if not ops or not configurations:
        return {}
    speeds = np.array(sorted({float(op.f_hz) for op in ops}))
    keep_f = float(speeds[np.argmin(np.abs(speeds - f_hz))])
    keep = [j for j, op in enumerate(ops) if float(op.f_hz) == keep_f]
    logs: dict[str, list] = {k: [] for k in REPLAY_LOGS}
    index: dict[str, list] = {"stage": [], "configuration": [], "tau_ref": [], "f_hz": []}
    for si, runs_s in enumerate(stage_runs):
        for k, runs in enumerate(runs_s):
            for j in keep:
                r = runs[j]
                for name in REPLAY_LOGS:
                    x = np.asarray(getattr(r, name), dtype=float)[-1:]
                    if name == "t":
                        x = x - x[0, 0]
                    logs[name].append(x.astype(np.float32))
                index["stage"].append(si)
                index["configuration"].append(k)
                index["tau_ref"].append(float(ops[j].tau_ref))
                index["f_hz"].append(keep_f)
    out = {name: np.stack(v) for name, v in logs.items()}
    out["stage"] = np.asarray(index["stage"], dtype=np.int32)
    out["configuration"] = np.asarray(index["configuration"], dtype=np.int32)
    out["tau_ref"] = np.asarray(index["tau_ref"])
    out["f_hz"] = np.asarray(index["f_hz"])
    return out
