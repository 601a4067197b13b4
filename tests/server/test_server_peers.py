"""The drives' calibrations beside PTD on the server: the ``peers`` kind (bounded
parameters, metrics, arrays), its figures (ripple against torque with units, the learnt
tables against -tau_cog, the cost and results tables) and the figures API on a stored
job."""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydantic import ValidationError
from test_figures_api import FIG, checked, client, stored_job  # noqa: F401 (fixture)
from test_figures_kit import check_figure_set, figure_of, table_of, trace

from ripplelab.figures import values
from ripplelab.figures.peers import peers_figures
from ripplelab.server.jobs.kinds import get_kind
from ripplelab.server.jobs.kinds.peers import PeersParams
from ripplelab.sim.peers import PROCEDURES

F32 = {"rtol": 2e-6, "atol": 1e-6}


@pytest.fixture(scope="module")
def small():
    """A real comparison at one speed and two set-points: its output as the job stores it."""
    kind = get_kind("peers")
    params = {**PeersParams(speeds_hz=[1.0], torques=[1.0, 5.0], revs=1).model_dump(), "seed": 0}
    seen = []
    out = kind.run(params, lambda f, m: seen.append((f, m)))
    return out, seen


def test_the_peers_kind_stores_each_procedure(small):
    out, seen = small
    assert 0 < seen[-1][0] <= 1 and any("ODrive" in m for _, m in seen)
    doc = json.loads(json.dumps(out.summary))
    assert list(doc["procedures"]) == list(PROCEDURES)
    assert doc["procedures"]["sin"]["calibration"] is None
    for name in ("sin+odrive", "sin+moteus", "sin+odrive-online", "tdm+ptd"):
        cal = doc["procedures"][name]["calibration"]
        assert cal["revolutions"] > 0 and cal["sim_s"] > 0 and cal["wall_s"] > 0
    rows = doc["procedures"]["tdm+ptd"]["results"]
    assert [(r["f_hz"], r["tau_ref"]) for r in rows] == [(1.0, 1.0), (1.0, 5.0)]
    assert out.arrays["true_pct"].shape == (len(PROCEDURES), 1, 2)
    m = out.metrics
    # the thesis's calibrated method beats the uncalibrated ones and the drives' maps
    assert m["tdm+ptd_true_pct"] < m["tdm_true_pct"] < m["sin_true_pct"]
    assert m["tdm+ptd_true_pct"] < min(m["sin+odrive_true_pct"], m["sin+moteus_true_pct"])
    assert m["ptd_table_correlation"] > 0.99


def test_peers_figures_have_units_and_the_tables(small):
    out, _ = small
    d = check_figure_set(peers_figures(json.loads(json.dumps(out.summary)), out.arrays))
    f = figure_of(d, "peers_true")["figure"]
    assert "Nm" in f["layout"]["xaxis"]["title"]["text"]
    assert "% of T_max" in f["layout"]["yaxis"]["title"]["text"]
    tr = trace(d, "peers_true", "tdm+ptd")
    assert_allclose(values(tr["y"]), out.arrays["true_pct"][-1].mean(axis=0), **F32)
    cog = trace(d, "peers_tables", "−τ_cog (the rig's true cogging)")
    assert_allclose(values(cog["y"]), -out.arrays["tau_cog"], **F32)
    od = trace(d, "peers_tables", "ODrive v0.5.6 anticogging")
    assert_allclose(values(od["y"]), out.arrays["table_odrive"], **F32)
    cost = table_of(d, "peers_cost")
    assert [r[0] for r in cost["rows"]][0] == "ODrive v0.5.6 anticogging"
    assert all(r[1] > 0 for r in cost["rows"])
    res = table_of(d, "peers_results")
    assert [r[0] for r in res["rows"]] == list(PROCEDURES)


@pytest.mark.parametrize(
    "bad",
    [
        {"torques": [9.0]},
        {"speeds_hz": []},
        {"revs": 0},
        {"torques": [1.0, 1.0]},
        {"speeds_hz": [1.0], "torques": [6.0]},
    ],
)
def test_peers_params_are_bounded(bad):
    with pytest.raises(ValidationError):
        PeersParams(**bad)


def test_the_figures_api_draws_a_stored_peers_job(client, small):  # noqa: F811
    out, _ = small
    jid = stored_job(
        client, "peers", summary=json.loads(json.dumps(out.summary)), arrays=out.arrays
    )
    d = checked(client.get(f"{FIG}/jobs/{jid}"))
    assert figure_of(d, "peers_measured")
    broken = stored_job(client, "peers", summary=out.summary, arrays={"torques": np.ones(2)})
    r = client.get(f"{FIG}/jobs/{broken}")
    assert r.status_code == 409 and "speeds_hz" in r.json()["detail"]
