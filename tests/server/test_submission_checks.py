"""What a job cannot run is refused at submission (422, nothing written) with the message
``POST /waveforms`` gives for the same input; what is stored says what ran; the listing
and comparison routes refuse what does not exist."""

from __future__ import annotations

import math

import pytest
from pydantic import ValidationError
from srvkit import API, submit, wait_job

RIG = {"method": "tdm", "tau_ref": 3.0, "f_hz": 0.7, "revs": 1}


def _count(client) -> int:
    return client.get(f"{API}/jobs").json()["count"]


def _message(r) -> str:
    assert r.status_code == 422, r.text
    (err,) = r.json()["detail"]
    return err["msg"]


def _waveform_message(client, **body) -> str:
    r = client.post(f"{API}/waveforms", json={"tables": False, **body})
    return _message(r)


def _zero_emf_motor(client) -> int:
    """A stored motor whose back EMF is zero at every state (8 pole pairs, 4096 states)."""
    csv = "encoder,k_a,k_b,k_c\n" + "".join(f"{i},0,0,0\n" for i in range(4096))
    r = client.post(
        f"{API}/motors/upload",
        files={"emf": ("emf.csv", csv, "text/csv")},
        data={"pole_pairs": "8"},
    )
    assert r.status_code == 201, r.text
    return r.json()["id"]


# ----------------------------------------------------------------------------------------
# The method's reference current, checked as /waveforms checks it


def test_a_rig_job_giving_L_to_the_tdm_is_refused_as_waveforms_refuses_it(client):
    before = _count(client)
    r = client.post(f"{API}/jobs", json={"kind": "rig", "params": {**RIG, "L": 3}})
    want = _waveform_message(client, motor={"preset": "cdu"}, method="tdm", tau_ref=3.0, L=3)
    assert _message(r) == want == "L and N are options of the fdm method only"
    assert _count(client) == before


@pytest.mark.parametrize("limits", [{"L": 100, "N": 1}, {"N": 5}])
def test_a_rig_fdm_job_whose_N_is_below_L_is_refused_as_waveforms_refuses_it(client, limits):
    """Eq. 2.16 is under-constrained with N < L (§2.5.3); the rig's default L is 9, as
    /waveforms' harmonic-limit rule gives on the cdu motor."""
    before = _count(client)
    params = {**RIG, "method": "fdm", **limits}
    r = client.post(f"{API}/jobs", json={"kind": "rig", "params": params})
    want = _waveform_message(client, motor={"preset": "cdu"}, method="fdm", tau_ref=3.0, **limits)
    assert _message(r) == want
    assert want.startswith("N: the current harmonic limit")
    assert _count(client) == before


def test_rig_and_sensitivity_jobs_on_a_stored_motor_without_back_emf_are_refused(client):
    """Eq. 2.27 divides by sum_p k_p^2: a zero back EMF is refused at submission as
    /waveforms refuses it, as the campaign already refused it (no triplen content)."""
    mid = _zero_emf_motor(client)
    before = _count(client)
    want = _waveform_message(client, motor_id=mid, method="tdm", tau_ref=3.0)
    assert "eq. 2.27" in want
    rig = client.post(f"{API}/jobs", json={"kind": "rig", "params": {**RIG, "motor_id": mid}})
    assert _message(rig) == want
    sens = {"motor_id": mid, "grids": False, "n_points": 5}
    r = client.post(f"{API}/jobs", json={"kind": "sensitivity", "params": sens})
    assert _message(r) == want
    sin = client.post(
        f"{API}/jobs", json={"kind": "rig", "params": {**RIG, "method": "sin", "motor_id": mid}}
    )
    assert _message(sin) == _waveform_message(client, motor_id=mid, method="sin", tau_ref=3.0)
    r = client.post(f"{API}/jobs", json={"kind": "campaign", "params": {"motor_id": mid}})
    assert r.status_code == 422 and "triplen" in r.text
    assert _count(client) == before


def test_a_sensitivity_job_on_an_inline_motor_the_method_cannot_run_is_refused(client):
    """The PLM needs a q-component of the back EMF that never reaches zero (§2.7.2): a
    phase-a-only back EMF has none at some states."""
    motor = {
        "pole_pairs": 8,
        "back_emf": {"harmonics": [{"order": 1, "amplitude": 0.1}], "scale": [1.0, 0.0, 0.0]},
    }
    r = client.post(
        f"{API}/jobs", json={"kind": "sensitivity", "params": {"motor": motor, "method": "plm"}}
    )
    want = _waveform_message(client, motor=motor, method="plm", tau_ref=1.0)
    assert _message(r) == want
    assert want.startswith("K: the PLM needs")


# ----------------------------------------------------------------------------------------
# What is stored says what ran


def test_a_job_on_a_stored_motor_stores_its_motor_id_and_no_default_motor(client, settings):
    """The rig job's parameters name the stored motor only; its results, figures and 3D
    replay read them as before."""
    from ripplelab.server.jobs.kinds.campaign import CampaignParams
    from ripplelab.server.jobs.kinds.sensitivity import SensitivityParams
    from ripplelab.server.rig3d.catalog import DbRunCatalog

    mid = client.post(f"{API}/motors", json={"preset": "cdu"}).json()["id"]
    job = submit(client, "rig", {**RIG, "motor_id": mid})
    assert job["params"]["motor_id"] == mid and "motor" not in job["params"]
    assert wait_job(client, job["id"], timeout=120)["state"] == "succeeded"
    assert "motor" not in client.get(f"{API}/jobs/{job['id']}").json()["params"]
    assert client.get(f"{API}/results/{job['id']}").json()["metrics"]["tau_ref"] == 3.0
    assert client.get(f"{API}/figures/jobs/{job['id']}").status_code == 200
    replay = DbRunCatalog(client.app.state.engine, settings.artifacts_dir).load(job["id"])
    assert replay is not None
    # the other kinds on a motor the same; an inline motor is stored as given
    sens = submit(client, "sensitivity", {"motor_id": mid, "grids": False, "n_points": 5})
    assert "motor" not in sens["params"]
    assert wait_job(client, sens["id"], timeout=120)["state"] == "succeeded"
    assert client.get(f"{API}/figures/jobs/{sens['id']}").status_code == 200
    for model in (SensitivityParams, CampaignParams):
        assert "motor" not in model.model_validate({"motor_id": mid}).model_dump(mode="json")
    inline = submit(client, "rig", RIG)["params"]
    assert inline["motor"]["preset"] == "cdu" and inline["motor_id"] is None


# ----------------------------------------------------------------------------------------
# The series a campaign decouples


def test_a_campaign_without_tdm_decouples_the_first_prcw_configuration_listed():
    """The thesis decouples the uncalibrated TDM series (§7.5.2); without it, the first
    PRCW configuration listed; the default campaign's settings are the thesis's."""
    from ripplelab.sim.campaign import CampaignSettings

    assert CampaignSettings() == CampaignSettings(decouple_with="TDM")
    assert CampaignSettings(configurations=("SIN", "TDM*", "TDM")).decouple_with == "TDM"
    assert CampaignSettings(configurations=("TDM*", "FDM")).decouple_with == "TDM*"
    assert CampaignSettings(configurations=("SIN", "FDM", "PLM")).decouple_with == "FDM"
    with pytest.raises(ValueError, match="PRCW series"):
        CampaignSettings(configurations=("SIN",))


def test_campaign_and_tolerance_jobs_of_sin_alone_are_refused_naming_configurations(client):
    before = _count(client)
    for kind in ("campaign", "tolerance"):
        r = client.post(f"{API}/jobs", json={"kind": kind, "params": {"configurations": ["SIN"]}})
        msg = _message(r)
        assert msg.startswith("configurations ('SIN',): the PTD calibration decouples")
        assert "decouple_with" not in msg and "CampaignSettings" not in msg
    assert _count(client) == before


def test_a_campaign_without_tdm_runs_and_says_which_series_it_decoupled(client):
    params = {
        "speeds_hz": [0.5, 1.0],
        "torques": [1.0, 3.0],
        "configurations": ["TDM*", "FDM"],
        "revs": 1,
        "induced": False,
    }
    job = wait_job(client, submit(client, "campaign", params)["id"], timeout=300)
    assert job["state"] == "succeeded", job
    summary = client.get(f"{API}/results/{job['id']}").json()["summary"]
    assert summary["settings"]["decouple_with"] == "TDM*"
    assert summary["decoupled_with"]["configuration"] == "TDM*"
    assert "TDM is not among the configurations" in summary["decoupled_with"]["why"]
    m = client.get(f"{API}/results/{job['id']}").json()["metrics"]
    assert m["TDM*_calibrated_mean_pct"] < m["TDM*_uncalibrated_mean_pct"]


# ----------------------------------------------------------------------------------------
# Listing and comparing


def test_comparing_a_job_that_does_not_exist_is_a_404_naming_it(client):
    a = submit(client, "selftest", {"n": 10})["id"]
    wait_job(client, a)
    r = client.get(f"{API}/results/compare", params=[("job_id", 99999)])
    assert r.status_code == 404 and r.json()["detail"] == "job 99999 not found"
    r = client.get(
        f"{API}/results/compare", params=[("job_id", a), ("job_id", 99998), ("job_id", 99999)]
    )
    assert r.status_code == 404 and r.json()["detail"] == "jobs 99998, 99999 not found"


def test_comparing_a_failed_job_gives_its_kind(client):
    ok = submit(client, "selftest", {"n": 10})["id"]
    bad = submit(client, "selftest", {"n": 10, "fail": True})["id"]
    assert wait_job(client, bad)["state"] == "failed"
    wait_job(client, ok)
    r = client.get(f"{API}/results/compare", params=[("job_id", ok), ("job_id", bad)])
    assert r.status_code == 200, r.text
    rows = {row["job_id"]: row for row in r.json()["rows"]}
    assert rows[bad] == {"job_id": bad, "kind": "selftest"}
    assert rows[ok]["kind"] == "selftest"


def test_listing_jobs_or_results_of_an_unknown_kind_is_a_422_naming_the_kinds(client):
    for path in ("/jobs", "/results"):
        r = client.get(f"{API}{path}", params={"kind": "bogus"})
        assert r.status_code == 422, r.text
        (err,) = r.json()["detail"]
        assert err["loc"] == ["query", "kind"] and err["input"] == "bogus"
        assert err["msg"].startswith("Input should be 'calibration', 'campaign'")
        assert err["msg"].endswith("'study' or 'tolerance'")
    assert client.get(f"{API}/jobs", params={"kind": "rig"}).status_code == 200


# ----------------------------------------------------------------------------------------
# Numbers that are not finite


@pytest.mark.parametrize("x", [math.nan, math.inf, -math.inf])
def test_non_finite_job_parameters_are_not_finite_errors_not_range_errors(x):
    """A JSON body cannot carry NaN (server.limits); a Python caller of the parameter
    models is told the number is not finite, not that it is out of range."""
    from ripplelab.server.jobs.kinds.campaign import CampaignParams
    from ripplelab.server.jobs.kinds.rig import RigParams
    from ripplelab.server.jobs.kinds.sensitivity import SensitivityParams
    from ripplelab.server.jobs.kinds.tolerance import ToleranceParams
    from ripplelab.server.schemas import MotorFromHarmonics, WaveformRequest

    cases = [
        (RigParams, {**RIG, "tau_ref": x}),
        (RigParams, {**RIG, "f_hz": x}),
        (SensitivityParams, {"tau_ref": [1.0, x]}),
        (CampaignParams, {"torques": [1.0, x]}),
        (ToleranceParams, {"speeds_hz": [0.5, x]}),
        (
            MotorFromHarmonics,
            {"pole_pairs": 8, "back_emf": {"trapezoidal": {"k_peak": x}}},
        ),
        (WaveformRequest, {"motor": {"preset": "cdu"}, "method": "tdm", "tau_ref": x}),
    ]
    for model, doc in cases:
        with pytest.raises(ValidationError) as e:
            model.model_validate(doc)
        (err,) = e.value.errors()
        assert (err["type"], err["msg"]) == ("finite_number", "Input should be a finite number")


def test_an_idempotency_key_in_header_and_body_that_differ_is_refused(client):
    """Two different keys for one submission: which one would a retry match? Refused, and
    nothing is queued; the same key in both is one key."""
    before = client.get("/api/v1/jobs").json()["count"]
    body = {"kind": "selftest", "params": {"n": 1}, "idempotency_key": "k2"}
    r = client.post("/api/v1/jobs", json=body, headers={"Idempotency-Key": "k3"})
    assert r.status_code == 422 and "differ" in r.text
    assert client.get("/api/v1/jobs").json()["count"] == before
    r = client.post("/api/v1/jobs", json=body, headers={"Idempotency-Key": "k2"})
    assert r.status_code == 201, r.text
