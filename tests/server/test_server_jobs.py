"""Jobs: kinds, states, progress, cancel, errors, results and artifacts."""

from __future__ import annotations

import hashlib
import io
import json
import time

import numpy as np
import pytest
from fastapi.testclient import TestClient
from numpy.testing import assert_allclose
from srvkit import API, make_settings, submit, wait_job

from ripplelab.server.main import create_app
from ripplelab.sim.studies import run_study


@pytest.fixture
def process_client(tmp_path):
    s = make_settings(tmp_path / "pdata", executor="process", workers=2)
    with TestClient(create_app(s)) as c:
        yield c


def test_kinds_are_listed_with_their_parameter_schemas(client):
    kinds = {k["name"]: k for k in client.get(f"{API}/jobs/kinds").json()["data"]}
    assert {"selftest", "study"} <= set(kinds)
    assert "table-4.2" in json.dumps(kinds["study"]["params_schema"])


def test_a_job_runs_to_success_with_metrics_and_checksummed_arrays(db_client):
    job = submit(db_client, params={"n": 64, "steps": 3}, seed=7)
    assert job["state"] == "queued" and job["seed"] == 7
    done = wait_job(db_client, job["id"])
    assert done["state"] == "succeeded", done
    assert done["progress"] == 100.0 and done["started_at"] and done["finished_at"]
    res = db_client.get(f"{API}/results/{job['id']}").json()
    noise = np.random.default_rng(7).normal(size=64)
    assert_allclose(res["metrics"]["mean"], noise.mean())
    assert res["summary"] == {"n": 64, "seed": 7}
    (art,) = [a for a in res["artifacts"] if a["name"] == "noise.npy"]
    assert (art["dtype"], art["shape"]) == ("<f8", [64])
    raw = db_client.get(art["url"]).content
    assert hashlib.sha256(raw).hexdigest() == art["sha256"]
    assert_allclose(np.load(io.BytesIO(raw)), noise)
    as_json = db_client.get(f"{API}/artifacts/{art['id']}/json").json()
    assert as_json["shape"] == [64] and len(as_json["data"]) == 64


def test_study_job_reproduces_table_4_2(client):
    job = submit(client, "study", {"name": "table-4.2"})
    assert wait_job(client, job["id"])["state"] == "succeeded"
    res = client.get(f"{API}/results/{job['id']}").json()
    ref = run_study("table-4.2")
    assert res["summary"]["rows"] == json.loads(json.dumps(ref.to_dict(series=False)["rows"]))
    assert_allclose(res["metrics"]["% pulsating torque/SIN"], ref.cell("% pulsating torque", "SIN"))
    names = {a["name"] for a in res["artifacts"]}
    assert {"theta_e_deg.npy", "i_a_tdm.npy", "summary.json"} <= names


def test_bad_submissions_are_422_and_create_nothing(client):
    cases = [
        {"kind": "nope", "params": {}},
        {"kind": "study", "params": {"name": "table-9.9"}},
        {"kind": "selftest", "params": {"n": -1}},
        {"kind": "selftest", "params": {"n": "many"}},
        {"kind": "selftest", "params": {"surprise": 1}},
        {"kind": "selftest", "params": {}, "seed": -5},
        {"kind": "selftest", "params": []},
    ]
    for body in cases:
        r = client.post(f"{API}/jobs", json=body)
        assert r.status_code == 422, (body, r.text)
        assert r.json()["detail"][0]["loc"][0] == "body"
    assert client.get(f"{API}/jobs").json()["count"] == 0


def test_listing_filters_and_pagination(db_client):
    ids = [submit(db_client, params={"n": 1})["id"] for _ in range(5)]
    failing = submit(db_client, params={"fail": True})["id"]
    for i in [*ids, failing]:
        wait_job(db_client, i)
    page = db_client.get(f"{API}/jobs", params={"limit": 2, "offset": 1}).json()
    assert page["count"] == 6
    assert [j["id"] for j in page["data"]] == [ids[4], ids[3]]
    oldest = db_client.get(f"{API}/jobs", params={"limit": 1, "order": "oldest"}).json()
    assert oldest["data"][0]["id"] == ids[0]
    failed = db_client.get(f"{API}/jobs", params={"state": "failed"}).json()
    assert [j["id"] for j in failed["data"]] == [failing]
    both = db_client.get(f"{API}/jobs", params=[("state", "failed"), ("state", "succeeded")])
    assert both.json()["count"] == 6
    assert db_client.get(f"{API}/jobs", params={"kind": "study"}).json()["count"] == 0
    assert db_client.get(f"{API}/jobs", params={"state": "bogus"}).status_code == 422
    assert db_client.get(f"{API}/jobs", params={"limit": 0}).status_code == 422


def test_results_rows_and_comparison(client):
    a = submit(client, params={"n": 10}, seed=1)["id"]
    b = submit(client, params={"n": 10}, seed=2)["id"]
    wait_job(client, a), wait_job(client, b)
    rows = client.get(f"{API}/results", params={"key": "mean"}).json()
    assert rows["count"] == 2 and {r["job_id"] for r in rows["data"]} == {a, b}
    cmp = client.get(f"{API}/results/compare", params=[("job_id", a), ("job_id", b)]).json()
    assert cmp["columns"][:2] == ["job_id", "kind"] and "std" in cmp["columns"]
    assert [r["job_id"] for r in cmp["rows"]] == [a, b]
    assert cmp["rows"][0]["mean"] != cmp["rows"][1]["mean"]


def test_a_failing_job_records_error_and_traceback_and_the_pool_keeps_serving(process_client):
    c = process_client
    bad = submit(c, params={"fail": True})
    good = submit(c, params={"n": 5})
    done = wait_job(c, bad["id"])
    assert done["state"] == "failed"
    assert "failure requested" in done["error"]
    assert "Traceback" in done["traceback"] and "run_selftest" in done["traceback"]
    assert wait_job(c, good["id"])["state"] == "succeeded"
    assert client_artifacts(c, bad["id"]) == []  # nothing half-written
    again = submit(c, params={"n": 5})
    assert wait_job(c, again["id"])["state"] == "succeeded"


def test_a_crashing_worker_fails_its_job_and_the_pool_is_rebuilt(process_client):
    c = process_client
    crash = submit(c, params={"crash": True})
    done = wait_job(c, crash["id"])
    assert done["state"] == "failed"
    assert "died" in done["message"]
    after = [submit(c, params={"n": 3}) for _ in range(3)]
    assert [wait_job(c, j["id"])["state"] for j in after] == ["succeeded"] * 3


def client_artifacts(c, job_id):
    return c.get(f"{API}/artifacts", params={"job_id": job_id}).json()["data"]


def test_cancel_a_running_job(db_client):
    job = submit(db_client, params={"duration_s": 20, "steps": 200})
    wait_job(db_client, job["id"], states=("running",))
    r = db_client.post(f"{API}/jobs/{job['id']}/cancel")
    assert r.status_code == 202 and r.json()["cancel_requested"]
    done = wait_job(db_client, job["id"], timeout=10)
    assert done["state"] == "cancelled"
    assert client_artifacts(db_client, job["id"]) == []
    assert db_client.post(f"{API}/jobs/{job['id']}/cancel").status_code == 409
    assert db_client.post(f"{API}/jobs/999/cancel").status_code == 404


def test_cancel_a_queued_job(tmp_path):
    s = make_settings(tmp_path / "d", workers=1)
    with TestClient(create_app(s)) as c:
        blocker = submit(c, params={"duration_s": 20, "steps": 400})
        queued = submit(c, params={"n": 1})
        assert c.post(f"{API}/jobs/{queued['id']}/cancel").status_code == 202
        assert wait_job(c, queued["id"])["state"] == "cancelled"
        c.post(f"{API}/jobs/{blocker['id']}/cancel")
        assert wait_job(c, blocker["id"])["state"] == "cancelled"


def test_idempotency_key_returns_the_first_job(db_client):
    body = {"kind": "selftest", "params": {"n": 2}, "idempotency_key": "k-1"}
    first = db_client.post(f"{API}/jobs", json=body)
    second = db_client.post(f"{API}/jobs", json=body)
    assert (first.status_code, second.status_code) == (201, 200)
    assert first.json()["id"] == second.json()["id"]
    header = db_client.post(
        f"{API}/jobs",
        json={"kind": "selftest", "params": {"n": 2}},
        headers={"Idempotency-Key": "k-1"},
    )
    assert header.json()["id"] == first.json()["id"]
    clash = db_client.post(f"{API}/jobs", json={**body, "params": {"n": 3}})
    assert clash.status_code == 409
    assert db_client.get(f"{API}/jobs").json()["count"] == 1


def test_server_sent_events_follow_a_job(db_client):
    job = submit(db_client, params={"duration_s": 0.3, "steps": 3})
    with db_client.stream("GET", f"{API}/jobs/{job['id']}/events") as r:
        assert r.headers["content-type"].startswith("text/event-stream")
        text = "".join(r.iter_text())
    events = [b for b in text.split("\n\n") if b.startswith("event:")]
    assert events[-1].startswith("event: end")
    last = json.loads(events[-2].split("data: ", 1)[1])
    assert last["state"] == "succeeded" and last["progress"] == 100.0
    assert db_client.get(f"{API}/jobs/12345/events").status_code == 404


def test_progress_moves_while_running(client):
    job = submit(client, params={"duration_s": 2.0, "steps": 20})
    seen = set()
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        j = client.get(f"{API}/jobs/{job['id']}").json()
        seen.add((j["state"], round(j["progress"])))
        if j["state"] == "succeeded":
            break
        time.sleep(0.02)
    running = {p for s, p in seen if s == "running"}
    assert len({p for p in running if p < 100}) >= 3  # 100 % may show before it is stored
    assert ("succeeded", 100) in seen


def test_rig_job_is_seeded_and_logs_position_based_arrays(client):
    params = {"method": "tdm", "star": True, "tau_ref": 3.0, "f_hz": 2.0, "revs": 1}
    a = submit(client, "rig", params, seed=11)
    b = submit(client, "rig", params, seed=11)
    ja, jb = wait_job(client, a["id"], timeout=120), wait_job(client, b["id"], timeout=120)
    assert (ja["state"], jb["state"]) == ("succeeded", "succeeded"), (ja, jb)
    ra = client.get(f"{API}/results/{a['id']}").json()
    rb = client.get(f"{API}/results/{b['id']}").json()
    files = {x["name"]: x for x in ra["artifacts"]}
    assert files["tau_meas.npy"]["shape"] == [1, 4096]
    assert files["i_ref.npy"]["shape"] == [1, 4096, 3]
    assert {x["name"]: x["sha256"] for x in rb["artifacts"]} == {
        n: x["sha256"] for n, x in files.items()
    }
    # TDM* on the rig with exact motor knowledge but the uncalibrated current chain: the
    # chain's offsets leave some ripple, well under SIN's (about 6 % with the cogging)
    assert 0 < ra["metrics"]["pulsating_pct"] < 3.5
    assert_allclose(ra["metrics"]["f_hz_mean"], 2.0, rtol=0.05)


def test_file_inputs_must_be_existing_artifacts(client):
    r = client.post(
        f"{API}/jobs",
        json={"kind": "calibration", "params": {"log_artifact_id": 5, "emf_artifact_id": 6}},
    )
    assert r.status_code == 422
    assert "artifact 5" in r.json()["detail"][0]["msg"]


def test_sensitivity_sweep_gives_the_tolerance_bands(client):
    job = submit(client, "sensitivity", {"n_points": 41, "grid_points": 5})
    assert wait_job(client, job["id"], timeout=60)["state"] == "succeeded"
    res = client.get(f"{API}/results/{job['id']}").json()
    m = res["metrics"]
    # §5.5: alpha must be known within about 5 %, the cogging within about 10 %
    assert m["alpha_a_band_low"] < 1.0 < m["alpha_a_band_high"]
    assert 0.03 < m["alpha_a_band_high"] - 1.0 < 0.1
    assert 0.05 < m["cog_scale_band_high"] - 1.0 < 0.2
    assert m["nominal_pct"] < 1e-6
    names = {a["name"] for a in res["artifacts"]}
    assert {"alpha_a_values.npy", "alpha_a_ripple_pct.npy", "grid_0_ripple_pct.npy"} <= names
    assert res["summary"]["bands"]["alpha_a"]["thesis"] == "within 5 %"
