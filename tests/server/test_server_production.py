"""The production-line study on the server: its figures (histograms before and after,
units on the axes, the tables) from a small result, and its job kind (bounded parameters,
metrics and per-motor arrays)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydantic import ValidationError
from test_figures_api import FIG, checked, client, stored_job  # noqa: F401 (fixture)
from test_figures_kit import check_figure_set, figure_of, table_of, trace

from ripplelab.figures import values
from ripplelab.figures.production import production_figures
from ripplelab.server.jobs.kinds import get_kind
from ripplelab.server.jobs.kinds.production import ProductionParams

F32 = {"rtol": 2e-6, "atol": 1e-6}


def _small():
    rng = np.random.default_rng(4)
    before, after = rng.uniform(1.5, 6.0, 40), rng.uniform(0.08, 1.2, 40)
    arrays = {
        "before_pct": before,
        "after_pct": after,
        "before_meas_pct": 0.8 * before,
        "after_meas_pct": after + 0.3,
        "epsilon": rng.normal(0.82, 0.02, 40),
    }
    summary = {
        "summary": {
            "before": {
                "p10": 2.0,
                "p50": 3.5,
                "p90": 5.5,
                "worst": 6.0,
                "share_under_1_pct": 0.0,
                "share_under_0.5_pct": 0.0,
            },
            "after": {
                "p10": 0.1,
                "p50": 0.6,
                "p90": 1.1,
                "worst": 1.2,
                "share_under_1_pct": 0.8,
                "share_under_0.5_pct": 0.4,
            },
            "target_share": 0.95,
        },
        "search": [
            {
                "revs": 1,
                "setpoints": 2,
                "test_revs": 2,
                "p50": 0.7,
                "worst": 1.3,
                "share_under_1_pct": 0.9,
                "meets_target": False,
            },
            {
                "revs": 2,
                "setpoints": 3,
                "test_revs": 6,
                "p50": 0.5,
                "worst": 0.9,
                "share_under_1_pct": 1.0,
                "meets_target": True,
            },
        ],
    }
    return summary, arrays


def test_histograms_before_and_after_carry_each_motor():
    summary, arrays = _small()
    d = check_figure_set(production_figures(summary, arrays))
    h = figure_of(d, "production_after")["figure"]
    assert "% of T_max" in h["layout"]["xaxis"]["title"]["text"]
    assert "motors" in h["layout"]["yaxis"]["title"]["text"]
    b = trace(d, "production_before", "before: uncalibrated")
    a = trace(d, "production_after", "after: PTD-calibrated")
    assert b["type"] == a["type"] == "histogram"
    assert_allclose(values(b["x"]), arrays["before_pct"], **F32)
    assert_allclose(values(a["x"]), arrays["after_pct"], **F32)
    m = trace(d, "production_measured", "after: PTD-calibrated")
    assert_allclose(values(m["x"]), arrays["after_meas_pct"], **F32)
    mb = trace(d, "production_measured", "before: uncalibrated")
    assert m["xbins"] == mb["xbins"]  # one set of bins: the bars compare
    sc = trace(d, "production_before_after", "motor")
    assert_allclose(values(sc["x"]), arrays["before_pct"], **F32)
    assert_allclose(values(sc["y"]), arrays["after_pct"], **F32)
    dist = table_of(d, "production_distribution")
    assert dist["rows"][1] == ["after (true)", 0.1, 0.6, 1.1, 1.2, 80.0, 40.0]
    search = table_of(d, "production_search")
    assert [r[-1] for r in search["rows"]] == ["no", "yes"]
    assert search["rows"][1][5] == 100.0


def test_a_result_without_its_arrays_is_refused():
    summary, arrays = _small()
    with pytest.raises(ValueError, match="after_pct"):
        production_figures(summary, {"before_pct": arrays["before_pct"]})
    with pytest.raises(ValueError, match="same n"):
        production_figures(
            summary, {"before_pct": arrays["before_pct"], "after_pct": arrays["after_pct"][:3]}
        )


@pytest.mark.parametrize(
    "bad", [{"motors": 0}, {"motors": 5000}, {"setpoints": 1}, {"revs": 9}, {"motors": "3"}]
)
def test_production_params_are_bounded(bad):
    with pytest.raises(ValidationError):
        ProductionParams(**bad)


def test_the_production_kind_stores_metrics_and_per_motor_arrays():
    kind = get_kind("production")
    params = {**ProductionParams(motors=2, setpoints=2).model_dump(), "seed": 3}
    seen = []
    out = kind.run(params, lambda f, m: seen.append(f))
    assert 0 < seen[-1] <= 1
    assert out.arrays["before_pct"].shape == (2,) and out.arrays["alpha"].shape == (2, 3)
    assert out.metrics["motors"] == 2.0
    assert out.metrics["after_p50_pct"] < out.metrics["before_p50_pct"]
    assert 0.0 <= out.metrics["after_share_under_1_pct"] <= 1.0
    doc = json.loads(json.dumps(out.summary))
    assert doc["settings"]["seed"] == 3 and len(doc["after_pct"]) == 2
    check_figure_set(production_figures(doc, out.arrays))


def test_the_figures_api_draws_a_stored_production_job(client):  # noqa: F811
    summary, arrays = _small()
    jid = stored_job(client, "production", summary=summary, arrays=arrays)
    d = checked(client.get(f"{FIG}/jobs/{jid}"))
    a = trace(d, "production_after", "after: PTD-calibrated")
    assert_allclose(values(a["x"]), arrays["after_pct"], **F32)
    broken = stored_job(
        client, "production", summary=summary, arrays={"after_pct": arrays["after_pct"]}
    )
    r = client.get(f"{FIG}/jobs/{broken}")
    assert r.status_code == 409 and "before_pct" in r.json()["detail"]
