"""The campaign job: chapter 7 on the rig through the API, and the calibration it makes."""

from __future__ import annotations

import json

from srvkit import API, wait_job

SMALL = {
    "speeds_hz": [0.5, 1.0],
    "torques": [1.0, 3.0],
    "configurations": ["SIN", "TDM"],
    "revs": 1,
    "induced": False,
    "name": "small campaign",
}


def test_campaign_job_ranks_the_methods_and_makes_a_calibration(client):
    r = client.post(f"{API}/jobs", json={"kind": "campaign", "params": SMALL, "seed": 3})
    assert r.status_code == 201, r.text
    job = wait_job(client, r.json()["id"], timeout=180)
    assert job["state"] == "succeeded", job
    res = client.get(f"{API}/results/{job['id']}").json()
    m = res["metrics"]
    # PRCW with cogging compensation beats the sinusoid; calibration improves the TDM
    assert m["TDM_uncalibrated_mean_pct"] < m["SIN_uncalibrated_mean_pct"]
    assert m["TDM_calibrated_mean_pct"] < m["TDM_uncalibrated_mean_pct"]
    assert 0.7 < m["epsilon"] < 0.9  # the torque sensor's overall gain (§7.5.1)
    cals = client.get(f"{API}/calibrations").json()["data"]
    cal = [c for c in cals if c["job_id"] == job["id"]]
    assert len(cal) == 1 and cal[0]["source"] == "campaign"
    assert cal[0]["name"] == "small campaign" and len(cal[0]["alpha"]) == 3
    exp = client.get(f"{API}/calibrations/{cal[0]['id']}/export/ax8000")
    assert exp.status_code == 200 and exp.text.startswith("order,amplitude_Nm,phase_deg")
    f = json.loads(client.get(f"{API}/calibrations/{cal[0]['id']}/export/calibration").content)
    assert f["format"] == "ripplelab-calibration"
    # handed on in true units: the current chain's gains about their common level, which
    # epsilon carries with the sensor's gain (a dynamic sensor cannot split them), not the
    # sensor-referred ~0.8 that the row reports as eq. 5.1 defines alpha
    assert f["units"] == "true" and all(0.97 < a < 1.03 for a in f["alpha"])
    assert all(0.75 < a < 0.85 for a in cal[0]["alpha"])
    assert all(0.97 < m[f"alpha_{p}"] < 1.03 for p in "abc")


def test_campaign_parameters_are_checked_before_any_row(client):
    before = client.get(f"{API}/jobs").json()["count"]
    for bad in (
        {"torques": [3.0]},  # one set-point cannot be decoupled (§5.2.2)
        {"torques": [1.0, 9.0]},  # beyond the brake's 5 Nm (§7.3)
        {"configurations": ["XYZ"]},
        {"speeds_hz": [0.0, 1.0]},
        {"revs": 0},
        {"configurations": ["SIN"]},  # no PRCW series to decouple
        {"torques": [1.0, 1.0]},
        {"configurations": ["SIN", "TDM", "TDM"]},
        {"speeds_hz": [0.1, 0.2], "torques": [1.0, 5.0]},  # beyond the brake at 0.1 Hz
    ):
        r = client.post(f"{API}/jobs", json={"kind": "campaign", "params": {**SMALL, **bad}})
        assert r.status_code == 422, (bad, r.text)
    assert client.get(f"{API}/jobs").json()["count"] == before


def test_rig_and_sensitivity_jobs_run_on_a_stored_motor(client):
    """A motor stored once (here from harmonic lists) is named by id in later jobs."""
    spec = {
        "name": "bench motor",
        "pole_pairs": 8,
        "encoder_states": 4096,
        "back_emf": {
            "harmonics": [{"order": 1, "amplitude": 0.13}, {"order": 5, "amplitude": 0.004}]
        },
        "cogging": {"harmonics": [{"order": 6, "amplitude": 0.3}], "orders": "electrical"},
    }
    r = client.post(f"{API}/motors", json=spec)
    assert r.status_code == 201, r.text
    mid = r.json()["id"]
    rig = {"method": "tdm", "tau_ref": 2.0, "f_hz": 0.8, "revs": 1, "motor_id": mid}

    def metrics(kind, params):
        r = client.post(f"{API}/jobs", json={"kind": kind, "params": params, "seed": 7})
        job = wait_job(client, r.json()["id"], timeout=120)
        assert job["state"] == "succeeded", job
        return client.get(f"{API}/results/{job['id']}").json()["metrics"]

    stored = metrics("rig", rig)
    inline = metrics("rig", {**{k: v for k, v in rig.items() if k != "motor_id"}, "motor": spec})
    preset = metrics("rig", {k: v for k, v in rig.items() if k != "motor_id"})
    assert stored == inline  # the stored motor's tables are the description's
    assert stored["rms_current"] != preset["rms_current"]  # and not the default cdu motor
    sens = {"motor_id": mid, "tau_ref": [2.0, 4.0], "n_points": 11, "grids": False}
    s_stored = metrics("sensitivity", sens)
    s_inline = metrics(
        "sensitivity", {**{k: v for k, v in sens.items() if k != "motor_id"}, "motor": spec}
    )
    assert s_stored == s_inline
    bad = client.post(f"{API}/jobs", json={"kind": "rig", "params": {**rig, "motor_id": 999}})
    assert bad.status_code == 422 and "999" in bad.text
    both = client.post(f"{API}/jobs", json={"kind": "rig", "params": {**rig, "motor": spec}})
    assert both.status_code == 422 and "either" in both.text
    # the rig's encoder follows the stored motor's tables; too few states per electrical
    # revolution for the 18th electrical order are refused, naming the field and the fix
    coarse = client.post(f"{API}/motors", json={**spec, "encoder_states": 256}).json()["id"]
    r = client.post(f"{API}/jobs", json={"kind": "rig", "params": {**rig, "motor_id": coarse}})
    assert r.status_code == 422 and "motor_id: 256 encoder states" in r.text
    assert "give at least 296 states" in r.text


def test_tolerance_job_reports_the_distribution_over_drawn_rigs(client):
    params = {
        "draws": 2,
        "speeds_hz": [0.5, 1.0],
        "torques": [1.0, 5.0],
        "configurations": ["SIN", "TDM"],
        "revs": 1,
    }
    r = client.post(f"{API}/jobs", json={"kind": "tolerance", "params": params, "seed": 12345})
    assert r.status_code == 201, r.text
    job = wait_job(client, r.json()["id"], timeout=180)
    assert job["state"] == "succeeded", job
    res = client.get(f"{API}/results/{job['id']}").json()
    m = res["metrics"]
    # calibration takes out what the parts put in, on every drawn rig
    assert m["TDM_calibrated_p90_pct"] < m["TDM_uncalibrated_p10_pct"]
    assert 0.0 <= m["share_uncalibrated_prcw_in_band"] <= 1.0
    assert m["median_draw"] in (0.0, 1.0)
    shapes = {a["name"]: a["shape"] for a in res["artifacts"]}
    assert shapes["uncalibrated_pct.npy"] == [2, 2]
    for bad in ({"draws": 0}, {"torques": [1.0, 1.0]}, {"configurations": ["XYZ"]}):
        r = client.post(f"{API}/jobs", json={"kind": "tolerance", "params": {**params, **bad}})
        assert r.status_code == 422, (bad, r.text)
