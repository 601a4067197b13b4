"""On-line PTD on the server: the ``online`` kind (bounded parameters, metrics, arrays,
progress per revolution), its figures (units, the ripple against revolutions, the
estimates, the comparison, the speed study) and the figures API on a stored job."""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydantic import ValidationError
from test_figures_api import FIG, checked, client, stored_job  # noqa: F401 (fixture)
from test_figures_kit import check_figure_set, figure_of, table_of, trace

from ripplelab.figures import values
from ripplelab.figures.online import online_figures
from ripplelab.server.jobs.kinds import get_kind
from ripplelab.server.jobs.kinds.online import OnlineParams

F32 = {"rtol": 2e-6, "atol": 1e-6}


@pytest.fixture(scope="module")
def small():
    """A real on-line run of eight revolutions between two set-points, with the speed
    study: its output as the job stores it, and its progress reports."""
    params = {**OnlineParams(revs=8, torques=[1.0, 5.0]).model_dump(), "seed": 0}
    seen = []
    out = get_kind("online").run(params, lambda f, m: seen.append((f, m)))
    return out, seen


def test_the_online_kind_reports_each_revolution(small):
    out, seen = small
    revs = [m for _, m in seen if m.startswith("revolution ")]
    assert len(revs) == 4 and revs[-1].startswith("revolution 8 of 8")  # per block of two
    fr = [f for f, _ in seen]
    assert fr == sorted(fr) and 0 < fr[-1] <= 1
    doc = json.loads(json.dumps(out.summary))
    assert [r["rev"] for r in doc["revolutions"]] == list(range(1, 9))
    assert set(doc["final_pct"]) == {"1.0", "5.0"} == set(doc["batch_pct"]) == set(doc["peer_pct"])
    for row in doc["revolutions"]:
        assert set(row) >= {
            "rev",
            "tau_ref",
            "f_hz",
            "pulsating_true_pct",
            "alpha",
            "beta",
            "cogging_rms_nm",
        }
        assert len(row["alpha"]) == 3 and len(row["beta"]) == 3
    m = out.metrics
    assert m["final_mean_pct"] < 0.2 * m["uncalibrated_mean_pct"]
    assert m["final_mean_pct"] < m["peer_mean_pct"]
    assert doc["speeds"]["speeds_hz"][0] == 1.0 and "on-line PTD" in doc["speeds"]


def test_online_figures_have_units_and_the_runs_numbers(small):
    out, _ = small
    summary = json.loads(json.dumps(out.summary))
    d = check_figure_set(online_figures(summary, out.arrays))
    f = figure_of(d, "online_ripple")["figure"]
    assert "revolution" in f["layout"]["xaxis"]["title"]["text"]
    assert "% of T_max" in f["layout"]["yaxis"]["title"]["text"]
    each = trace(d, "online_ripple", "each revolution as it ran")
    assert_allclose(values(each["y"]), out.arrays["pulsating_true_pct"], **F32)
    a = trace(d, "online_alpha", "alpha_b")
    assert_allclose(values(a["y"]), out.arrays["alpha"][:, 1], **F32)
    sp = figure_of(d, "online_speeds")["figure"]
    assert "Hz" in sp["layout"]["xaxis"]["title"]["text"]
    t = table_of(d, "online_table")
    assert [r[0] for r in t["rows"]] == [1.0, 5.0]


@pytest.mark.parametrize(
    "bad",
    [
        {"observer": "gyro"},
        {"revs": 1},
        {"forgetting": 0.0},
        {"temperature_rise": 200.0},
        {"torques": [9.0]},
        {"torques": [1.0, 1.0]},
        {"speed_hz": 50.0},
    ],
)
def test_online_params_are_bounded(bad):
    with pytest.raises(ValidationError):
        OnlineParams(**bad)


def test_the_figures_api_draws_a_stored_online_job(client, small):  # noqa: F811
    out, _ = small
    summary = json.loads(json.dumps(out.summary))
    jid = stored_job(client, "online", summary=summary, arrays=out.arrays)
    d = checked(client.get(f"{FIG}/jobs/{jid}"))
    assert figure_of(d, "online_final")
    broken = stored_job(client, "online", summary=summary, arrays={"rev": np.ones(3)})
    r = client.get(f"{FIG}/jobs/{broken}")
    assert r.status_code == 409 and "pulsating_true_pct" in r.json()["detail"]
