"""The campaign's progress counts its finished rig runs over the whole campaign.

A campaign is the open-circuit test (one run per speed), the harmonic injection (one run
per table), the two stages' series (every configuration at every set-point) and the
induced-error check (two series). Its progress is the runs finished over all of them,
``"rig run k/N"``, monotonic and reaching 1.
"""

from __future__ import annotations

import re

import numpy as np

from ripplelab.sim.campaign import CampaignSettings, run_campaign
from ripplelab.sim.dispatch import LocalMapper, use_mapper

SMALL = CampaignSettings(
    speeds_hz=(0.5, 1.0),
    torques=(1.0, 3.0),
    configurations=("SIN", "TDM"),
    revs=1,
    induced=False,
)
"""2 speeds x 2 torques x 2 configurations, one revolution: 2 open-circuit runs, 8
injection tables and 2 x 8 series runs, 26 in all."""

COUNT = re.compile(r"rig run (\d+)/(\d+)")


class SplitHere(LocalMapper):
    """A distributed mapper that runs its pieces here, one after another: ``run_many``
    splits into one piece per run, as on a cluster."""

    distributed = True


def _record(settings):
    seen: list[tuple[float, str]] = []
    res = run_campaign(settings=settings, progress=lambda f, m: seen.append((f, m)))
    return res, seen


def _counts(seen):
    out = []
    for _, m in seen:
        if (hit := COUNT.search(m)) is not None:
            out.append((int(hit[1]), int(hit[2])))
    return out


def test_split_campaign_counts_every_rig_run_once_in_order_and_equals_the_batched_one():
    """On a distributed mapper every finished run moves the count by one: after the
    open-circuit batch (2 runs, one compiled call) the counts are 3, 4, ..., 26 of 26,
    the fraction is k/26 and never goes back; the runs are the batched campaign's, bit
    for bit (each run carries its seed)."""
    with use_mapper(SplitHere()):
        split, seen = _record(SMALL)
    counts = _counts(seen)
    assert {n for _, n in counts} == {26}
    distinct = list(dict.fromkeys(k for k, _ in counts))
    assert distinct == list(range(2, 27))
    fractions = [f for f, _ in seen]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0
    for (f, m), (k, n) in zip([(f, m) for f, m in seen if COUNT.search(m)], counts, strict=True):
        assert f == k / n, m
    batched = run_campaign(settings=SMALL)
    for name, v in batched.arrays().items():
        assert np.array_equal(v, split.arrays()[name], equal_nan=True), name


def test_batched_campaign_progress_counts_runs_exactly_at_each_step(campaign_progress):
    """In one process (each stage one compiled batch) the count is exact at the end of
    every step: 2 open-circuit runs, 36 uncalibrated, 8 injected, 36 calibrated and 12 of
    the induced-error check, 94 in all; the fraction never goes back and ends at 1."""
    seen = campaign_progress
    counts = _counts(seen)
    assert {n for _, n in counts} == {94}
    ks = [k for k, _ in counts]
    assert ks == sorted(ks)
    for step_end in (2, 38, 46, 82, 94):
        assert step_end in ks
    fractions = [f for f, _ in seen]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0
