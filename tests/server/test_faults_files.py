"""A damaged file is never served: every endpoint that reads artifact files answers a
truncated, a deleted and a bit-flipped file with a 409 naming the artifact (id and file
name, no server path) and what is wrong, never the damaged bytes.

One store is built for the module (a stored motor, a rig run, a small campaign and its
calibration, an uploaded log's calibration); each test damages one file and restores it.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient
from sqlmodel import select
from srvkit import API, make_settings, submit, wait_job

from ripplelab.server import artifacts
from ripplelab.server.db import read_session
from ripplelab.server.main import create_app
from ripplelab.server.models import Artifact
from ripplelab.server.rig3d.catalog import DbRunCatalog
from ripplelab.sim.methods import reference_current
from ripplelab.sim.motor import cdu_motor
from ripplelab.sim.ptd import CurrentScaling, measured_torque
from ripplelab.sim.ptd.logs import write_emf, write_log

N_ENC = 512
DAMAGES = ("truncated", "deleted", "bit-flipped")
SMALL_MOTOR = {"preset": "cdu", "encoder_states": N_ENC}


def _upload_files(d: Path) -> tuple[bytes, bytes]:
    """A full-sensor log of TDM tables at 1-5 Nm on a plant with Table 7.1's errors."""
    motor = cdu_motor(n_enc=N_ENC)
    truth = CurrentScaling(alpha=[0.8, 1.118, 1.118], beta=[1.0, -0.5, -0.5])
    I = np.stack([reference_current(motor.with_cogging(None), "tdm", t) for t in (1, 3, 5)])
    T = measured_torque(motor, truth, I, sensor="full", n_rev=1, revolutions=True)
    runs = []
    for k, (Ik, Tk) in enumerate(zip(I, T, strict=True)):
        n_rev = Tk.shape[0]
        enc = np.tile(np.arange(N_ENC), n_rev)
        runs.append((f"{2 * k + 1}Nm", enc, np.tile(Ik, (n_rev, 1)), Tk.reshape(-1)))
    write_log(d / "log.csv", runs)
    write_emf(d / "emf.csv", motor.K)
    return (d / "log.csv").read_bytes(), (d / "emf.csv").read_bytes()


class Store:
    """The module's server and what it stored."""

    def __init__(self, client: TestClient, root: Path) -> None:
        self.client, self.root = client, root
        self.ids: dict[str, int] = {}

    def artifact(self, *, name: str, **owner: int) -> Artifact:
        """The artifact row of file ``name`` of a job, motor or calibration."""
        ((key, value),) = owner.items()
        with read_session(self.client.app.state.engine) as s:
            q = select(Artifact).where(Artifact.name == name, getattr(Artifact, key) == value)
            return s.exec(q).one()


@pytest.fixture(scope="module")
def store(tmp_path_factory) -> Iterator[Store]:
    tmp = tmp_path_factory.mktemp("faults")
    # fixed seeds: the server draws a job's seed at random, and about one seed in eight
    # leaves this reduced campaign (512 states, 2 x 2 set-points, one revolution) without
    # the coherence its epsilon estimate needs, which it refuses with a ValueError
    settings = make_settings(tmp / "data")
    with TestClient(create_app(settings)) as c:
        st = Store(c, settings.artifacts_dir)
        r = c.post(f"{API}/motors", json=SMALL_MOTOR)
        assert r.status_code == 201, r.text
        st.ids["motor"] = r.json()["id"]
        rig = submit(c, "rig", {"method": "tdm", "tau_ref": 3.0, "f_hz": 0.7}, seed=7)
        campaign = submit(
            c,
            "campaign",
            {
                "motor": SMALL_MOTOR,
                "speeds_hz": [0.5, 1.0],
                "torques": [1.0, 3.0],
                "configurations": ["TDM"],
                "revs": 1,
                "induced": False,
            },
            seed=7,
        )
        log, emf = _upload_files(tmp)
        files = {"log": ("log.csv", log, "text/csv"), "emf": ("emf.csv", emf, "text/csv")}
        upload = c.post(f"{API}/calibrations", files=files)
        assert upload.status_code == 202, upload.text
        for what, job in (("rig", rig), ("campaign", campaign), ("upload", upload.json())):
            done = wait_job(c, job["id"], timeout=300)
            assert done["state"] == "succeeded", done["error"]
            st.ids[what] = job["id"]
        cals = {x["job_id"]: x["id"] for x in c.get(f"{API}/calibrations").json()["data"]}
        st.ids["campaign_cal"], st.ids["upload_cal"] = (
            cals[campaign["id"]],
            cals[upload.json()["id"]],
        )
        yield st


def damage(root: Path, a: Artifact, how: str) -> str:
    """Damage the file of ``a`` as ``how`` says; the message a reader must give."""
    p = root / a.path
    data = p.read_bytes()
    if how == "truncated":
        p.write_bytes(data[: min(1000, len(data) // 2)])
        return f"artifact {a.id} ({a.name}) is damaged: {p.stat().st_size} bytes on disk, " + (
            f"{a.size_bytes} recorded"
        )
    if how == "deleted":
        p.unlink()
        return f"artifact {a.id} ({a.name}) is missing from the store"
    flipped = bytearray(data)
    flipped[len(data) * 3 // 4] ^= 0x10  # in the data, past any header
    p.write_bytes(bytes(flipped))
    return f"artifact {a.id} ({a.name}) is damaged: its sha256 does not match"


@pytest.fixture
def damaged(store: Store, request) -> Iterator:
    """``damaged(artifact, how)`` damages a file and gives the expected message; every
    file is restored after the test."""
    kept: list[tuple[Path, bytes]] = []

    def do(a: Artifact, how: str) -> str:
        p = store.root / a.path
        kept.append((p, p.read_bytes()))
        return damage(store.root, a, how)

    yield do
    for p, data in reversed(kept):  # the first copy kept of a file is the whole one
        p.write_bytes(data)


def assert_names_damage(r, message: str, root: Path) -> None:
    """A 409 whose JSON message is ``message``: no server path, no file bytes."""
    assert r.status_code == 409, r.text
    assert r.headers["content-type"].startswith("application/json")
    assert r.json() == {"detail": message}
    assert str(root) not in r.text and "jobs/" not in r.text and "motors/" not in r.text


# ----------------------------------------------------------------------------------------
# The endpoints, each with the file it reads


def _endpoints(st: Store) -> dict[str, tuple[Artifact, str, str, dict | None]]:
    """name -> (the artifact read, method, URL, JSON body)."""
    i = st.ids
    rig_tau = st.artifact(name="tau_meas.npy", job_id=i["rig"])
    upload_cog = st.artifact(name="tau_cog.npy", job_id=i["upload"])
    upload_file = st.artifact(name="calibration.json", job_id=i["upload"])
    motor_K = st.artifact(name="K.npy", motor_id=i["motor"])
    motor_cog = st.artifact(name="tau_cog.npy", motor_id=i["motor"])
    waveform = {"motor_id": i["motor"], "method": "tdm", "star": True, "tau_ref": 3.0}
    rig_on_motor = {
        "kind": "rig",
        "params": {"motor_id": i["motor"], "method": "tdm", "tau_ref": 3.0, "f_hz": 0.7},
    }
    return {
        "artifact json": (rig_tau, "GET", f"/artifacts/{rig_tau.id}/json", None),
        "job result summary": (
            st.artifact(name="summary.json", job_id=i["rig"]),
            "GET",
            f"/results/{i['rig']}",
            None,
        ),
        "rig figures": (rig_tau, "GET", f"/figures/jobs/{i['rig']}", None),
        "campaign figures": (
            st.artifact(name="ripple_pct.npy", job_id=i["campaign"]),
            "GET",
            f"/figures/jobs/{i['campaign']}",
            None,
        ),
        "calibration figures: cogging estimate": (
            upload_cog,
            "GET",
            f"/figures/calibrations/{i['upload_cal']}",
            None,
        ),
        "calibration figures: its job's arrays": (
            st.artifact(name="cogging_runs.npy", job_id=i["campaign"]),
            "GET",
            f"/figures/calibrations/{i['campaign_cal']}",
            None,
        ),
        "compare jobs": (
            rig_tau,
            "GET",
            f"/figures/compare?jobs={i['rig']},{i['campaign']}",
            None,
        ),
        "compare calibrations": (
            upload_cog,
            "GET",
            f"/figures/compare?calibrations={i['upload_cal']},{i['campaign_cal']}",
            None,
        ),
        "export calibration file": (
            upload_file,
            "GET",
            f"/calibrations/{i['upload_cal']}/export/calibration",
            None,
        ),
        "export currents-csv": (
            upload_file,
            "GET",
            f"/calibrations/{i['upload_cal']}/export/currents-csv",
            None,
        ),
        "motor table": (motor_K, "GET", f"/motors/{i['motor']}/table", None),
        "motor figures": (motor_cog, "GET", f"/figures/motors/{i['motor']}", None),
        "waveform on a stored motor": (motor_K, "POST", "/waveforms", waveform),
        "job on a stored motor": (motor_cog, "POST", "/jobs", rig_on_motor),
    }


ENDPOINTS = (
    "artifact json",
    "job result summary",
    "rig figures",
    "campaign figures",
    "calibration figures: cogging estimate",
    "calibration figures: its job's arrays",
    "compare jobs",
    "compare calibrations",
    "export calibration file",
    "export currents-csv",
    "motor table",
    "motor figures",
    "waveform on a stored motor",
    "job on a stored motor",
)


@pytest.mark.parametrize("how", DAMAGES)
@pytest.mark.parametrize("endpoint", ENDPOINTS)
def test_a_damaged_file_is_a_409_naming_it(store, damaged, endpoint, how):
    """Every reader verifies the file's size and sha256 (it reads it whole) and names
    the artifact and the damage; the same request succeeds once the file is whole."""
    art, method, url, body = _endpoints(store)[endpoint]
    c = store.client
    before = c.request(method, API + url, json=body)
    assert before.status_code in (200, 201), before.text
    message = damaged(art, how)
    jobs_before = c.get(f"{API}/jobs").json()["count"]
    assert_names_damage(c.request(method, API + url, json=body), message, store.root)
    assert c.get(f"{API}/jobs").json()["count"] == jobs_before  # a refused job is not stored


@pytest.mark.parametrize("how", DAMAGES)
def test_a_damaged_download_is_a_409_before_any_byte(store, damaged, how):
    """The download checks the size, and the sha256 of a file up to 64 MiB, before it
    sends anything: the 409 carries the message, not the file."""
    a = store.artifact(name="tau_meas.npy", job_id=store.ids["rig"])
    c = store.client
    whole = c.get(f"{API}/artifacts/{a.id}")
    assert whole.status_code == 200
    assert hashlib.sha256(whole.content).hexdigest() == whole.headers["X-Checksum-SHA256"]
    message = damaged(a, how)
    assert_names_damage(c.get(f"{API}/artifacts/{a.id}"), message, store.root)


def test_a_download_above_the_hash_bound_is_checked_by_size_and_by_the_client(
    store, damaged, monkeypatch
):
    """Above HASH_BOUND_BYTES a bit-flipped file streams (hashing first is left out there)
    under the recorded X-Checksum-SHA256, which no longer matches what arrives; a
    truncated one is still a 409."""
    monkeypatch.setattr(artifacts, "HASH_BOUND_BYTES", 1000)
    a = store.artifact(name="tau_meas.npy", job_id=store.ids["rig"])
    c = store.client
    damaged(a, "bit-flipped")
    r = c.get(f"{API}/artifacts/{a.id}")
    assert r.status_code == 200
    assert r.headers["X-Checksum-SHA256"] == a.sha256
    assert hashlib.sha256(r.content).hexdigest() != a.sha256
    assert len(r.content) == a.size_bytes
    message = damaged(a, "truncated")
    assert_names_damage(c.get(f"{API}/artifacts/{a.id}"), message, store.root)


# ----------------------------------------------------------------------------------------
# The 3D rig's catalog (no HTTP: the viewer shows the message)


@pytest.mark.parametrize("how", DAMAGES)
@pytest.mark.parametrize("what", ["rig run", "campaign run", "campaign run list"])
def test_the_3d_catalog_refuses_a_damaged_replay(store, damaged, what, how):
    """A rig run's arrays and a campaign's summary are read whole (size, sha256); a
    campaign run's memory-mapped arrays are under the hash bound, so hashed too."""
    catalog = DbRunCatalog(store.client.app.state.engine, store.root)
    rig, campaign = store.ids["rig"], store.ids["campaign"]
    key, art = {
        "rig run": (rig, store.artifact(name="i_ref.npy", job_id=rig)),
        "campaign run": (f"{campaign}-1", store.artifact(name="replay_t.npy", job_id=campaign)),
        "campaign run list": (
            f"{campaign}-0",
            store.artifact(name="summary.json", job_id=campaign),
        ),
    }[what]
    assert catalog.load(key).duration > 0
    message = damaged(art, how)
    with pytest.raises(artifacts.DamagedArtifact) as e:
        catalog.load(key)
    assert str(e.value) == message
    assert e.value.status_code == 409
    if what == "campaign run list":  # the list leaves the campaign out, the rig run stays
        keys = [k for k, _ in catalog.runs()]
        assert rig in keys and not any(str(k).startswith(f"{campaign}-") for k in keys)


def test_damaged_artifact_survives_pickling():
    """A worker's exception crosses the process pool whole."""
    import pickle

    e = pickle.loads(
        pickle.dumps(artifacts.DamagedArtifact(3, "K.npy", "is missing from the store"))
    )
    assert (e.status_code, str(e)) == (409, "artifact 3 (K.npy) is missing from the store")
    full = pickle.loads(pickle.dumps(artifacts.DiskFull("x.npy", 10)))
    assert (full.errno, full.writing, full.filename) == (28, 10, "x.npy")
