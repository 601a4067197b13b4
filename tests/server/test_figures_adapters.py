"""Each kind's adapters (``job_figures``, ``compare_item``) read a stored job through the
StoredJob protocol alone and draw what the kind's builder draws from the same results;
the Compare view draws what its items carry, whatever kind they came from."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose
from test_figures_builders import _campaign, _rig_arrays
from test_figures_kit import check_figure_set, figure_of, table_of, trace

from ripplelab.figures import (
    calibration,
    campaign,
    production,
    run,
    sensitivity,
    studies,
    tolerance,
    values,
)
from ripplelab.figures.calibration_arrays import CALIBRATION_ARRAYS
from ripplelab.figures.compare import compare_figures
from ripplelab.figures.stored import StoredJob

F32 = {"rtol": 1e-6, "atol": 1e-6}


class FakeJob:
    """A StoredJob held in memory, recording what the adapters ask of it."""

    def __init__(self, *, id=7, params=None, summary=None, arrays=None, metrics=None, P=4):
        self.id = id
        self.params: dict[str, Any] = dict(params or {})
        self._summary, self._arrays = summary, dict(arrays or {})
        self._metrics, self._P = dict(metrics or {}), P
        self.asked: list[tuple] = []

    def summary(self) -> dict[str, Any]:
        self.asked.append(("summary",))
        if self._summary is None:
            raise ValueError(f"job {self.id} has no stored summary")
        return self._summary

    def arrays(self, names, *, required=()) -> dict[str, np.ndarray]:
        names, required = tuple(names), tuple(required)
        self.asked.append(("arrays", names, required))
        for n in required:
            if n not in self._arrays:
                raise ValueError(f"job {self.id} has no stored array {n!r}")
        return {n: np.asarray(self._arrays[n]) for n in names if n in self._arrays}

    def all_arrays(self, *, skip: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
        self.asked.append(("all_arrays", skip))
        return {k: np.asarray(v) for k, v in self._arrays.items() if not k.startswith(skip)}

    def metrics(self) -> dict[str, float | None]:
        return dict(self._metrics)

    def pole_pairs(self) -> int:
        return self._P


def _same(a, b) -> None:
    """Two FigureSets are the same document."""
    assert a.to_dict() == b.to_dict()


def test_the_fake_is_a_stored_job():
    job: StoredJob = FakeJob()  # the protocol's attributes and methods, statically
    assert job.id == 7 and job.pole_pairs() == 4


# ----------------------------------------------------------------------------------------
# job_figures, per kind


def test_rig_job_draws_its_logs_titled_by_the_run():
    a = _rig_arrays()
    params = {"method": "tdm", "star": True, "tau_ref": 3.0, "f_hz": 1.0}
    job = FakeJob(params=params, arrays=a, metrics={"pulsating_pct": 1.4})
    d = check_figure_set(run.job_figures(job))
    assert "job 7, TDM* at 3 Nm, 1 Hz" in figure_of(d, "torque")["title"]
    assert job.asked == [("arrays", (*run.RIG_ARRAYS, "omega"), run.RIG_ARRAYS)]
    _same(
        run.job_figures(job),
        run.run_figures(a, {"pulsating_pct": 1.4}, pole_pairs=4, title="job 7, TDM* at 3 Nm, 1 Hz"),
    )
    assert figure_of(d, "speed")  # omega is drawn where stored


@pytest.mark.parametrize("missing", ["tau_meas", "i_true"])
def test_rig_job_without_a_required_log_is_refused(missing):
    a = _rig_arrays()
    del a[missing]
    with pytest.raises(ValueError, match=missing):
        run.job_figures(FakeJob(arrays=a))


def test_campaign_job_leaves_out_the_replay_and_the_calibration_arrays():
    summary, arrays = _campaign()
    stored = {**arrays, "replay_tau_meas": np.ones((2, 64)), "gain_order": np.arange(5)}
    stored["z"] = np.zeros((6, 64))
    job = FakeJob(summary=summary, arrays=stored)
    fs = campaign.job_figures(job)
    (call,) = [c for c in job.asked if c[0] == "all_arrays"]
    assert set(call[1]) == {"replay_", *CALIBRATION_ARRAYS}
    _same(fs, campaign.campaign_figures(summary, arrays))


def test_a_job_without_its_summary_is_refused():
    _, arrays = _campaign()
    with pytest.raises(ValueError, match="summary"):
        campaign.job_figures(FakeJob(arrays=arrays))


def test_tolerance_production_and_sensitivity_jobs_draw_every_array():
    rng = np.random.default_rng(3)
    tol_summary = {"configurations": ["SIN", "TDM"], "summary": {}}
    tol_arrays = {
        "uncalibrated_pct": rng.uniform(2, 9, (5, 2)),
        "calibrated_pct": rng.uniform(0, 1, (5, 2)),
    }
    _same(
        tolerance.job_figures(FakeJob(summary=tol_summary, arrays=tol_arrays)),
        tolerance.tolerance_figures(tol_summary, tol_arrays),
    )
    prod_arrays = {"before_pct": rng.uniform(1, 3, 8), "after_pct": rng.uniform(0, 1, 8)}
    _same(
        production.job_figures(FakeJob(summary={}, arrays=prod_arrays)),
        production.production_figures({}, prod_arrays),
    )
    x = np.linspace(0.9, 1.1, 5)
    sens_arrays = {"alpha_a_values": x, "alpha_a_ripple_pct": 10 * np.abs(x - 1)}
    sens_summary = {"method": "tdm", "threshold_pct": 1.0, "bands": {}}
    _same(
        sensitivity.job_figures(FakeJob(summary=sens_summary, arrays=sens_arrays)),
        sensitivity.sensitivity_figures(sens_summary, sens_arrays),
    )


def test_study_job_hands_its_arrays_on_as_the_series():
    from ripplelab.sim.studies import run_study

    doc = run_study("fig-4.3").to_dict(series=True)
    series = doc.pop("series")
    job = FakeJob(summary=doc, arrays={k: np.asarray(v) for k, v in series.items()})
    _same(studies.job_figures(job), studies.study_figures({**doc, "series": series}))


def _calibration_job(**kw) -> FakeJob:
    n = 64
    tau = 0.4 * np.sin(np.arange(n) * 2 * np.pi * 12 / n)
    summary = {"alpha": [0.8, 0.81, 0.79], "beta": [0.1, -0.2, 0.05], "epsilon": 0.8}
    summary.update(P=4, runs=[1, 2], sensor="dynamic", cogging_rms=0.28)
    arrays = {"tau_cog": tau, "cogging_runs": np.stack([tau, 1.1 * tau])}
    return FakeJob(summary=summary, arrays=arrays, **kw)


def test_calibration_job_draws_its_estimate_and_names_its_runs():
    job = _calibration_job(params={"name": "bench 2"})
    d = check_figure_set(calibration.job_figures(job))
    assert job.asked[1] == (
        "arrays",
        ("tau_cog", "cogging_runs", *CALIBRATION_ARRAYS),
        ("tau_cog",),
    )
    assert "bench 2" in table_of(d, "alpha_beta")["title"]
    assert_allclose(
        values(trace(d, "cogging_runs", "run 2")["y"]), 1.1 * job._arrays["tau_cog"], **F32
    )
    unnamed = check_figure_set(calibration.job_figures(_calibration_job()))
    assert "job 7" in table_of(unnamed, "alpha_beta")["title"]


def test_calibration_job_without_its_cogging_estimate_is_refused():
    job = _calibration_job()
    del job._arrays["tau_cog"]
    with pytest.raises(ValueError, match="tau_cog"):
        calibration.job_figures(job)


# ----------------------------------------------------------------------------------------
# compare_item and compare_figures


def test_compare_items_say_what_they_carry():
    a = _rig_arrays()
    rig = run.compare_item(FakeJob(id=1, params={"method": "sin"}, arrays=a, metrics={"m": 1.0}))
    assert rig["label"] == "job 1 (SIN)" and rig["kind"] == "rig" and rig["metrics"] == {"m": 1.0}
    assert sorted(rig["runs"]) == ["i_ref", "tau_meas", "tau_true"]
    assert "runs" not in run.compare_item(FakeJob(arrays={"tau_true": a["tau_true"]}))

    summary, arrays = _campaign()
    summary.update(alpha=[1.0, 0.9, 1.1], beta=[0.0, 0.1, -0.1], epsilon=0.8)
    camp = campaign.compare_item(FakeJob(id=2, summary=summary, arrays={"tau_cog": np.ones(8)}))
    assert camp["label"] == "job 2 (campaign)" and camp["epsilon"] == 0.8
    assert camp["means"]["configurations"] == ["SIN", "TDM"]
    assert camp["means"]["stats"] == summary["stats"]
    assert_allclose(camp["cogging"], np.ones(8))

    cal = calibration.compare_item(_calibration_job(id=3))
    assert cal["label"] == "job 3 (calibration)" and "alpha" not in cal
    assert_allclose(cal["cogging"], _calibration_job()._arrays["tau_cog"])

    d = check_figure_set(compare_figures([rig, camp, cal]))
    assert [f["key"] for f in d["figures"]] == ["torque", "current", "campaign_summary", "cogging"]
    assert [r[0] for r in table_of(d, "alpha_beta")["rows"]] == ["job 2 (campaign)"]


def test_a_stored_calibration_compares_by_its_row_of_table_7_1():
    item = calibration.calibration_compare_item(
        "calibration 4 (bench)",
        {
            "alpha": [1, 1, 1],
            "beta": [0, 0, 0],
            "epsilon": 0.9,
            "metrics": {"x": 1.0, "ok": True, "s": "a"},
        },
        np.zeros(8),
    )
    assert item["metrics"] == {"x": 1.0} and item["kind"] == "calibration"
    other = {"label": "job 5 (study)", "kind": "study", "metrics": {"x": 2.0}}
    d = check_figure_set(compare_figures([item, other]))
    assert table_of(d, "alpha_beta")["rows"] == [["calibration 4 (bench)", 1, 1, 1, 0, 0, 0, 0.9]]
    assert table_of(d, "metrics")["rows"] == [["x", 1.0, 2.0]]
    assert [f["key"] for f in d["figures"]] == ["cogging"]


def test_what_is_drawn_follows_the_items_keys_not_their_kind():
    a = _rig_arrays()
    items = [
        {"label": "one", "kind": "anything", "metrics": {}, "runs": a},
        {"label": "two", "kind": "rig", "metrics": {}},  # a rig without logs: metrics only
    ]
    d = check_figure_set(compare_figures(items))
    assert_allclose(
        values(trace(d, "torque", "one measured")["y"]), a["tau_meas"].mean(axis=0), **F32
    )
    assert [t["name"] for t in figure_of(d, "torque")["figure"]["data"]] == [
        "one measured",
        "one true",
    ]
    generic = [
        {"label": f"job {k}", "kind": "tolerance", "metrics": {"p": float(k)}} for k in (1, 2)
    ]
    d = check_figure_set(compare_figures(generic))
    assert d["figures"] == [] and table_of(d, "metrics")["rows"] == [["p", 1.0, 2.0]]
