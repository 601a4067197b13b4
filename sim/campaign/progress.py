"""A campaign's progress, counted in finished rig runs over the whole campaign."""

from __future__ import annotations

from collections.abc import Callable

Progress = Callable[[float, str], None]
"""``progress(fraction, message)``: fraction of the work done (0..1) and what runs now."""


class Meter:
    """Progress in finished rig runs over the whole campaign (``"rig run 123/374"``).

    The fraction is the runs finished over all the campaign's runs, never going back.
    Inside one compiled batch (the local path) the kernel's counters give the share of
    the batch simulated, counted in runs; on a distributed mapper every finished task is
    one run.
    """

    def __init__(self, total_runs: int, progress: Progress | None):
        self.total = max(int(total_runs), 1)
        self.done = 0.0
        self.cb = progress

    def _report(self, label: str) -> None:
        if self.cb is not None:
            n = min(int(self.done + 1e-9), self.total)
            self.cb(min(self.done / self.total, 1.0), f"{label}: rig run {n}/{self.total}")

    def part(self, n_runs: int, label: str) -> Progress | None:
        """A ``progress(fraction, message)`` for a step of ``n_runs`` runs (a
        :func:`~sim.rig.run_many` call): its fraction moves the campaign's count.
        None when nobody follows the campaign."""
        if self.cb is None:
            return None
        base = self.done

        def report(fraction: float, _message: str = "") -> None:
            done = base + min(max(float(fraction), 0.0), 1.0) * n_runs
            if done > self.done:
                self.done = done
                self._report(label)

        return report

    def finish(self, base: float, n_runs: int, label: str) -> None:
        """A step of ``n_runs`` runs started at count ``base`` is done."""
        self.done = max(self.done, base + n_runs)
        self._report(label)

    def say(self, message: str) -> None:
        """Tell the follower what runs now, at the current count."""
        if self.cb is not None:
            self.cb(min(self.done / self.total, 1.0), message)
