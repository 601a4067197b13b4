"""The figures API (``/api/v1/figures``): FigureSets of waveforms, motors, studies, jobs,
calibrations and comparisons, and its 404 / 409 / 422 errors.

Real jobs run through the server where they are quick (rig, study, sensitivity, selftest);
campaign, tolerance and calibration results are stored as those kinds store them (the
same artifact names and summary documents, on small grids)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient
from numpy.testing import assert_allclose
from srvkit import API, make_settings, wait_job
from test_figures_builders import _campaign
from test_figures_kit import check_figure_set, figure_of, table_of, trace

from ripplelab.figures import FigureSet, Table, values
from ripplelab.server import artifacts
from ripplelab.server.db import writing
from ripplelab.server.main import create_app
from ripplelab.server.models import Artifact, Calibration, Job, JobState, Metric

FIG = f"{API}/figures"
F32 = {"rtol": 2e-6, "atol": 1e-6}


def _as_set(d: dict) -> FigureSet:
    """A response as a FigureSet again, to run the chart checks on it."""
    import plotly.graph_objects as go

    fs = FigureSet()
    for f in d["figures"]:
        fs.add(f["key"], f["thesis"], go.Figure(f["figure"]))
    fs.tables = [Table(**t) for t in d["tables"]]
    return fs


def checked(r) -> dict:
    assert r.status_code == 200, r.text
    d = r.json()
    check_figure_set(_as_set(d))
    return d


@pytest.fixture
def client(tmp_path: Path) -> Iterator[TestClient]:
    app = create_app(make_settings(tmp_path / "data"))
    if not any(getattr(r, "path", "").startswith(FIG) for r in app.routes):
        from ripplelab.server.routes.figures import router  # until api_router includes it

        app.include_router(router, prefix=API)
    with TestClient(app) as c:
        yield c


def stored_job(
    client: TestClient,
    kind: str,
    *,
    params: dict[str, Any] | None = None,
    arrays: dict[str, np.ndarray] | None = None,
    summary: dict[str, Any] | None = None,
    metrics: dict[str, float] | None = None,
    state: JobState = JobState.succeeded,
) -> int:
    """A job row with its results stored as the job manager stores them."""
    app = client.app
    root = app.state.settings.artifacts_dir
    with writing(app.state.engine) as s:
        job = Job(kind=kind, params=params or {}, seed=1, state=state)
        s.add(job)
        s.flush()
        rel = f"jobs/{job.id}/1"
        files = [artifacts.write_array(root, rel, k, v) for k, v in (arrays or {}).items()]
        if summary is not None:
            files.append(artifacts.write_json(root, rel, "summary.json", summary))
        for f in files:
            s.add(Artifact(job_id=job.id, **f.row_fields()))
        for k, v in (metrics or {}).items():
            s.add(Metric(job_id=job.id, key=k, value=v))
        return job.id


# ----------------------------------------------------------------------------------------
# Waveform


def test_waveform_figures_tdm_flat_sin_not_on_the_cdu_motor(client):
    """At 4096 states TDM's torque (eq. 2.3) is the reference at every state; SIN ripples
    (every point: full=true)."""
    body = {"motor": {"preset": "cdu"}, "method": "tdm", "tau_ref": 3.0, "overlay": ["SIN"]}
    d = checked(client.post(f"{FIG}/waveform?full=true", json=body))
    tdm = values(trace(d, "waveform", "TDM torque")["y"])
    sin = values(trace(d, "waveform", "SIN torque")["y"])
    assert tdm.size == 4096 and np.ptp(tdm) < 3e-5 and np.ptp(sin) > 0.15
    # the same numbers as POST /waveforms
    w = client.post(f"{API}/waveforms", json={k: v for k, v in body.items() if k != "overlay"})
    assert_allclose(tdm, w.json()["tau"], **F32)
    assert_allclose(
        values(trace(d, "waveform", "TDM i_c")["y"]), np.asarray(w.json()["I_ref"])[:, 2], **F32
    )
    rows = table_of(d, "metrics")["rows"]
    assert [r[0] for r in rows] == ["TDM", "SIN"]
    assert rows[0][2] == pytest.approx(w.json()["metrics"]["pulsating_pct"])


def test_waveform_overlay_star_and_fdm_options(client):
    body = {
        "motor": {"preset": "cdu", "encoder_states": 1024},
        "method": "fdm",
        "L": 9,
        "tau_ref": 2.0,
        "overlay": ["tdm*", "FDM", "PLM"],
    }
    d = checked(client.post(f"{FIG}/waveform", json=body))
    # FDM (with L = 9) once; TDM* with the star constraint: its currents sum to zero
    assert [r[0] for r in table_of(d, "metrics")["rows"]] == ["FDM", "TDM*", "PLM"]
    s = sum(values(trace(d, "waveform", f"TDM* i_{p}")["y"]) for p in "abc")
    assert np.max(np.abs(s)) < 1e-4


@pytest.mark.parametrize(
    ("body", "status", "message"),
    [
        (
            {"motor": {"preset": "cdu"}, "method": "tdm", "tau_ref": 1, "overlay": ["XYZ"]},
            422,
            "unknown method 'XYZ'",
        ),
        (
            {"motor_id": 5, "motor": {"preset": "cdu"}, "method": "tdm", "tau_ref": 1.0},
            422,
            "exactly one of motor_id and motor",
        ),
        ({"motor_id": 99, "method": "tdm", "tau_ref": 1.0}, 404, "motor 99 not found"),
        (
            {"motor": {"preset": "cdu"}, "method": "tdm", "tau_ref": 1.0, "overlay": ["sin"] * 9},
            422,
            "at most 8",
        ),
    ],
)
def test_waveform_bad_input(client, body, status, message):
    r = client.post(f"{FIG}/waveform", json=body)
    assert r.status_code == status
    assert message in r.text


# ----------------------------------------------------------------------------------------
# Motors and studies


def test_motor_figures_of_a_description_and_of_a_stored_motor(client):
    d = checked(
        client.post(f"{FIG}/motor", json={"motor": {"preset": "cdu", "encoder_states": 512}})
    )
    m = client.post(f"{API}/motors", json={"preset": "cdu", "encoder_states": 512}).json()
    table = client.get(f"{API}/motors/{m['id']}/table").json()
    s = checked(client.get(f"{FIG}/motors/{m['id']}"))
    for doc in (d, s):
        assert_allclose(
            values(trace(doc, "emf_mechanical", "k_b")["y"]), np.asarray(table["K"])[:, 1], **F32
        )
        assert_allclose(
            values(trace(doc, "cogging_mechanical", "tau_cog")["y"]), table["tau_cog"], **F32
        )
    assert client.get(f"{FIG}/motors/12345").status_code == 404
    r = client.post(f"{FIG}/motor", json={"motor": {"preset": "nope"}})
    assert r.status_code == 422


def test_study_figures_with_the_thesis_numbers(client):
    d = checked(client.get(f"{FIG}/studies", params={"name": "table-4.2"}))
    rows = table_of(d, "table-4.2")["rows"]
    assert ["thesis", "% current increase", 3.6, 2.7, 2.7, 2.5, 0.0] in rows
    assert client.get(f"{FIG}/studies", params={"name": "table-9.9"}).status_code == 422


# ----------------------------------------------------------------------------------------
# Jobs


def _submit(client, kind, params, seed=1) -> dict:
    r = client.post(f"{API}/jobs", json={"kind": kind, "params": params, "seed": seed})
    assert r.status_code == 201, r.text
    return wait_job(client, r.json()["id"], timeout=300)


def _array(client, job_id: int, name: str) -> np.ndarray:
    res = client.get(f"{API}/results/{job_id}").json()
    a = next(a for a in res["artifacts"] if a["name"] == f"{name}.npy")
    return np.asarray(client.get(f"{API}/artifacts/{a['id']}/json").json()["data"])


def test_rig_job_figures_are_its_logs(client):
    """A real rig run: the torque, current and tracking traces are the stored logs (every
    point: full=true)."""
    job = _submit(client, "rig", {"method": "tdm", "tau_ref": 2.0, "f_hz": 1.0, "revs": 1})
    assert job["state"] == "succeeded", job
    d = checked(client.get(f"{FIG}/jobs/{job['id']}", params={"full": "true"}))
    tau = _array(client, job["id"], "tau_meas")
    i_fb = _array(client, job["id"], "i_fb")
    assert_allclose(
        values(
            trace(
                d, "torque", "measured torque (piezo sensor: pulsating part only, datasheet gain)"
            )["y"]
        ),
        tau.reshape(-1),
        **F32,
    )
    assert_allclose(
        values(trace(d, "currents", "i_a feedback")["y"]), i_fb[..., 0].reshape(-1), **F32
    )
    assert "TDM at 2 Nm, 1 Hz" in figure_of(d, "currents")["title"]
    # the cdu motor's P = 8: 40 electrical orders are 320 mechanical ones
    assert values(trace(d, "spectrum_mechanical", "true torque")["x"])[-1] == 320
    rows = {r[0]: r[1] for r in table_of(d, "metrics")["rows"]}
    metrics = client.get(f"{API}/results/{job['id']}").json()["metrics"]
    assert rows["pulsating torque, measured"] == pytest.approx(metrics["pulsating_pct"])


def test_study_and_sensitivity_jobs(client):
    study = _submit(client, "study", {"name": "fig-4.7"})
    d = checked(client.get(f"{FIG}/jobs/{study['id']}"))
    assert figure_of(d, "fig-4.7")["thesis"] == "fig. 4.7"
    sens = _submit(
        client,
        "sensitivity",
        {
            "motor": {"preset": "cdu", "encoder_states": 512},
            "tau_ref": [1.0, 3.0],
            "n_points": 11,
            "grid_points": 5,
        },
    )
    d = checked(client.get(f"{FIG}/jobs/{sens['id']}"))
    x = _array(client, sens["id"], "alpha_a_values")
    assert_allclose(values(trace(d, "curve_alpha_a", "TDM ripple")["x"]), x, **F32)
    z = _array(client, sens["id"], "grid_0_ripple_pct")
    assert_allclose(values(figure_of(d, "grid_0")["figure"]["data"][0]["z"]), z, **F32)


def test_job_errors_unknown_not_finished_and_no_figures(client):
    assert client.get(f"{FIG}/jobs/4242").status_code == 404
    queued = stored_job(client, "rig", state=JobState.running)
    r = client.get(f"{FIG}/jobs/{queued}")
    assert r.status_code == 409 and "is running" in r.json()["detail"]
    failed = stored_job(client, "rig", state=JobState.failed)
    assert client.get(f"{FIG}/jobs/{failed}").status_code == 409
    st = _submit(client, "selftest", {"n": 3})
    r = client.get(f"{FIG}/jobs/{st['id']}")
    assert r.status_code == 422 and "'selftest' job, which has no figures" in r.text
    # a succeeded rig job whose logs are not there
    bare = stored_job(client, "rig", arrays={"tau_meas": np.zeros((1, 8))})
    r = client.get(f"{FIG}/jobs/{bare}")
    assert r.status_code == 409 and "tau_true" in r.json()["detail"]
    assert client.get(f"{FIG}/jobs/0").status_code == 422


def test_campaign_and_tolerance_jobs_from_their_stored_results(client):
    summary, arrays = _campaign()
    jid = stored_job(
        client,
        "campaign",
        summary=summary,
        arrays={**arrays, "tau_cog": arrays["cogging_calibrated"]},
    )
    d = checked(client.get(f"{FIG}/jobs/{jid}"))
    assert_allclose(
        values(figure_of(d, "surface_uncalibrated_SIN")["figure"]["data"][0]["z"]),
        arrays["ripple_pct"][0, 0],
        **F32,
    )
    assert figure_of(d, "summary")["thesis"] == "fig. 7.23"
    rng = np.random.default_rng(0)
    tid = stored_job(
        client,
        "tolerance",
        summary={"configurations": ["SIN", "TDM"], "summary": {}},
        arrays={
            "uncalibrated_pct": rng.uniform(2, 9, (5, 2)),
            "calibrated_pct": rng.uniform(0, 2, (5, 2)),
            "epsilon": rng.normal(0.8, 0.01, 5),
        },
    )
    d = checked(client.get(f"{FIG}/jobs/{tid}"))
    assert figure_of(d, "tolerance_epsilon")
    broken = stored_job(
        client,
        "campaign",
        summary=summary,
        arrays={k: v for k, v in arrays.items() if k != "ripple_pct"},
    )
    r = client.get(f"{FIG}/jobs/{broken}")
    assert r.status_code == 409 and "ripple_pct" in r.json()["detail"]


# ----------------------------------------------------------------------------------------
# Calibrations and compare


def _calibration(client, *, job_id=None, source="upload") -> int:
    app = client.app
    root = app.state.settings.artifacts_dir
    f = artifacts.write_array(root, "cal/x", "tau_cog", np.sin(np.arange(64) * 0.3))
    with writing(app.state.engine) as s:
        a = Artifact(**f.row_fields())
        s.add(a)
        s.flush()
        c = Calibration(
            name="cal",
            source=source,
            job_id=job_id,
            alpha=[0.8, 0.8, 0.8],
            beta=[0.1, 0.0, -0.1],
            epsilon=0.8,
            metrics={"sensor": "dynamic"},
            cogging_artifact_id=a.id,
        )
        s.add(c)
        s.flush()
        return c.id


def test_calibration_figures(client):
    cid = _calibration(client)
    d = checked(client.get(f"{FIG}/calibrations/{cid}"))
    row = table_of(d, "alpha_beta")["rows"][0]
    assert row[:3] == ["a", 0.8, 0.1]  # referred to the dynamic sensor
    assert_allclose(row[3:], [1.0, 0.125])  # as the calibration file has them (/ epsilon)
    assert_allclose(
        values(trace(d, "cogging", "cogging estimate tau_cog*")["y"]),
        np.sin(np.arange(64) * 0.3),
        **F32,
    )
    # a campaign's calibration: the cogging of every set-point (figs 7.21, 7.22)
    summary, arrays = _campaign(n_enc=64)
    jid = stored_job(
        client, "campaign", summary={**summary, "gain": {"min_coherence": 0.97}}, arrays=arrays
    )
    cc = _calibration(client, job_id=jid, source="campaign")
    d = checked(client.get(f"{FIG}/calibrations/{cc}"))
    assert_allclose(
        values(trace(d, "cogging_runs", "5 Nm, 1 Hz")["y"]), arrays["cogging_runs"][-1], **F32
    )
    assert figure_of(d, "cogging_error")["thesis"] == "fig. 7.22"
    rows = {r[0]: r[1] for r in table_of(d, "summary")["rows"]}
    assert rows["H1: smallest coherence over those orders (eq. 5.30)"] == 0.97
    assert client.get(f"{FIG}/calibrations/999").status_code == 404


def test_calibration_job_figures(client):
    """A calibration job's figures: its alpha, beta, epsilon and cogging estimate."""
    tau = np.cos(np.arange(64) * 2 * np.pi * 6 / 64)
    summary = {
        "alpha": [0.8, 1.1, 1.1],
        "beta": [1.0, -0.5, -0.5],
        "epsilon": None,
        "P": 1,
        "sensor": "full",
        "model": "shared",
        "residual_rms": 1e-4,
    }
    jid = stored_job(
        client, "calibration", summary=summary, arrays={"tau_cog": tau}, params={"name": "bench"}
    )
    d = checked(client.get(f"{FIG}/jobs/{jid}"))
    assert table_of(d, "alpha_beta")["rows"][1] == ["b", 1.1, -0.5]
    rows = {r[0]: r[1] for r in table_of(d, "summary")["rows"]}
    assert rows["torque sensor"] == "full" and "system gain epsilon" not in rows
    assert_allclose(values(trace(d, "cogging", "cogging estimate tau_cog*")["y"]), tau, **F32)
    assert "bench" in figure_of(d, "cogging")["title"]


def test_compare_jobs_and_calibrations(client):
    n = 32
    a = {"tau_meas": np.ones((1, n)), "tau_true": np.ones((1, n)), "i_ref": np.ones((1, n, 3))}
    b = {k: 2 * v for k, v in a.items()}
    ja = stored_job(
        client,
        "rig",
        arrays=a,
        metrics={"pulsating_pct": 1.0},
        params={"method": "tdm", "tau_ref": 1.0, "f_hz": 0.5},
    )
    jb = stored_job(
        client,
        "rig",
        arrays=b,
        metrics={"pulsating_pct": 2.0},
        params={"method": "sin", "tau_ref": 1.0, "f_hz": 0.5},
    )
    cid = _calibration(client)
    d = checked(client.get(f"{FIG}/compare", params={"jobs": f"{ja},{jb}", "calibrations": cid}))
    assert_allclose(
        values(trace(d, "torque", f"job {jb} (SIN at 1 Nm, 0.5 Hz) measured")["y"]), np.full(n, 2.0)
    )
    t = table_of(d, "metrics")
    assert t["rows"][0] == ["pulsating_pct", 1.0, 2.0, None]
    assert figure_of(d, "cogging")
    for params, status in (
        ({"jobs": str(ja)}, 422),
        ({"jobs": "1,x"}, 422),
        ({"jobs": f"{ja},4242"}, 404),
        ({"jobs": f"{ja}", "calibrations": "777"}, 404),
        ({"jobs": f"{ja},{stored_job(client, 'rig', state=JobState.queued)}"}, 409),
    ):
        assert client.get(f"{FIG}/compare", params=params).status_code == status, params


def test_waveform_endpoint_timing_is_reported_not_asserted(client):
    """The endpoint's own time at 4096 states, printed for the report (a benchmark, not a
    check): the payload is typed arrays, four traces of 4096 float32."""
    body = {"motor": {"preset": "cdu"}, "method": "tdm", "tau_ref": 3.0}
    client.post(f"{FIG}/waveform", json=body)
    ts = []
    for k in range(10):
        t0 = time.perf_counter()
        r = client.post(f"{FIG}/waveform", json={**body, "tau_ref": 1.0 + 0.3 * k})
        ts.append(time.perf_counter() - t0)
        assert r.status_code == 200
    print(f"figures/waveform p50 {1000 * float(np.median(ts)):.1f} ms, {len(r.content)} bytes")
