"""Uploads at their edges: empty and repeated file parts, files sent as text, byte-order
marks, other separators, values beyond any motor, blank run labels, pole pairs that do
not divide the encoder, and calibration jobs on artifacts that are not their files."""

from __future__ import annotations

import numpy as np
import pytest
from srvkit import API, wait_job

from ripplelab.sim.methods import reference_current
from ripplelab.sim.motor import cdu_motor
from ripplelab.sim.ptd import CurrentScaling, measured_torque
from ripplelab.sim.ptd.logs import write_emf, write_log
from ripplelab.sim.spec import write_cogging_csv, write_emf_csv

N_ENC = 512
BOM = "\ufeff".encode()


@pytest.fixture(scope="module")
def log_files(tmp_path_factory):
    """A full-sensor log of TDM tables at 1-3 Nm (as ``test_server_calibrations``)."""
    d = tmp_path_factory.mktemp("ptd")
    motor = cdu_motor(n_enc=N_ENC)
    est = motor.with_cogging(None)
    truth = CurrentScaling(alpha=[0.8, 1.118, 1.118], beta=[1.0, -0.5, -0.5])
    I = np.stack([reference_current(est, "tdm", t) for t in (1.0, 2.0, 3.0)])
    T = measured_torque(motor, truth, I, sensor="full", n_rev=2, revolutions=True)
    runs = []
    for k, (Ik, Tk) in enumerate(zip(I, T, strict=True)):
        n_rev = Tk.shape[0]
        runs.append(
            (f"{k + 1}Nm", np.tile(np.arange(N_ENC), n_rev), np.tile(Ik, (n_rev, 1)), Tk.ravel())
        )
    write_log(d / "log.csv", runs)
    write_emf(d / "emf.csv", motor.K)
    return (d / "log.csv").read_bytes(), (d / "emf.csv").read_bytes()


def _emf() -> bytes:
    return write_emf_csv(cdu_motor(n_enc=N_ENC).K).encode()


def _cog() -> bytes:
    return write_cogging_csv(cdu_motor(n_enc=N_ENC).tau_cog).encode()


def _state(client, settings):
    counts = [client.get(f"{API}/{what}").json()["count"] for what in ("motors", "jobs")]
    files = sorted(p for p in settings.artifacts_dir.rglob("*") if p.is_file())
    return counts, client.get(f"{API}/artifacts").json()["count"], files


def _upload(client, files, **form):
    data = {"pole_pairs": "8", **{k: str(v) for k, v in form.items()}}
    return client.post(f"{API}/motors/upload", files=files, data=data)


def _calibrate(client, log: bytes, emf: bytes | None, **form):
    files = [("log", ("log.csv", log, "text/csv"))]
    if emf is not None:
        files.append(("emf", ("emf.csv", emf, "text/csv")))
    return client.post(
        f"{API}/calibrations", files=files, data={k: str(v) for k, v in form.items()}
    )


# 1. an empty cogging file


def test_an_empty_cogging_file_is_400_naming_the_cogging_table_and_stores_nothing(client, settings):
    before = _state(client, settings)
    files = {"emf": ("emf.csv", _emf(), "text/csv"), "cogging": ("cog.csv", b"", "text/csv")}
    r = _upload(client, files)
    assert r.status_code == 400, r.text
    detail = r.json()["detail"]
    assert "cogging table" in detail and "cog.csv" in detail and "empty" in detail, detail
    assert _state(client, settings) == before


def test_a_cogging_file_of_blank_lines_is_400_too(client):
    files = {"emf": ("emf.csv", _emf(), "text/csv"), "cogging": ("cog.csv", b"\n \n", "text/csv")}
    r = _upload(client, files)
    assert r.status_code == 400 and "cogging table" in r.json()["detail"], r.text


def test_a_motor_without_cogging_part_still_uploads_with_no_cogging(client):
    r = _upload(client, {"emf": ("emf.csv", _emf(), "text/csv")})
    assert r.status_code == 201, r.text
    assert r.json()["spec"]["upload"] == {"emf": "emf.csv", "cogging": None}


# 2. a file field given twice


@pytest.mark.parametrize("field", ["emf", "cogging"])
def test_a_motor_file_field_given_twice_is_400_saying_so(client, settings, field):
    before = _state(client, settings)
    files = [("emf", ("emf.csv", _emf(), "text/csv")), ("cogging", ("c.csv", _cog(), "text/csv"))]
    files.append((field, ("again.csv", _emf() if field == "emf" else _cog(), "text/csv")))
    r = _upload(client, files)
    assert r.status_code == 400, r.text
    assert r.json()["detail"] == f"{field} was given 2 times; send it once"
    assert _state(client, settings) == before


def test_a_calibration_log_given_twice_is_400_saying_so(client, settings, log_files):
    log, emf = log_files
    before = _state(client, settings)
    files = [("log", ("a.csv", log, "text/csv")), ("log", ("b.csv", log, "text/csv"))]
    files.append(("emf", ("emf.csv", emf, "text/csv")))
    r = client.post(f"{API}/calibrations", files=files)
    assert r.status_code == 400 and "log was given 2 times" in r.json()["detail"], r.text
    assert _state(client, settings) == before


def test_calibration_set_points_may_still_repeat_as_a_list(client, log_files):
    log, emf = log_files
    files = [("log", ("log.csv", log, "text/csv")), ("emf", ("emf.csv", emf, "text/csv"))]
    r = client.post(f"{API}/calibrations", files=files, data={"tau_ref": ["1", "2"]})
    assert r.status_code == 202, r.text
    assert r.json()["params"]["tau_ref"] == [1.0, 2.0]


# 3. values beyond any motor


def test_a_back_emf_beyond_a_thousand_volt_seconds_is_400_naming_line_and_column(client, settings):
    rows = _emf().decode().splitlines()
    rows[3] = "2,0.1,1e308,0.1"
    before = _state(client, settings)
    r = _upload(client, {"emf": ("big.csv", "\n".join(rows).encode(), "text/csv")})
    assert r.status_code == 400, r.text
    detail = r.json()["detail"]
    assert "back-EMF table 'big.csv'" in detail, detail
    assert "line 4, column k_b" in detail and "1000 V·s/rad" in detail, detail
    assert _state(client, settings) == before


def test_a_cogging_beyond_a_million_newton_metres_is_400(client):
    rows = _cog().decode().splitlines()
    rows[5] = "4,2e6"
    files = {"emf": ("e.csv", _emf(), "text/csv"), "cogging": ("c.csv", "\n".join(rows).encode())}
    r = _upload(client, files)
    assert r.status_code == 400, r.text
    assert "line 6, column tau_cog" in r.json()["detail"], r.text


def test_a_log_current_beyond_a_million_amperes_is_400_naming_line_and_column(
    client, settings, log_files
):
    log, emf = log_files
    rows = log.decode().splitlines()
    rows[9] = rows[9].rsplit(",", 4)[0] + ",1e300,0,0,0.1"
    before = _state(client, settings)
    r = _calibrate(client, "\n".join(rows).encode(), emf)
    assert r.status_code == 400, r.text
    assert "line 10, column i_a" in r.json()["detail"], r.text
    assert _state(client, settings) == before


def test_a_calibration_back_emf_beyond_a_thousand_volt_seconds_is_400(client, log_files):
    log, emf = log_files
    rows = emf.decode().splitlines()
    rows[2] = "1,5e3,0,0"
    r = _calibrate(client, log, "\n".join(rows).encode())
    assert r.status_code == 400 and "line 3, column k_a" in r.json()["detail"], r.text


# 4. a UTF-8 byte-order mark


def test_motor_tables_with_a_byte_order_mark_upload(client):
    files = {"emf": ("emf.csv", BOM + _emf()), "cogging": ("cog.csv", BOM + _cog())}
    r = _upload(client, files)
    assert r.status_code == 201, r.text
    assert r.json()["encoder_states"] == N_ENC


def test_a_log_and_back_emf_with_a_byte_order_mark_calibrate(client, log_files):
    log, emf = log_files
    r = _calibrate(client, BOM + log, BOM + emf)
    assert r.status_code == 202, r.text
    job = wait_job(client, r.json()["id"], timeout=60)
    assert job["state"] == "succeeded", job["error"]


# 5. semicolons and tabs


def test_a_semicolon_separated_back_emf_is_400_saying_what_separates_it(client):
    r = _upload(client, {"emf": ("emf.csv", _emf().replace(b",", b";"))})
    assert r.status_code == 400, r.text
    assert "separated by ';'; ripplelab reads comma-separated values" in r.json()["detail"]


def test_a_tab_separated_log_is_400_saying_what_separates_it(client, log_files):
    log, emf = log_files
    r = _calibrate(client, log.replace(b",", b"\t"), emf)
    assert r.status_code == 400, r.text
    assert "separated by tabs; ripplelab reads comma-separated values" in r.json()["detail"]


def test_a_comma_separated_file_missing_a_column_still_names_the_column(client):
    r = _upload(client, {"emf": ("emf.csv", _emf().replace(b"k_c", b"kc"))})
    assert r.status_code == 400 and "missing column(s) ['k_c']" in r.json()["detail"], r.text


# 6. a blank run label


def test_a_blank_run_label_is_400_naming_its_line(client, log_files):
    log, emf = log_files
    rows = log.decode().splitlines()
    rows[5] = "," + rows[5].split(",", 1)[1]
    r = _calibrate(client, "\n".join(rows).encode(), emf)
    assert r.status_code == 400, r.text
    assert "line 6: the run column is empty" in r.json()["detail"], r.text


# 7. a file sent as a form field


@pytest.mark.parametrize("route", ["motors", "calibrations"])
def test_a_file_sent_without_filename_is_400_asking_for_a_file_without_echoing_it(
    client, log_files, route
):
    log, emf = log_files
    secret = b"encoder,k_a,k_b,k_c\n0,0.123456789,0,0\n"
    if route == "motors":
        r = _upload(client, {"emf": (None, secret)})
        field = "emf"
    else:
        r = client.post(f"{API}/calibrations", files={"log": (None, log), "emf": ("e.csv", emf)})
        field, secret = "log", log[:200]
    assert r.status_code == 400, r.text
    assert f"send {field} as a file (curl -F {field}=@file.csv)" in r.json()["detail"]
    assert secret.decode()[:40] not in r.text and "0.123456789" not in r.text


# 8. pole pairs that do not divide the encoder


def test_calibration_pole_pairs_that_do_not_divide_the_encoder_are_400_storing_nothing(
    client, settings, log_files
):
    log, emf = log_files
    before = _state(client, settings)
    r = _calibrate(client, log, emf, pole_pairs=7)
    assert r.status_code == 400, r.text
    assert r.json()["detail"] == f"{N_ENC} encoder states are not divisible by 7 pole pairs"
    assert _state(client, settings) == before


def test_a_calibration_job_whose_pole_pairs_do_not_divide_its_encoder_is_422(client):
    params = {"log_artifact_id": 1, "emf_artifact_id": 1, "encoder_states": 4096}
    r = client.post(
        f"{API}/jobs", json={"kind": "calibration", "params": params | {"pole_pairs": 7}}
    )
    assert r.status_code == 422, r.text
    assert "4096 encoder states are not divisible by 7 pole pairs" in r.text
    assert client.get(f"{API}/jobs").json()["count"] == 0


# 9. calibration jobs on artifacts that are not their files


def test_calibration_jobs_on_the_wrong_artifacts_fail_naming_them_without_paths(
    client, settings, log_files
):
    motor = client.post(f"{API}/motors", json={"preset": "cdu", "encoder_states": N_ENC}).json()
    k_npy = motor["emf_artifact_id"]
    log, emf = log_files
    upload = _calibrate(client, log, emf)
    assert upload.status_code == 202, upload.text
    log_csv = upload.json()["params"]["log_artifact_id"]
    wait_job(client, upload.json()["id"], timeout=60)
    root = str(settings.artifacts_dir.resolve())

    def failed(log_id, emf_id):
        params = {"log_artifact_id": log_id, "emf_artifact_id": emf_id}
        r = client.post(f"{API}/jobs", json={"kind": "calibration", "params": params})
        assert r.status_code == 201, r.text
        job = wait_job(client, r.json()["id"], timeout=60)
        assert job["state"] == "failed", job
        assert root not in job["error"] and "uploads/" not in job["error"], job["error"]
        assert "UnicodeDecodeError" not in job["error"], job["error"]
        return job["error"]

    error = failed(k_npy, k_npy)
    assert f"log_artifact_id: artifact {k_npy} (K.npy) is not a readable log CSV" in error
    assert "binary" in error
    error = failed(log_csv, log_csv)
    assert f"emf_artifact_id: artifact {log_csv} (log.csv) is not a readable back EMF" in error
    assert "missing column(s) k_a, k_b, k_c" in error, error
    error = failed(log_csv, motor["cogging_artifact_id"])
    assert "(tau_cog.npy) is not a readable back EMF" in error and "(512,)" in error, error


# 10. messages name the API's fields


def test_a_log_shorter_than_its_encoder_names_the_encoder_states_field(client, log_files):
    log, emf = log_files
    r = _calibrate(client, log, emf, encoder_states=1024)
    assert r.status_code == 400, r.text
    detail = r.json()["detail"]
    assert "give encoder_states" in detail and "--encoder-states" not in detail, detail


def test_non_finite_calibration_fields_are_finite_errors_not_range_errors(client):
    """NaN and infinities in the calibration form and the export's offset are named as
    not finite (a range message for NaN would mislead)."""
    log = b"run,encoder,i_a,i_b,i_c,torque\n1,0,0,0,0,0\n"
    emf = b"encoder,k_a,k_b,k_c\n0,1,1,1\n"
    files = {"log": ("log.csv", log), "emf": ("emf.csv", emf)}
    for data, field in (({"epsilon": "nan"}, "epsilon"), ({"tau_ref": "inf"}, "tau_ref")):
        r = client.post("/api/v1/calibrations", files=files, data=data)
        assert r.status_code == 422, r.text
        (err,) = [e for e in r.json()["detail"] if e["loc"][-1] == field]
        assert "finite" in err["msg"], err
    r = client.get("/api/v1/calibrations/1/export/odrive?encoder_offset=nan")
    assert r.status_code == 422 and "finite" in r.json()["detail"][0]["msg"]
