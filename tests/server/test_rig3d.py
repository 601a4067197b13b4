"""The 3D rig: its scene tree, its playback of a logged run, its sensor colours.

These use a real ``viser.ViserServer`` on a free loopback port (no browser): the scene is
built with the same calls a browser client gets, and the playback state is read back.
"""

from __future__ import annotations

import socket
from contextlib import contextmanager
from urllib.parse import parse_qs, urlsplit

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ripplelab.server.rig3d import Replay, RigGeometry, build_rig, force_colour
from ripplelab.server.rig3d.viewer import RigViewer, embed_url, parse_selection

N_ENC = 64
F_HZ = 0.5


def synthetic_run(
    *, revs: int = 2, n_enc: int = N_ENC, f_hz: float = F_HZ, tau_amp: float = 0.4
) -> dict[str, np.ndarray]:
    """A run at constant speed: edges every 1/(f n_enc) s, a 6th-order torque ripple."""
    k = np.arange(revs * n_enc)
    t = (k / (f_hz * n_enc)).reshape(revs, n_enc)
    theta = 2 * np.pi * (k % n_enc) / n_enc
    tau = (3.0 + tau_amp * np.sin(6 * theta)).reshape(revs, n_enc)
    i = np.stack([10 * np.sin(8 * theta - p) for p in (0, 2 * np.pi / 3, 4 * np.pi / 3)], 1)
    return {
        "t": t + 0.123,  # logs start when the rig has settled, not at zero
        "omega": np.full((revs, n_enc), 2 * np.pi * f_hz),
        "tau_meas": tau,
        "i_ref": i.reshape(revs, n_enc, 3),
        "i_true": 1.01 * i.reshape(revs, n_enc, 3),
    }


class Catalog:
    def __init__(self, runs: dict[int, dict[str, np.ndarray]]) -> None:
        self._runs = runs

    def runs(self):
        return [(j, f"run {j}") for j in sorted(self._runs, key=str, reverse=True)]

    def load(self, job_id):
        if job_id not in self._runs:
            raise KeyError(f"job {job_id} is not a rig run")
        return Replay(self._runs[job_id], label=f"run {job_id}")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def viewer(runs):
    v = RigViewer(Catalog(runs), host="127.0.0.1", port=free_port(), ticker=False)
    try:
        yield v
    finally:
        v.stop()


class FakeClient:
    """The parts of a viser ClientHandle a session uses, on the server's own scene."""

    def __init__(self, server, client_id: int = 1) -> None:
        self.client_id = client_id
        self.scene = server.scene
        self.gui = server.gui
        self.camera = type("Camera", (), {"position": None, "look_at": None})()
        self.atomic = server.atomic


def test_scene_tree_names_and_counts():
    """One rig is the thesis's setup: base, housing with 2 bearings, stator, 4 sensors,
    a shaft carrying the rotor, its 16 magnets, the brake disk and the encoder disk."""
    import viser

    srv = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        nodes = build_rig(srv.scene, RigGeometry(), root="/rig")
    finally:
        srv.stop()
    names = set(nodes.names)
    for required in (
        "/rig/base",
        "/rig/housing",
        "/rig/housing/stator",
        "/rig/shaft",
        "/rig/shaft/rotor",
        "/rig/shaft/magnets",
        "/rig/shaft/brake_disk",
        "/rig/encoder",
        "/rig/brake_magnets",
        "/rig/torque_arrow",
    ):
        assert required in names, required
    assert sorted(n for n in names if "/sensor_" in n) == [
        f"/rig/housing/sensor_{i}" for i in range(1, 5)
    ]
    assert sorted(n for n in names if "/bearing_" in n) == [
        "/rig/housing/bearing_1",
        "/rig/housing/bearing_2",
    ]
    assert len(nodes.sensors) == 4
    assert nodes.current_bars.batched_positions.shape == (3, 3)
    assert nodes.reference_bars.batched_positions.shape == (3, 3)
    assert len(names) == len(nodes.names), "every node name is unique"


def test_sensor_forces_sum_to_the_reaction_torque():
    """Four sensors on the 120 mm arm carry the torque: sum(y_i F_i) = tau (eq. 7.21)."""
    g = RigGeometry()
    y = g.sensor_positions()[:, 1]
    for tau in (-0.7, 0.0, 0.25, 1.3):
        F = g.sensor_forces(tau)
        assert_allclose(np.sum(y * F), tau, atol=1e-12)
        assert_allclose(np.abs(F), abs(tau) / (4 * g.arm / 2))
    assert_allclose(np.abs(y), g.arm / 2)


def test_force_colour_is_diverging_and_saturates():
    grey = force_colour(0.0, 1.0)
    assert grey == (150, 150, 150)
    red, blue = force_colour(1.0, 1.0), force_colour(-1.0, 1.0)
    assert red[0] > red[2] and blue[2] > blue[0]
    assert force_colour(5.0, 1.0) == red, "forces beyond full scale are clipped"
    half = force_colour(0.5, 1.0)
    assert grey[0] < half[0] < red[0]
    with pytest.raises(ValueError):
        force_colour(1.0, 0.0)


def test_replay_follows_the_logged_position_and_speed():
    """At constant speed the rotor is at 2 pi f t between edges; it loops over the run."""
    rp = Replay(synthetic_run())
    assert_allclose(rp.duration, 2 / F_HZ)
    for t in (0.0, 0.013, 0.5, 1.7, 1.999):
        fr = rp.frame(t)
        assert_allclose(fr.theta, (2 * np.pi * F_HZ * t) % (2 * np.pi), atol=1e-9)
        assert fr.enc == int(np.floor(F_HZ * t * N_ENC)) % N_ENC
        assert_allclose(fr.omega, 2 * np.pi * F_HZ)
    assert_allclose(rp.frame(0.3).theta, rp.frame(0.3 + rp.duration).theta, atol=1e-9)
    # The sensor is dynamic: the replay shows the torque with its mean removed.
    mid_edges = (np.arange(2 * N_ENC) + 0.5) / (F_HZ * N_ENC)
    assert abs(np.mean([rp.frame(t).tau_meas for t in mid_edges])) < 1e-9


def test_replay_refuses_what_is_not_a_rig_log():
    run = synthetic_run()
    del run["i_ref"]
    with pytest.raises(ValueError, match="i_ref"):
        Replay(run)


def test_rotor_pose_after_playback_steps():
    """N steps of dt at real time turn the rotor by 2 pi f N dt about the shaft (x)."""
    with viewer({1: synthetic_run()}) as v:
        v._setup(FakeClient(v.server), 1, None)
        s = v.sessions()[1]
        s.playing = True
        n, dt = 7, 0.05
        for _ in range(n):
            v.step(s, dt)
        angle = 2 * np.pi * F_HZ * n * dt
        w, x, y, z = s.rigs[0].nodes.shaft.wxyz
        assert_allclose([w, x, y, z], [np.cos(angle / 2), np.sin(angle / 2), 0, 0], atol=1e-9)
        # Slower playback turns it proportionally less.
        s.speed = 0.01
        v.step(s, 1.0)
        assert_allclose(s.t, n * dt + 0.01)


def test_sensor_colours_at_a_known_torque():
    """The sensors on either row take the colour of +-F for the frame's torque."""
    run = synthetic_run()
    with viewer({1: run}) as v:
        v._setup(FakeClient(v.server), 1, None)
        s = v.sessions()[1]
        rp = s.rigs[0].replay
        t = 0.1
        s.t = t
        v.step(s, 0.0)
        fr = rp.frame(t)
        g = v.geometry
        full = np.max(np.abs(g.sensor_forces(rp.tau_peak)))
        want = [force_colour(f, full) for f in g.sensor_forces(fr.tau_meas)]
        got = [tuple(int(c) for c in h.color) for h in s.rigs[0].nodes.sensors]
        assert got == want
        assert got[0] != got[2], "the two rows are loaded in opposite senses"


def test_current_bars_follow_the_phase_currents():
    """Bar heights are the true and reference currents of the frame (signed, m per A)."""
    from ripplelab.server.rig3d.viewer import BAR_M_PER_A

    with viewer({1: synthetic_run()}) as v:
        v._setup(FakeClient(v.server), 1, None)
        s = v.sessions()[1]
        s.t = 0.37
        v.step(s, 0.0)
        fr = s.rigs[0].replay.frame(0.37)
        nodes = s.rigs[0].nodes
        assert_allclose(nodes.current_bars.batched_scales[:, 2], fr.i_true * BAR_M_PER_A, rtol=1e-6)
        assert_allclose(
            nodes.reference_bars.batched_scales[:, 2], fr.i_ref * BAR_M_PER_A, rtol=1e-6
        )


def test_second_run_side_by_side_in_step():
    """A comparison run replays on the second rig at the same playback time."""
    a, b = synthetic_run(f_hz=0.5), synthetic_run(f_hz=0.25)
    with viewer({1: a, 2: b}) as v:
        v._setup(FakeClient(v.server), 1, 2)
        s = v.sessions()[1]
        assert s.rigs[1].replay is not None and s.rigs[1].nodes.root.visible
        s.playing = True
        v.step(s, 0.4)
        qa, qb = s.rigs[0].nodes.shaft.wxyz, s.rigs[1].nodes.shaft.wxyz
        assert_allclose(2 * np.arctan2(qa[1], qa[0]), 2 * np.pi * 0.5 * 0.4, atol=1e-9)
        assert_allclose(2 * np.arctan2(qb[1], qb[0]), 2 * np.pi * 0.25 * 0.4, atol=1e-9)


def test_selection_travels_in_the_websocket_url():
    url = embed_url("127.0.0.1", 8123, 12, 13)
    assert url.startswith("http://127.0.0.1:8123/?websocket=")
    from urllib.parse import parse_qs, urlsplit

    ws = parse_qs(urlsplit(url).query)["websocket"][0]
    assert ws.startswith("ws://127.0.0.1:8123/")
    assert parse_selection(urlsplit(ws).path + "?" + urlsplit(ws).query) == (12, 13)
    assert parse_selection("/") == (None, None)
    assert parse_selection("/?run=x") == (None, None)


def test_viewer_reports_the_port_it_got():
    """viser moves on when its port is taken; the viewer reports the real one."""
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        v = RigViewer(Catalog({}), host="127.0.0.1", port=port)
        try:
            assert v.port != port and v.port > 0
        finally:
            v.stop()


def test_a_campaigns_runs_replay_by_their_keys():
    """A campaign's run is chosen as "J-K" (run K of campaign job J) in the URL, in the
    run list and side by side with another."""
    a, b = synthetic_run(revs=1, f_hz=1.0), synthetic_run(revs=1, f_hz=0.5)
    with viewer({"7-0": a, "7-1": b, 3: synthetic_run()}) as v:
        path = urlsplit(embed_url("127.0.0.1", v.port, "7-0", "7-1"))
        ws = parse_qs(path.query)["websocket"][0]
        run, compare = parse_selection(urlsplit(ws).path + "?" + urlsplit(ws).query)
        assert (run, compare) == ("7-0", "7-1")
        v._setup(FakeClient(v.server), run, compare)
        s = v.sessions()[1]
        assert s.gui["run"].value == "#7-0 run 7-0" and s.gui["compare"].value == "#7-1 run 7-1"
        s.playing = True
        v.step(s, 0.25)
        qa, qb = s.rigs[0].nodes.shaft.wxyz, s.rigs[1].nodes.shaft.wxyz
        assert_allclose(2 * np.arctan2(qa[1], qa[0]), 2 * np.pi * 1.0 * 0.25, atol=1e-9)
        assert_allclose(2 * np.arctan2(qb[1], qb[0]), 2 * np.pi * 0.5 * 0.25, atol=1e-9)
