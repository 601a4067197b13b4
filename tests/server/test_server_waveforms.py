"""Waveforms: the synchronous current table and its metrics."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from srvkit import API

from ripplelab.sim.evaluate import torque, waveform
from ripplelab.sim.motor import cdu_motor


@pytest.fixture
def cdu_id(client) -> int:
    return client.post(f"{API}/motors", json={"preset": "cdu"}).json()["id"]


def test_tdm_star_torque_equals_the_reference_at_every_encoder_state(client, cdu_id):
    r = client.post(
        f"{API}/waveforms",
        json={"motor_id": cdu_id, "method": "tdm", "star": True, "tau_ref": 5.0},
    )
    assert r.status_code == 200, r.text
    w = r.json()
    I = np.array(w["I_ref"])
    assert I.shape == (4096, 3)
    assert_allclose(I.sum(axis=1), 0.0, atol=1e-9)  # star constraint, eq. 2.28
    m = cdu_motor()
    assert_allclose(torque(m, I), 5.0, atol=1e-9)  # eq. 2.3 with cogging cancelled
    assert_allclose(w["tau"], 5.0, atol=1e-9)
    assert w["metrics"]["pulsating_pct"] < 1e-9
    assert w["star"] is True


def test_metrics_match_sim_for_every_method(client, cdu_id):
    m = cdu_motor()
    for method in ("sin", "mcm", "fdm", "tdm", "plm"):
        r = client.post(
            f"{API}/waveforms",
            json={"motor_id": cdu_id, "method": method, "tau_ref": 3.0, "tables": False},
        )
        assert r.status_code == 200, r.text
        body = r.json()
        assert body["I_ref"] is None and body["tau"] is None
        ref = waveform(m, method, 3.0).metrics()
        for k in ("pulsating_pct", "rms_current", "increase_over_mcm_pct", "tau_mean"):
            assert_allclose(body["metrics"][k], ref[k], rtol=1e-12, atol=1e-12)


def test_inline_motor_and_uncompensated_cogging(client):
    motor = {
        "name": "inline",
        "pole_pairs": 4,
        "encoder_states": 512,
        "back_emf": {"sinusoidal": {"k_peak": 0.1}},
        "cogging": {"harmonics": [{"order": 6, "amplitude": 0.1}]},
    }
    body = {"motor": motor, "method": "tdm", "tau_ref": 1.0, "cogging": False}
    r = client.post(f"{API}/waveforms", json=body)
    assert r.status_code == 200, r.text
    w = r.json()
    assert (w["encoder_states"], w["motor_id"]) == (512, None)
    # uncancelled 0.1 Nm sinusoidal cogging: RMS 0.1/sqrt(2) of the 1 Nm reference
    assert_allclose(w["metrics"]["pulsating_pct"], 100 * 0.1 / np.sqrt(2), rtol=1e-9)


def test_estimate_mismatch_leaves_ripple(client, cdu_id):
    est = client.post(f"{API}/motors", json={"preset": "cdu"}).json()["id"]
    other = {
        "name": "imbalanced",
        "pole_pairs": 8,
        "encoder_states": 4096,
        "back_emf": {
            "harmonics": [{"order": 1, "amplitude": 0.13}],
            "scale": [1.0, 0.97, 1.0],
        },
    }
    true_id = client.post(f"{API}/motors", json=other).json()["id"]
    r = client.post(
        f"{API}/waveforms",
        json={"motor_id": true_id, "estimate_id": est, "method": "tdm", "tau_ref": 5.0},
    )
    assert r.status_code == 200
    assert r.json()["metrics"]["pulsating_pct"] > 1.0


@pytest.mark.parametrize(
    "patch, field",
    [
        ({"method": "xyz"}, "method"),
        ({"tau_ref": "five"}, "tau_ref"),
        ({"tau_ref": 1e9}, "tau_ref"),
        ({"star": "maybe"}, "star"),
        ({"L": 0}, "L"),
        ({"full_scale": "max"}, "full_scale"),
        ({"motor_id": None}, "body"),
        ({"unknown": 1}, "unknown"),
    ],
)
def test_bad_requests_are_422_with_field_errors(client, cdu_id, patch, field):
    body = {"motor_id": cdu_id, "method": "fdm", "tau_ref": 5.0} | patch
    r = client.post(f"{API}/waveforms", json=body)
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert any(field in map(str, e["loc"]) for e in detail), detail


def test_sim_rejections_are_422(client, cdu_id):
    # full scale "reference" needs a positive torque; FDM limits above the encoder's
    for body in (
        {"motor_id": cdu_id, "method": "tdm", "tau_ref": -1.0},
        {"motor_id": cdu_id, "method": "fdm", "tau_ref": 5.0, "L": 200, "N": 200},
        {"motor_id": cdu_id, "method": "tdm", "tau_ref": 5.0, "L": 3},
    ):
        r = client.post(f"{API}/waveforms", json=body)
        assert r.status_code == 422, r.text
        assert r.json()["detail"][0]["msg"]


def test_unknown_motor_is_404(client):
    r = client.post(f"{API}/waveforms", json={"motor_id": 42, "method": "tdm", "tau_ref": 1})
    assert r.status_code == 404
