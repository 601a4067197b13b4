"""Which points of a batch run together in one compiled call, and on which core.

The kernel runs the points of one call side by side in lanes (:mod:`sim.rig.kernel`),
which share every :data:`~sim.rig.records.PARAMS` field but each point's brake and drive
set-point. :func:`lane_groups` groups a batch's points so, longest runs first, and deals
each group out to the cores.
"""

from __future__ import annotations

import numpy as np

N_LANES = 16
"""Operating points one core runs side by side (:mod:`~sim.rig.kernel`'s lanes)."""

_PER_POINT = ("c_brake", "omega_set")
"""The :data:`~sim.rig.records.PARAMS` fields that may differ between the points of one
compiled call: each point's brake and drive set-point."""


def lane_groups(prm: np.ndarray, init: np.ndarray, n_groups: int = 1) -> list[np.ndarray]:
    """The points of a batch as the kernel runs them: the points that share every
    :data:`~sim.rig.records.PARAMS` field but :data:`_PER_POINT` go into one group,
    longest runs first (so that the lanes' tail is short); each group is dealt out to
    ``n_groups`` cores, longest run to the least loaded. Returns ``orders``: for each
    compiled call, an ``(n_groups, m)`` array of point indices padded with -1."""
    key = prm.copy()
    for f in _PER_POINT:
        key[f] = 0
    raw = [key[o].tobytes() for o in range(prm.shape[0])]
    groups: dict[bytes, list[int]] = {}
    for o, kb in enumerate(raw):
        groups.setdefault(kb, []).append(o)
    out = []
    for members in groups.values():
        steps = init["n_steps"][members]
        ranked = [members[q] for q in np.argsort(-steps, kind="stable")]
        cores: list[list[int]] = [[] for _ in range(max(1, min(n_groups, len(ranked))))]
        load = [0] * len(cores)
        for o in ranked:
            q = load.index(min(load))
            cores[q].append(o)
            load[q] += int(init["n_steps"][o])
        m = max(len(cq) for cq in cores)
        orders = np.full((len(cores), m), -1, np.int64)
        for q, cq in enumerate(cores):
            orders[q, : len(cq)] = cq
        out.append(orders)
    return out
