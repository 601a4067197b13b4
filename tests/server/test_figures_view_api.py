"""The figures API sends no more points than a chart can show: a rig run's line traces cut to
the chart's width keep the stored logs' smallest and largest value of every pixel column;
``full=true`` (the CSV) is every stored point; an x range (a zoom) is every stored point
in it; ``first`` and ``keys`` send the first chart before the others. Responses are gzipped
for a client that accepts it, the job event stream never is (nor held back)."""

from __future__ import annotations

import gzip
import threading
import time

import httpx
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from srvkit import API, ThreadedUvicorn, submit, wait_job

from ripplelab.figures import values
from ripplelab.server.main import create_app

FIG = f"{API}/figures"
N_ENC = 4096  # the cdu motor's encoder states
WIDTH = 448  # a chart in a column of the dashboard at 1280 px
COLUMNS = WIDTH - 70 - 20  # less the figures' left and right margins


@pytest.fixture
def rig(client) -> tuple[int, dict[str, np.ndarray]]:
    """A real rig run of two revolutions (8192 logged points a trace) and its logs."""
    job = submit(client, "rig", {"method": "sin", "tau_ref": 2.0, "f_hz": 1.0, "revs": 2})
    assert wait_job(client, job["id"], timeout=300)["state"] == "succeeded"
    res = client.get(f"{API}/results/{job['id']}").json()
    logs = {}
    for a in res["artifacts"]:
        name = a["name"].removesuffix(".npy")
        if name in ("tau_meas", "tau_true", "i_ref", "i_fb"):
            data = client.get(f"{API}/artifacts/{a['id']}/json").json()["data"]
            logs[name] = np.asarray(data, dtype=np.float32)
    return job["id"], logs


def _trace(d: dict, key: str, name: str) -> dict:
    fig = next(f for f in d["figures"] if f["key"] == key)
    return next(t for t in fig["figure"]["data"] if t["name"] == name)


def test_a_cut_trace_keeps_every_pixel_columns_lowest_and_highest_logged_point(client, rig):
    job_id, logs = rig
    d = client.get(f"{FIG}/jobs/{job_id}", params={"width": WIDTH}).json()
    currents = next(f for f in d["figures"] if f["key"] == "currents")
    assert currents["decimated"] is True
    assert currents["resolution"]["columns"] == COLUMNS
    assert currents["resolution"]["full_points"] == 2 * N_ENC
    full = logs["i_fb"][..., 0].reshape(-1)
    t = _trace(d, "currents", "i_a feedback")
    x, y = values(t["x"]), values(t["y"])
    assert y.size <= 2 * COLUMNS + 2 < full.size
    k = np.rint(x * N_ENC).astype(int)  # encoder position (revolutions) -> log index
    assert_array_equal(y, full[k])  # each point sent is a logged point, at its own x
    col = np.minimum((np.arange(full.size) * COLUMNS) // (full.size - 1), COLUMNS - 1)
    for c in range(COLUMNS):
        sent = y[col[k] == c]
        assert sent.min() == full[col == c].min() and sent.max() == full[col == c].max(), c
    # a chart of few points is sent whole and says nothing of a cut
    spectrum = next(f for f in d["figures"] if f["key"] == "spectrum_electrical")
    assert "decimated" not in spectrum


def test_the_csv_of_a_chart_is_every_stored_point(client, rig):
    """``full=true`` (what the CSV button asks for): every logged point of every trace."""
    job_id, logs = rig
    d = client.get(f"{FIG}/jobs/{job_id}", params={"full": "true", "keys": "currents,torque"})
    d = d.json()
    assert [f["key"] for f in d["figures"]] == ["torque", "currents"] and d["tables"] == []
    assert not any(f.get("decimated") for f in d["figures"])
    for p, ph in enumerate("abc"):
        for name, what in (("i_ref", "reference"), ("i_fb", "feedback")):
            y = values(_trace(d, "currents", f"i_{ph} {what}")["y"])
            assert_array_equal(y, logs[name][..., p].reshape(-1))
    x = values(_trace(d, "torque", "true motor torque")["x"])
    assert_allclose(x, np.arange(2 * N_ENC) / N_ENC, rtol=1e-7)


def test_a_zoomed_range_is_every_logged_point_in_it(client, rig):
    job_id, logs = rig
    q = {"width": WIDTH, "keys": "torque", "x0": 0.25, "x1": 0.3}
    d = client.get(f"{FIG}/jobs/{job_id}", params=q).json()
    (f,) = d["figures"]
    assert f["x_range"] == [0.25, 0.3] and not f["decimated"]
    t = _trace(d, "torque", "true motor torque")
    x, y = values(t["x"]), values(t["y"])
    k = np.rint(x * N_ENC).astype(int)
    inside = np.flatnonzero(
        (np.arange(2 * N_ENC) / N_ENC >= 0.25) & (np.arange(2 * N_ENC) / N_ENC <= 0.3)
    )
    assert_array_equal(k, np.r_[inside[0] - 1, inside, inside[-1] + 1])  # and one either side
    assert_array_equal(y, logs["tau_true"].reshape(-1)[k])


def test_the_first_chart_comes_before_the_others(client, rig):
    job_id, _ = rig
    d = client.get(f"{FIG}/jobs/{job_id}", params={"width": WIDTH, "first": 1}).json()
    first, *rest = d["figures"]
    assert first["key"] == "torque" and first["figure"]["data"]
    assert rest and all(f["stub"] and "figure" not in f for f in rest)
    assert all(f["title"] and f["thesis"] and f["height"] for f in rest)
    assert d["tables"]  # the tables come with the first chart
    keys = ",".join(f["key"] for f in rest[:2])
    later = client.get(f"{FIG}/jobs/{job_id}", params={"width": WIDTH, "keys": keys}).json()
    assert [f["key"] for f in later["figures"]] == keys.split(",")
    assert all(f["figure"]["data"] for f in later["figures"])


@pytest.mark.parametrize(
    ("query", "status"),
    [
        ({"keys": "torque,nonesuch"}, 404),
        ({"x0": 0.1}, 422),
        ({"x0": 0.3, "x1": 0.1}, 422),
        ({"width": 10}, 422),
        ({"keys": "a b"}, 422),
    ],
)
def test_a_view_the_set_cannot_give_is_refused(client, rig, query, status):
    job_id, _ = rig
    r = client.get(f"{FIG}/jobs/{job_id}", params=query)
    assert r.status_code == status, r.text


def test_the_default_width_is_1200_pixels(client):
    body = {"motor": {"preset": "cdu"}, "method": "sin", "tau_ref": 2.0}
    d = client.post(f"{FIG}/waveform", json=body).json()
    fig = next(f for f in d["figures"] if f["key"] == "waveform")
    assert fig["decimated"] and fig["resolution"]["columns"] == 1200 - 70 - 20


# ----------------------------------------------------------------------------------------
# Compression


def test_json_is_gzipped_for_a_client_that_accepts_it(client, rig):
    job_id, _ = rig
    url = f"{FIG}/jobs/{job_id}?full=true"
    plain = client.get(url, headers={"Accept-Encoding": "identity"})
    zipped = client.get(url, headers={"Accept-Encoding": "gzip"})
    assert "content-encoding" not in plain.headers
    assert zipped.headers["content-encoding"] == "gzip"
    assert "accept-encoding" in zipped.headers["vary"].lower()
    assert zipped.json() == plain.json()
    assert int(zipped.headers["content-length"]) < 0.6 * len(plain.content)
    assert len(gzip.compress(plain.content)) < len(plain.content)


def test_the_event_stream_is_neither_gzipped_nor_held_back(settings):
    """A job's server-sent events reach a client that accepts gzip as they happen, as
    plain text/event-stream: the first event while the job still runs."""
    with ThreadedUvicorn(create_app(settings)) as srv:
        base = srv.url
        job = httpx.post(
            f"{base}{API}/jobs",
            json={"kind": "selftest", "params": {"duration_s": 4.0, "steps": 4}},
        ).json()
        got: list[tuple[float, str]] = []
        headers: dict[str, str] = {}

        def follow() -> None:
            with httpx.stream(
                "GET",
                f"{base}{API}/jobs/{job['id']}/events",
                headers={"Accept-Encoding": "gzip"},
                timeout=60,
            ) as r:
                headers.update(r.headers)
                for chunk in r.iter_raw():
                    got.append((time.monotonic(), chunk.decode()))

        t = threading.Thread(target=follow)
        start = time.monotonic()
        t.start()
        t.join(timeout=60)
        assert "content-encoding" not in headers
        assert headers["content-type"].startswith("text/event-stream")
        assert got and got[0][1].startswith("event: progress")
        assert got[0][0] - start < 3.0  # not held back until the job's end (4 s)
        assert "event: end" in "".join(c for _, c in got)
