"""REST jobs on a user's motor: any pole count and encoder resolution on the rig, and
what the rig cannot measure refused at submission with the field and the fix."""

from __future__ import annotations

import json
from pathlib import Path

from srvkit import API, wait_job

TEN_POLE = json.loads(
    (Path(__file__).resolve().parents[2] / "examples" / "ten-pole.json").read_text()
)
RIG = {"method": "tdm", "tau_ref": 3.0, "f_hz": 1.0, "revs": 1, "motor": TEN_POLE}


def _submit(client, kind, params):
    return client.post(f"{API}/jobs", json={"kind": kind, "params": params, "seed": 2})


def test_a_ten_pole_4000_state_motor_runs_on_the_rig(client):
    """The 10-pole example (4000 states, a binary encoder) inline and stored: the rig job
    logs one row per state, the TDM flattens the 6th electrical order of SIN."""
    r = _submit(client, "rig", RIG)
    assert r.status_code == 201, r.text
    job = wait_job(client, r.json()["id"], timeout=120)
    assert job["state"] == "succeeded", job
    res = client.get(f"{API}/results/{job['id']}").json()
    tdm = res["metrics"]
    arts = {a["name"]: a for a in res["artifacts"]}
    assert "tau_meas.npy" in arts
    mid = client.post(f"{API}/motors", json=TEN_POLE).json()["id"]
    stored = {k: v for k, v in RIG.items() if k != "motor"} | {"motor_id": mid, "method": "sin"}
    job = wait_job(client, _submit(client, "rig", stored).json()["id"], timeout=120)
    assert job["state"] == "succeeded", job
    sin = client.get(f"{API}/results/{job['id']}").json()["metrics"]
    assert tdm["pulsating_pct_true"] < sin["pulsating_pct_true"]
    assert abs(tdm["tau_ref"] - 3.0) < 1e-12


def test_what_the_rig_cannot_measure_is_refused_at_submission(client):
    before = client.get(f"{API}/jobs").json()["count"]
    cases = [
        # the 6th electrical order at 6 P f = 180 Hz: above 756 Hz / 5 (§6.3.2)
        ("rig", {**RIG, "f_hz": 6.0}, ["f_hz:", "run at 5.04 Hz or less"]),
        # beyond the brake at 0.5 Hz (§7.3)
        ("rig", {**RIG, "f_hz": 0.5, "tau_ref": 8.0}, ["tau_ref:", "beyond the brake"]),
        # an estimate of another resolution
        (
            "rig",
            {**RIG, "estimate": {"preset": "cdu"}},
            ["estimate:", "give the estimate the motor's encoder_states"],
        ),
        (
            "campaign",
            {"motor": TEN_POLE, "speeds_hz": [0.5, 6.0], "torques": [1.0, 3.0]},
            ["speeds_hz:", "run at 5.04 Hz or less"],
        ),
        # no triplen harmonics: a common current offset is invisible to the PTD
        (
            "campaign",
            {
                "motor": {
                    **TEN_POLE,
                    "back_emf": {"harmonics": [{"order": 1, "amplitude": 0.2}]},
                },
                "speeds_hz": [0.5, 1.0],
                "torques": [1.0, 3.0],
            },
            ["motor:", "triplen", "3rd harmonic"],
        ),
    ]
    for kind, params, words in cases:
        r = _submit(client, kind, params)
        assert r.status_code == 422, (params, r.text)
        for w in words:
            assert w in r.text, (w, r.text)
    # a stored motor is checked the same way, the field named motor_id
    flat = {**TEN_POLE, "back_emf": {"harmonics": [{"order": 1, "amplitude": 0.2}]}}
    mid = client.post(f"{API}/motors", json=flat).json()["id"]
    r = _submit(
        client,
        "campaign",
        {"motor_id": mid, "speeds_hz": [0.5, 1.0], "torques": [1.0, 3.0]},
    )
    assert r.status_code == 422 and "motor_id: the back EMF" in r.text
    no_inline = {k: v for k, v in RIG.items() if k != "motor"}
    r = _submit(client, "rig", no_inline | {"motor_id": mid, "f_hz": 6.0})
    assert r.status_code == 422
    assert client.get(f"{API}/jobs").json()["count"] == before
    assert client.get(f"{API}/health").status_code == 200


def test_the_rig_job_reports_progress_while_the_rig_runs(monkeypatch):
    """The rig kind's run function hands the rig's progress on between 0.1 and 0.9."""
    from ripplelab.server.jobs.kinds.rig import RigParams, run_rig
    from ripplelab.sim.rig import startup

    monkeypatch.setattr(startup, "PROGRESS_POLL_S", 0.005)
    params = RigParams.model_validate({**RIG, "revs": 4, "f_hz": 0.5}).model_dump(mode="json")
    seen = []
    run_rig({**params, "seed": 1}, lambda f, m: seen.append((f, m)))
    during = [f for f, m in seen if m.startswith("rig:") and "done" not in m.split(",")[-1]]
    assert len(during) >= 2, seen
    assert all(0.1 <= f <= 0.9 for f in during)
    assert during[-1] > during[0]


def test_a_campaign_on_a_stored_ten_pole_motor_calibrates_it(client):
    """Chapter 7's campaign on the stored 10-pole motor: the PTD calibration lowers the
    TDM's ripple, the cogging estimate's orders are the motor's (30th, 60th mechanical),
    and the calibration row names the motor."""
    mid = client.post(f"{API}/motors", json=TEN_POLE).json()["id"]
    params = {
        "motor_id": mid,
        "speeds_hz": [0.5, 1.0],
        "torques": [1.0, 3.0],
        "configurations": ["SIN", "TDM"],
        "revs": 1,
        "induced": False,
        "name": "ten-pole campaign",
    }
    r = _submit(client, "campaign", params)
    assert r.status_code == 201, r.text
    job = wait_job(client, r.json()["id"], timeout=300)
    assert job["state"] == "succeeded", job
    m = client.get(f"{API}/results/{job['id']}").json()["metrics"]
    assert m["TDM_calibrated_mean_pct"] < 0.3 * m["TDM_uncalibrated_mean_pct"]
    assert all(0.97 < m[f"alpha_{p}"] < 1.03 for p in "abc")  # true units
    assert abs(m["beta_b"] - 1.512) < 0.1  # the rig's phase-b offset (A)
    (cal,) = [
        c for c in client.get(f"{API}/calibrations").json()["data"] if c["job_id"] == job["id"]
    ]
    assert cal["motor_id"] == mid
