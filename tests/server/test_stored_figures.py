"""What a campaign job and a calibration job store for the pages, end to end through the
server: H1 and its coherence (figs 7.17, 7.18), the decoupled torque (figs 7.19, 7.20),
the configurations' currents (fig. 7.26) and the campaign's runs replayed in the 3D rig
(issue 13: "a run of a campaign").

One reduced campaign (two speeds, two set-points, SIN and TDM, one revolution) runs once
for the module (about 10 s on one core)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient
from numpy.testing import assert_allclose
from srvkit import API, make_settings, wait_job
from test_figures_kit import check_figure_set, figure_of, trace

from ripplelab.figures import FigureSet, Table, values
from ripplelab.server.main import create_app
from ripplelab.server.rig3d.catalog import DbRunCatalog
from ripplelab.server.rig3d.replay import parse_key
from ripplelab.server.rig3d.viewer import embed_url, parse_selection
from ripplelab.sim.evaluate import pulsating_pct
from ripplelab.sim.ptd import CurrentScaling, measured_torque
from ripplelab.sim.ptd.logs import write_emf, write_log

FIG = f"{API}/figures"
F32 = {"rtol": 2e-6, "atol": 1e-6}
SMALL = {
    "speeds_hz": [0.5, 1.0],
    "torques": [1.0, 3.0],
    "configurations": ["SIN", "TDM"],
    "revs": 1,
    "induced": False,
    "name": "stored campaign",
}


def _as_set(d: dict) -> FigureSet:
    """A response as a FigureSet again, to run the chart checks on it."""
    import plotly.graph_objects as go

    fs = FigureSet()
    for f in d["figures"]:
        fs.add(f["key"], f["thesis"], go.Figure(f["figure"]))
    fs.tables = [Table(**t) for t in d["tables"]]
    return fs


@pytest.fixture(scope="module")
def served(tmp_path_factory) -> Iterator[tuple[TestClient, dict]]:
    data = tmp_path_factory.mktemp("stored") / "data"
    with TestClient(create_app(make_settings(data))) as c:
        r = c.post(f"{API}/jobs", json={"kind": "campaign", "params": SMALL, "seed": 3})
        assert r.status_code == 201, r.text
        job = wait_job(c, r.json()["id"], timeout=300)
        assert job["state"] == "succeeded", job
        cal = [x for x in c.get(f"{API}/calibrations").json()["data"] if x["job_id"] == job["id"]]
        yield c, {"job": job["id"], "calibration": cal[0]["id"]}


def _array(c: TestClient, job_id: int, name: str) -> np.ndarray:
    rows = c.get(f"{API}/artifacts", params={"job_id": job_id, "limit": 500}).json()["data"]
    a = next(x for x in rows if x["name"] == f"{name}.npy")
    return np.asarray(c.get(f"{API}/artifacts/{a['id']}/json").json()["data"])


def test_campaign_calibration_draws_h1_and_the_decoupled_torque(served):
    c, ids = served
    d = c.get(f"{FIG}/calibrations/{ids['calibration']}", params={"full": "true"}).json()
    check_figure_set(_as_set(d))
    # fig. 7.18: |H1| over the kept orders is the system gain epsilon (its real part's mean,
    # eq. 5.29), with the coherence of eq. 5.30 at least the campaign's 0.9 threshold
    eps = c.get(f"{API}/results/{ids['job']}").json()["metrics"]["epsilon"]
    mag = values(trace(d, "h1_kept_magnitude", "|H1|")["y"])
    coh = values(trace(d, "h1_kept_coherence", "coherence")["y"])
    assert mag.size >= 3 and 0.7 < eps < 0.9
    assert_allclose(np.mean(mag), eps, rtol=0.05)
    assert np.all(coh >= 0.9)
    phase = values(trace(d, "h1_kept_phase", "phase of H1")["y"])
    assert np.max(np.abs(phase)) < 20.0  # "the phase lag is close to zero" (§7.5.1)
    # fig. 7.17 draws every order with commanded torque over the injected range, the
    # multiples of the pole pairs among them; fig. 7.18 leaves those out
    x_all = values(trace(d, "h1_all_magnitude", "|H1|")["x"])
    x_kept = values(trace(d, "h1_kept_magnitude", "|H1|")["x"])
    assert set(x_kept) <= set(x_all) and 8 in x_all and 8 not in x_kept
    assert x_all.max() <= x_kept.max() + 8
    # fig. 7.19: the parts add up to the measured torque (eq. 5.11) ...
    fig = figure_of(d, "decoupled")["figure"]
    part = {t["name"]: values(t["y"]) for t in fig["data"]}
    assert_allclose(
        part["electromagnetic X y"] + part["residual z"],
        part["measured torque"],
        atol=1e-5,
    )
    # ... and the cogging part of z is, over the set-points, the calibration's cogging
    # estimate (§5.2.2), which is the same shape as the true cogging read by the sensor
    z, rest = _array(c, ids["job"], "z"), _array(c, ids["job"], "rest")
    tau_cog = _array(c, ids["job"], "cogging_calibrated")
    assert_allclose(np.mean(z - rest, axis=0), tau_cog, atol=1e-5)
    assert figure_of(d, "decoupled_spectrum")["thesis"] == "fig. 7.20"


def test_campaign_figures_carry_the_currents_of_fig_7_26(served):
    c, ids = served
    d = c.get(f"{FIG}/jobs/{ids['job']}", params={"full": "true"}).json()  # every point
    check_figure_set(_as_set(d))
    cur = _array(c, ids["job"], "currents_phase_a")  # (n_cfg, n_t, n_enc)
    assert cur.shape == (2, 2, 4096)
    sin = values(trace(d, "currents_3_Nm", "SIN")["y"])
    tdm = values(trace(d, "currents_3_Nm", "TDM")["y"])
    assert_allclose(tdm, cur[1, 1], **F32)
    # SIN is a sinusoid at the electrical frequency plus the calibration's offset (eqs
    # 5.12-5.15); TDM's cogging compensation puts power in the other orders
    P = 8

    def outside(x: np.ndarray) -> float:
        a = np.abs(np.fft.rfft(x)) ** 2
        return float((a.sum() - a[0] - a[P]) / a.sum())

    assert outside(sin) < 1e-6
    assert outside(tdm) > 1e-4


def test_a_campaigns_runs_are_listed_and_replayed(served):
    c, ids = served
    jid = ids["job"]
    replay = c.get(f"{API}/results/{jid}").json()["summary"]["replay"]
    # the runs at the speed nearest 1 Hz, both stages, both configurations, both set-points
    assert len(replay["runs"]) == 8 and {r["f_hz"] for r in replay["runs"]} == {1.0}
    assert replay["bytes"] == 8 * 4096 * 9 * 4 + 8 * (4 + 4 + 8 + 8)
    app = c.app
    catalog = DbRunCatalog(app.state.engine, app.state.settings.artifacts_dir)
    runs = dict(catalog.runs())
    keys = {
        r["stage"] + " " + r["configuration"] + f" {r['tau_ref']:g}": k
        for k, r in enumerate(replay["runs"])
    }
    k_sin = f"{jid}-{keys['uncalibrated SIN 3']}"
    k_tdm = f"{jid}-{keys['calibrated TDM 3']}"
    assert runs[k_sin] == "campaign uncalibrated SIN 3 Nm 1 Hz"
    sin, tdm = catalog.load(k_sin), catalog.load(k_tdm)
    # one revolution at 1 Hz: about a second; the rotor turns with the logged position
    assert sin.revs == 1 and sin.n_enc == 4096 and 0.9 < sin.duration < 1.1
    fr = sin.frame(sin.duration / 2)
    assert abs(fr.theta - np.pi) < 0.1 and 5.0 < fr.omega < 7.5
    # the measured pulsating torque replayed: uncalibrated SIN ripples far more than
    # calibrated TDM (fig. 7.23)
    rip = [
        pulsating_pct(np.array([r.frame(t).tau_meas for t in np.linspace(0, 0.99, 2000)]), 5.0)
        for r in (sin, tdm)
    ]
    assert rip[0] > 3 * rip[1]
    stored = _array(c, jid, "replay_i_ref")[keys["calibrated TDM 3"], 0]
    assert_allclose(tdm.frame(0.0).i_ref, stored[0], **F32)
    with pytest.raises(KeyError, match="no run 99"):
        catalog.load(f"{jid}-99")
    with pytest.raises(KeyError, match="not a campaign"):
        catalog.load("999999-0")
    with pytest.raises(KeyError, match="not a run"):
        catalog.load("x-1")


def test_run_keys_in_the_viewers_url():
    assert parse_key("12") == 12 and parse_key("7-3") == "7-3" and parse_key("7-x") is None
    url = embed_url("127.0.0.1", 8123, "7-3", 12)
    from urllib.parse import parse_qs, urlsplit

    ws = parse_qs(urlsplit(url).query)["websocket"][0]
    assert parse_selection(urlsplit(ws).path + "?" + urlsplit(ws).query) == ("7-3", 12)


def test_an_uploaded_logs_calibration_draws_its_decoupled_torque(tmp_path: Path):
    """A full-sensor log of TDM tables on a plant with Table 7.1's current errors: the
    cogging part of each set-point's residual is the motor's true cogging (§5.2.2)."""
    from ripplelab.sim.methods import reference_current
    from ripplelab.sim.motor import cdu_motor

    n_enc = 512
    motor = cdu_motor(n_enc=n_enc)
    truth = CurrentScaling(alpha=[0.8, 1.118, 1.118], beta=[1.0, -0.5, -0.5])
    I = np.stack([reference_current(motor.with_cogging(None), "tdm", t) for t in (1.0, 3.0, 5.0)])
    T = measured_torque(motor, truth, I, sensor="full", n_rev=2, revolutions=True)
    runs = [
        (
            f"{t:g}Nm",
            np.tile(np.arange(n_enc), Tk.shape[0]),
            np.tile(Ik, (Tk.shape[0], 1)),
            Tk.reshape(-1),
        )
        for t, Ik, Tk in zip((1, 3, 5), I, T, strict=True)
    ]
    write_log(tmp_path / "log.csv", runs)
    write_emf(tmp_path / "emf.csv", motor.K)
    with TestClient(create_app(make_settings(tmp_path / "data"))) as c:
        r = c.post(
            f"{API}/calibrations",
            files={
                "log": ("log.csv", (tmp_path / "log.csv").read_bytes(), "text/csv"),
                "emf": ("emf.csv", (tmp_path / "emf.csv").read_bytes(), "text/csv"),
            },
            data={"name": "bench"},
        )
        assert r.status_code == 202, r.text
        job = wait_job(c, r.json()["id"], timeout=120)
        assert job["state"] == "succeeded", job
        cid = c.get(f"{API}/calibrations").json()["data"][0]["id"]
        for d in (
            c.get(f"{FIG}/calibrations/{cid}").json(),
            c.get(f"{FIG}/jobs/{job['id']}").json(),
        ):
            check_figure_set(_as_set(d))
            fig = figure_of(d, "decoupled")
            assert "at run 1Nm" in fig["title"]
            cog = values(trace(d, "decoupled", "cogging part of z")["y"])
            assert_allclose(cog, motor.tau_cog, atol=1e-3 * np.max(np.abs(motor.tau_cog)))
            # per set-point cogging, labelled with the log's run names (fig. 7.21)
            assert values(trace(d, "cogging_runs", "run 5Nm")["y"]).size == n_enc
            # a full sensor needs no epsilon: no H1 to draw
            assert not [f for f in d["figures"] if f["key"].startswith("h1_")]
