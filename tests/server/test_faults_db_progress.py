"""A job's progress stays within 0-100 % and its message counts the work done.

The issue's report, "progress 1.31" beside "open-circuit test done: rig run 6/434", is a
default campaign after its open-circuit test: 6 of its 434 rig runs, 1.38 % of the
campaign, which the campaign job reports as 95 % of its own progress (the rest is the
calibration it builds): 1.31 %. A job's ``progress`` is a percentage.
"""

from __future__ import annotations

import math
import re

import pytest

from ripplelab.server.jobs.kinds import get_kind
from ripplelab.server.jobs.transitions import percent
from ripplelab.server.jobs.worker import ProgressReporter, Task, execute

COUNT = re.compile(r"rig run (\d+)/(\d+)")


class Recorder(ProgressReporter):
    """A worker's progress reporter that keeps every report instead of writing a file:
    the fractions the kind hands it and the reports the API process would read."""

    def __init__(self, task: Task) -> None:
        super().__init__(task, min_interval_s=0.0)
        self.fractions: list[float] = []
        self.reports: list[dict] = []

    def __call__(self, fraction: float, message: str = "") -> None:
        self.fractions.append(float(fraction))
        super().__call__(fraction, message)

    def cancelled(self) -> bool:
        return False

    def write(self, **fields) -> None:
        self.reports.append(fields)


def test_default_campaign_job_reports_monotonic_progress_and_counts_that_reach_their_total(
    tmp_path,
):
    """A default campaign job (6 speeds x 5 set-points, 6 configurations, the induced-error
    check: 434 rig runs) hands its reporter fractions within [0, 1], never going back;
    the reports' per cents follow them; every "rig run k/N" has N = 434 and k <= N, never
    going back, and reaches 434; after the open-circuit test it says 6/434 at 1.31 %."""
    kind = get_kind("campaign")
    params = kind.params.model_validate({}).model_dump(mode="json")
    task = Task(
        job_id=1,
        attempt=1,
        kind="campaign",
        params=params,
        seed=7,
        artifacts_root=str(tmp_path),
        rel_dir="jobs/1/1",
        progress_path=str(tmp_path / "progress.json"),
        cancel_path=str(tmp_path / "cancel"),
    )
    rec = Recorder(task)
    outcome = execute(task, progress=rec, store=lambda task, output: [])
    assert outcome.status == "succeeded", outcome.error

    assert all(0.0 <= f <= 1.0 for f in rec.fractions)
    assert rec.fractions == sorted(rec.fractions)
    pcts = [r["progress"] for r in rec.reports]
    assert all(0.0 <= p <= 100.0 for p in pcts) and pcts == sorted(pcts)
    counts = [(int(m[1]), int(m[2])) for r in rec.reports if (m := COUNT.search(r["message"]))]
    assert {n for _, n in counts} == {434}
    ks = [k for k, _ in counts]
    assert ks == sorted(ks) and max(ks) == 434
    oc = next(r for r in rec.reports if r["message"].startswith("open-circuit test done"))
    assert oc["message"].endswith("rig run 6/434")
    assert oc["progress"] == pytest.approx(100 * 0.95 * 6 / 434)  # 1.31 %


@pytest.mark.parametrize(
    ("reported", "stored"),
    [(1.31, 1.31), (131.0, 100.0), (-5.0, 0.0), (math.nan, 0.0), (math.inf, 0.0), (None, 0.0)],
)
def test_a_report_beyond_0_to_100_percent_is_stored_within_it(reported, stored):
    """The guard of the job rows: whatever a progress file says, the row's progress is a
    per cent within [0, 100] (0 for none or not a number)."""
    assert percent(reported) == stored
