"""Calibrations: uploaded rig logs -> a PTD calibration job -> alpha, beta, cogging, exports."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest
from numpy.testing import assert_allclose
from srvkit import API, wait_job

from ripplelab.sim.methods import reference_current
from ripplelab.sim.motor import cdu_motor
from ripplelab.sim.ptd import CurrentScaling, measured_torque
from ripplelab.sim.ptd.logs import write_emf, write_log

N_ENC = 512
TRUTH = CurrentScaling(alpha=[0.8, 1.118, 1.118], beta=[1.0, -0.5, -0.5])  # Table 7.1


@pytest.fixture(scope="module")
def log_files(tmp_path_factory):
    """A full-sensor log of TDM tables at 1–5 Nm on a plant with Table 7.1's errors."""
    d = tmp_path_factory.mktemp("ptd")
    motor = cdu_motor(n_enc=N_ENC)
    est = motor.with_cogging(None)
    I = np.stack([reference_current(est, "tdm", t) for t in (1.0, 2.0, 3.0, 4.0, 5.0)])
    T = measured_torque(motor, TRUTH, I, sensor="full", n_rev=2, revolutions=True)
    runs = []
    for k, (Ik, Tk) in enumerate(zip(I, T, strict=True)):
        n_rev = Tk.shape[0]
        enc = np.tile(np.arange(N_ENC), n_rev)
        runs.append((f"{k + 1}Nm", enc, np.tile(Ik, (n_rev, 1)), Tk.reshape(-1)))
    write_log(d / "log.csv", runs)
    write_emf(d / "emf.csv", motor.K)
    return (d / "log.csv").read_bytes(), (d / "emf.csv").read_bytes(), motor


def _post(client, log: bytes, emf: bytes | None, **form):
    files = {"log": ("log.csv", log, "text/csv")}
    if emf is not None:
        files["emf"] = ("emf.csv", emf, "text/csv")
    return client.post(
        f"{API}/calibrations", files=files, data={k: str(v) for k, v in form.items()}
    )


def test_uploaded_logs_calibrate_to_the_induced_errors(client, log_files):
    log, emf, motor = log_files
    r = _post(client, log, emf, name="bench 1")
    assert r.status_code == 202, r.text
    job = wait_job(client, r.json()["id"], timeout=60)
    assert job["state"] == "succeeded", job
    cals = client.get(f"{API}/calibrations").json()
    assert cals["count"] == 1
    cal = cals["data"][0]
    assert cal["name"] == "bench 1" and cal["job_id"] == job["id"]
    assert_allclose(cal["alpha"], TRUTH.alpha, rtol=1e-4)
    assert_allclose(cal["beta"], TRUTH.beta, atol=1e-4)
    cog = client.get(f"{API}/artifacts/{cal['cogging_artifact_id']}").content
    tau_cog = np.load(io.BytesIO(cog))
    assert tau_cog.shape == (N_ENC,)
    rel = np.sqrt(np.mean((tau_cog - motor.tau_cog) ** 2) / np.mean(motor.tau_cog**2))
    assert rel < 1e-3
    metrics = client.get(f"{API}/results/{job['id']}").json()["metrics"]
    assert_allclose(metrics["alpha_a"], 0.8, rtol=1e-4)


def test_calibration_exports_download_in_every_format(client, log_files):
    log, emf, _ = log_files
    job = wait_job(client, _post(client, log, emf).json()["id"], timeout=60)
    assert job["state"] == "succeeded"
    cid = client.get(f"{API}/calibrations").json()["data"][0]["id"]
    doc = client.get(f"{API}/calibrations/{cid}/export/calibration")
    assert doc.status_code == 200 and json.loads(doc.content)["format"] == "ripplelab-calibration"
    for fmt, needle in (
        ("currents-csv", b"tau_ref,encoder,i_a"),
        ("currents-h", b"N_ENC"),
        ("odrive", b"cogging_map"),
        ("moteus", b"cogging_dq_scale"),
        ("ax8000", b"order,amplitude_Nm,phase_deg"),
    ):
        r = client.get(f"{API}/calibrations/{cid}/export/{fmt}")
        assert r.status_code == 200, (fmt, r.text)
        assert needle in r.content
        assert "attachment" in r.headers["content-disposition"]
    assert client.get(f"{API}/calibrations/{cid}/export/pdf").status_code == 422
    assert client.get(f"{API}/calibrations/999/export/odrive").status_code == 404


def test_a_stored_motor_can_supply_the_back_emf(client, log_files):
    log, _, _ = log_files
    mid = client.post(f"{API}/motors", json={"preset": "cdu", "encoder_states": N_ENC}).json()
    r = _post(client, log, None, motor_id=mid["id"])
    assert r.status_code == 202, r.text
    assert wait_job(client, r.json()["id"], timeout=60)["state"] == "succeeded"
    cal = client.get(f"{API}/calibrations").json()["data"][0]
    assert cal["motor_id"] == mid["id"]


@pytest.mark.parametrize(
    "mangle, needle",
    [
        (lambda t: t.replace("torque", "torq", 1), "missing column"),
        (lambda t: t.replace(",", ",nan,", 1), ""),
        (lambda t: "\n".join(t.splitlines()[:200]), "covers"),
        (lambda t: "run,encoder,i_a,i_b,i_c,torque\n", "no data"),
    ],
    ids=["missing-column", "nan", "short-run", "empty"],
)
def test_malformed_logs_are_400_and_leave_nothing(client, settings, log_files, mangle, needle):
    log, emf, _ = log_files
    r = _post(client, mangle(log.decode()).encode(), emf)
    assert r.status_code == 400, r.text
    assert needle in r.json()["detail"]
    assert str(settings.data_dir) not in r.json()["detail"]  # no server paths in messages
    assert client.get(f"{API}/jobs").json()["count"] == 0
    assert client.get(f"{API}/artifacts").json()["count"] == 0
    uploads = settings.artifacts_dir / "uploads"
    assert not uploads.exists() or not any(uploads.rglob("*.csv"))


def test_binary_and_missing_inputs(client, log_files):
    log, emf, _ = log_files
    assert _post(client, bytes(range(256)) * 10, emf).status_code == 400
    assert _post(client, log, None).status_code == 422  # neither emf nor motor_id
    assert _post(client, log, emf, motor_id=1).status_code == 422  # both
    assert _post(client, log, None, motor_id=77).status_code == 404
    assert _post(client, log, emf, sensor="magic").status_code == 422


def test_an_export_the_adc_cannot_hold_is_a_409_not_a_500(client, log_files):
    """900 Nm needs thousands of amps: the table does not fit the 12-bit ADC's counts."""
    log, emf, _ = log_files
    r = client.post(
        f"{API}/calibrations",
        files={"log": ("log.csv", log, "text/csv"), "emf": ("emf.csv", emf, "text/csv")},
        data={"tau_ref": "900"},
    )
    assert r.status_code == 202, r.text
    job = wait_job(client, r.json()["id"], timeout=60)
    assert job["state"] == "succeeded", job
    cal = [c for c in client.get(f"{API}/calibrations").json()["data"] if c["job_id"] == job["id"]]
    for fmt in ("currents-csv", "currents-h"):
        e = client.get(f"{API}/calibrations/{cal[0]['id']}/export/{fmt}")
        assert e.status_code == 409 and "ADC" in e.json()["detail"], e.text
    assert client.get(f"{API}/calibrations/{cal[0]['id']}/export/odrive").status_code == 200


def _nothing_written(client, settings) -> None:
    assert client.get(f"{API}/jobs").json()["count"] == 0
    assert client.get(f"{API}/artifacts").json()["count"] == 0
    uploads = settings.artifacts_dir / "uploads"
    assert not uploads.exists() or not any(p.is_file() for p in uploads.rglob("*"))


def test_a_log_with_more_encoder_states_than_a_calibration_takes_is_refused_whole(
    client, settings, log_files
):
    """A well-formed log of 131072 encoder states (2^17, 3.5 MB: under the upload limit)
    is more than the calibration takes (65536): a 4xx naming the encoder states, and no
    artifact row, file or job is left behind."""
    _, emf, _ = log_files
    n = 1 << 17
    rows = "\n".join(f"r1,{e},0.5,-0.25,-0.25,0.1" for e in range(n))
    log = f"run,encoder,i_a,i_b,i_c,torque\n{rows}\n".encode()
    assert len(log) < settings.max_upload_bytes
    r = _post(client, log, emf)
    assert 400 <= r.status_code < 500, r.text
    # refused while reading the log, before any table is sized: its top state and the limit
    assert "131071" in r.text and "65536" in r.text
    _nothing_written(client, settings)
    # the server stays healthy and takes the next (valid) upload
    assert _post(client, log_files[0], emf).status_code == 202


def test_upload_parameters_the_job_refuses_leave_nothing(client, settings, log_files):
    """A log whose states exceed the requested encoder_states, and set-points beyond
    ±1000 Nm: 4xx before anything is stored."""
    log, emf, _ = log_files
    r = _post(client, log, emf, encoder_states=256)
    assert r.status_code == 400 and "does not fit 256 encoder states" in r.json()["detail"]
    r = _post(client, log, emf, tau_ref=2000)
    assert r.status_code == 422
    _nothing_written(client, settings)


def test_a_log_on_the_back_emf_tables_states_calibrates_without_encoder_states(client, tmp_path):
    """A motor of 4000 encoder states (not a power of two): its log covers 0..3999 and its
    back-EMF table has one row per state, so the upload calibrates on 4000 states without
    ``encoder_states`` and finds the log's current chain (Table 7.1's errors)."""
    motor = cdu_motor(n_enc=4000)
    est = motor.with_cogging(None)
    I = np.stack([reference_current(est, "tdm", t) for t in (1.0, 3.0, 5.0)])
    T = measured_torque(motor, TRUTH, I, sensor="full", n_rev=1, revolutions=True)
    runs = []
    for k, (Ik, Tk) in enumerate(zip(I, T, strict=True)):
        n_rev = Tk.shape[0]
        runs.append(
            (f"{k + 1}", np.tile(np.arange(4000), n_rev), np.tile(Ik, (n_rev, 1)), Tk.reshape(-1))
        )
    write_log(tmp_path / "log.csv", runs)
    write_emf(tmp_path / "emf.csv", motor.K)
    write_emf(tmp_path / "half.csv", motor.K[:2000])
    log, emf, half = ((tmp_path / f).read_bytes() for f in ("log.csv", "emf.csv", "half.csv"))
    r = _post(client, log, emf, name="4000 states")
    assert r.status_code == 202, r.text
    assert r.json()["params"]["encoder_states"] == 4000
    job = wait_job(client, r.json()["id"], timeout=60)
    assert job["state"] == "succeeded", job
    cal = [c for c in client.get(f"{API}/calibrations").json()["data"] if c["job_id"] == job["id"]]
    assert_allclose(cal[0]["alpha"], TRUTH.alpha, rtol=1e-4)
    # a log on neither its own power of two nor the table's states: refused, saying so
    r = _post(client, log, half)
    assert r.status_code == 400 and "encoder_states" in r.text, r.text
