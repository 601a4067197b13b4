"""The export endpoint takes the CLI's alignment and AX8000 options and gives the same
files as ``ripplelab export``; bad options are 4xx with the reason."""

from __future__ import annotations

import numpy as np
import pytest
from srvkit import API, wait_job

from ripplelab.cli import main
from ripplelab.sim.methods import reference_current
from ripplelab.sim.motor import cdu_motor
from ripplelab.sim.ptd import CurrentScaling, measured_torque
from ripplelab.sim.ptd.logs import write_emf, write_log

N_ENC = 512
TABLE71 = CurrentScaling(alpha=[0.8, 1.118, 1.118], beta=[1.0, -0.5, -0.5])


@pytest.fixture(scope="module")
def log_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("ptd")
    motor = cdu_motor(n_enc=N_ENC)
    I = np.stack([reference_current(motor.with_cogging(None), "tdm", t) for t in (1, 3, 5)])
    T = measured_torque(motor, TABLE71, I, sensor="full", n_rev=1)
    write_log(d / "log.csv", [(f"r{k}", np.arange(N_ENC), I[k], T[k]) for k in range(3)])
    write_emf(d / "emf.csv", motor.K)
    return (d / "log.csv").read_bytes(), (d / "emf.csv").read_bytes()


def _calibrate(client, log_files) -> int:
    log, emf = log_files
    files = {"log": ("log.csv", log, "text/csv"), "emf": ("emf.csv", emf, "text/csv")}
    r = client.post(f"{API}/calibrations", files=files)
    assert r.status_code == 202, r.text
    assert wait_job(client, r.json()["id"], timeout=60)["state"] == "succeeded"
    return client.get(f"{API}/calibrations").json()["data"][0]["id"]


def test_api_and_cli_give_the_same_aligned_exports(client, log_files, tmp_path, capsys):
    cid = _calibrate(client, log_files)
    (tmp_path / "cal.json").write_bytes(
        client.get(f"{API}/calibrations/{cid}/export/calibration").content
    )
    cases = [
        ("odrive", {"encoder_offset": 12.5, "reverse": True}, []),
        ("moteus", {"encoder_offset": -40}, []),
        ("currents-csv", {"encoder_offset": 90, "reverse": True}, []),
        (
            "ax8000",
            {"terms": 4, "convention": "neg-cos"},
            ["--terms", "4", "--convention", "neg-cos"],
        ),
        ("ax8000-startup", {"channel": "B", "encoder_offset": 3}, ["--channel", "B"]),
    ]
    for fmt, params, extra in cases:
        r = client.get(f"{API}/calibrations/{cid}/export/{fmt}", params=params)
        assert r.status_code == 200, (fmt, r.text)
        argv = ["export", "--calibration", str(tmp_path / "cal.json"), "--format", fmt]
        argv += ["--out", str(tmp_path / fmt)]
        if "encoder_offset" in params:
            argv += ["--encoder-offset", str(params["encoder_offset"])]
        if params.get("reverse"):
            argv.append("--reverse")
        assert main(argv + extra) == 0
        capsys.readouterr()
        assert r.content == (tmp_path / fmt).read_bytes(), fmt
    notes = client.get(f"{API}/calibrations/{cid}/export/odrive").headers["x-ripplelab-notes"]
    assert "cannot load" in notes
    r = client.get(f"{API}/calibrations/{cid}/export/currents-csv", params={"reverse": True})
    assert "theta give -1, -3, -5 Nm along the device's direction" in r.headers["x-ripplelab-notes"]


def test_bad_export_options_are_4xx(client, log_files):
    cid = _calibrate(client, log_files)
    url = f"{API}/calibrations/{cid}/export"
    r = client.get(f"{url}/currents-csv", params={"encoder_offset": 0.3})
    assert r.status_code == 409 and "whole number" in r.json()["detail"]
    assert client.get(f"{url}/ax8000", params={"terms": 11}).status_code == 422
    assert client.get(f"{url}/ax8000", params={"convention": "tan"}).status_code == 422
    assert client.get(f"{url}/odrive", params={"encoder_offset": "nan"}).status_code == 422
    assert client.get(f"{url}/moteus", params={"encoder_offset": 2e6}).status_code == 422
    r = client.get(f"{url}/ax8000-check", params={"reverse": True})
    assert r.status_code == 409 and "not aligned" in r.json()["detail"]
