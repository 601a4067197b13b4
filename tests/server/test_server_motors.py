"""Motors: presets, harmonic descriptions, uploaded CSV tables, their tables and spectra."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from srvkit import API

from ripplelab.sim.motor import cdu_motor
from ripplelab.sim.spec import write_cogging_csv, write_emf_csv

HARMONIC_MOTOR = {
    "name": "two-harmonic",
    "pole_pairs": 4,
    "encoder_states": 1024,
    "back_emf": {
        "harmonics": [
            {"order": 1, "amplitude": 0.1},
            {"order": 5, "amplitude": 0.01, "phase_deg": 180},
        ],
        "scale": [1.0, 0.98, 1.0],
    },
    "cogging": {"harmonics": [{"order": 6, "amplitude": 0.2}]},
}


def _files_under(root):
    return sorted(p for p in root.rglob("*") if p.is_file())


def _counts(client):
    return client.get(f"{API}/motors").json()["count"], client.get(f"{API}/artifacts").json()[
        "count"
    ]


def test_preset_motor_has_the_thesis_test_motor_tables(client):
    r = client.post(f"{API}/motors", json={"preset": "cdu"})
    assert r.status_code == 201, r.text
    m = r.json()
    assert (m["pole_pairs"], m["encoder_states"], m["source"]) == (8, 4096, "preset")
    table = client.get(f"{API}/motors/{m['id']}/table").json()
    ref = cdu_motor()
    assert_allclose(np.array(table["K"]), ref.K)
    assert_allclose(np.array(table["tau_cog"]), ref.tau_cog)
    assert len(table["theta"]) == 4096


def test_harmonic_motor_spectrum_shows_its_harmonics(client):
    r = client.post(f"{API}/motors", json=HARMONIC_MOTOR)
    assert r.status_code == 201, r.text
    mid = r.json()["id"]
    sp = client.get(f"{API}/motors/{mid}/spectrum", params={"up_to": 10}).json()
    K = np.array(sp["K"])  # (orders, 3), electrical orders
    assert sp["order"][:7] == list(range(7))
    assert_allclose(K[1], [0.1, 0.098, 0.1], atol=1e-12)  # the scale of phase b
    assert_allclose(K[5, 0], 0.01, atol=1e-12)
    assert_allclose(sp["tau_cog"][6], 0.2, atol=1e-12)
    assert_allclose(K[[0, 2, 3, 4, 6]], 0.0, atol=1e-12)


def test_motor_list_get_and_missing(client):
    a = client.post(f"{API}/motors", json={"preset": "cdu", "encoder_states": 512}).json()
    b = client.post(f"{API}/motors", json=HARMONIC_MOTOR).json()
    listed = client.get(f"{API}/motors", params={"limit": 1}).json()
    assert listed["count"] == 2 and [m["id"] for m in listed["data"]] == [b["id"]]
    assert client.get(f"{API}/motors/{a['id']}").json()["encoder_states"] == 512
    assert client.get(f"{API}/motors/999").status_code == 404
    assert client.get(f"{API}/presets").status_code == 404
    assert "cdu" in client.get(f"{API}/motors/presets").json()["data"]


@pytest.mark.parametrize(
    "body, field",
    [
        ({"preset": "nope"}, "preset"),
        ({**HARMONIC_MOTOR, "pole_pairs": "four"}, "pole_pairs"),
        ({**HARMONIC_MOTOR, "pole_pairs": 0}, "pole_pairs"),
        ({**HARMONIC_MOTOR, "encoder_states": 4}, "encoder_states"),
        ({**HARMONIC_MOTOR, "back_emf": {"table": "/etc/passwd"}}, "back_emf"),
    ],
)
def test_bad_descriptions_are_422_with_the_field(client, body, field):
    r = client.post(f"{API}/motors", json=body)
    assert r.status_code == 422
    locs = [".".join(map(str, e["loc"])) for e in r.json()["detail"]]
    assert any(field in loc for loc in locs), locs


def test_physics_errors_from_sim_are_422_and_write_nothing(client, settings):
    before = _counts(client), _files_under(settings.artifacts_dir)
    bad = {**HARMONIC_MOTOR, "encoder_states": 1022}  # not divisible by 4 pole pairs
    r = client.post(f"{API}/motors", json=bad)
    assert r.status_code == 422
    assert "encoder_states" in r.json()["detail"][0]["msg"]
    too_high = {
        **HARMONIC_MOTOR,
        "back_emf": {"harmonics": [{"order": 400, "amplitude": 0.1}]},
    }
    assert client.post(f"{API}/motors", json=too_high).status_code == 422
    assert (_counts(client), _files_under(settings.artifacts_dir)) == before


def _upload(client, emf: bytes, cog: bytes | None = None, **form):
    files = {"emf": ("emf.csv", emf, "text/csv")}
    if cog is not None:
        files["cogging"] = ("cog.csv", cog, "text/csv")
    data = {"pole_pairs": "8", "name": "up", **{k: str(v) for k, v in form.items()}}
    return client.post(f"{API}/motors/upload", files=files, data=data)


def test_upload_csv_tables_round_trip(client):
    ref = cdu_motor(n_enc=512)
    r = _upload(client, write_emf_csv(ref.K).encode(), write_cogging_csv(ref.tau_cog).encode())
    assert r.status_code == 201, r.text
    m = r.json()
    assert (m["source"], m["encoder_states"], m["pole_pairs"]) == ("upload", 512, 8)
    table = client.get(f"{API}/motors/{m['id']}/table").json()
    assert_allclose(np.array(table["K"]), ref.K, rtol=1e-9, atol=1e-12)
    assert_allclose(np.array(table["tau_cog"]), ref.tau_cog, rtol=1e-9, atol=1e-12)


def test_upload_can_resample_to_an_encoder_resolution(client):
    ref = cdu_motor(n_enc=512)
    r = _upload(client, write_emf_csv(ref.K).encode(), encoder_states=1024)
    assert r.status_code == 201, r.text
    assert r.json()["encoder_states"] == 1024


def _emf_csv(n=512):
    return write_emf_csv(cdu_motor(n_enc=n).K)


@pytest.mark.parametrize(
    "emf, cog, needle",
    [
        (_emf_csv().replace("k_b", "kb").encode(), None, "missing column"),
        (_emf_csv().replace("\n5,", "\n5,nan,").encode(), None, ""),
        ("encoder,k_a,k_b,k_c\n" + "".join(f"{i},nan,0,0\n" for i in range(16)), None, "NaN"),
        ("\n".join(_emf_csv().splitlines()[:-3]).encode(), None, ""),  # 509 states, P = 8
        (_emf_csv().encode(), write_cogging_csv(np.zeros(256)).encode(), "encoder states"),
        (_emf_csv().replace("\n7,", "\n6,").encode(), None, "exactly once"),
        (bytes(range(256)) * 40, None, ""),
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + b"\x00" * 100, None, ""),
        (b"", None, ""),
    ],
    ids=[
        "missing-column",
        "ragged-row",
        "nan",
        "wrong-encoder-count",
        "cogging-count-mismatch",
        "duplicate-state",
        "binary",
        "png",
        "empty",
    ],
)
def test_malformed_uploads_are_400_and_write_nothing(client, settings, emf, cog, needle):
    emf = emf.encode() if isinstance(emf, str) else emf
    before = _counts(client), _files_under(settings.artifacts_dir)
    r = _upload(client, emf, cog)
    assert r.status_code == 400, r.text
    assert needle in r.json()["detail"]
    assert (_counts(client), _files_under(settings.artifacts_dir)) == before


def test_upload_larger_than_the_limit_is_413(tmp_path):
    from fastapi.testclient import TestClient
    from srvkit import make_settings

    from ripplelab.server.main import create_app

    s = make_settings(tmp_path / "d", max_upload_bytes=50_000)
    with TestClient(create_app(s)) as c:
        big = _emf_csv(4096).encode()  # ~200 kB
        assert len(big) > 50_000
        r = _upload(c, big)
        assert r.status_code == 413
        assert r.json()["detail"]
        assert c.get(f"{API}/motors").json()["count"] == 0
        assert c.post(f"{API}/jobs", content=b"{" + b" " * 60_000 + b"}").status_code == 413


def test_upload_form_errors_are_422(client):
    r = client.post(
        f"{API}/motors/upload",
        files={"emf": ("emf.csv", _emf_csv().encode(), "text/csv")},
        data={"pole_pairs": "eight"},
    )
    assert r.status_code == 422
    assert any("pole_pairs" in e["loc"] for e in r.json()["detail"])
    assert client.post(f"{API}/motors/upload", data={"pole_pairs": "8"}).status_code == 422
