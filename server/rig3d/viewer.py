"""The 3D rig viewer: one viser server, a scene and a playback state per browser tab.

:class:`RigViewer` owns the ``ViserServer``. Every client that connects gets its own scene
(built with :func:`build_rig` on ``client.scene``), its own GUI (``client.gui``) and its
own :class:`Session` — run, second run, play/pause, time, speed, deflection scale — so two
people watching different runs do not disturb each other. One ticker thread advances every
playing session and pushes its frame inside ``client.atomic()``.

The page that embeds the viewer chooses the runs through the websocket URL it hands to
viser's client: ``http://HOST:PORT/?websocket=ws://HOST:PORT/?run=12%26compare=13``
(see :func:`embed_url`); a client that names none starts on the newest run.
"""

from __future__ import annotations

import logging
import threading
import time
import urllib.parse
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from .geometry import RigGeometry
from .replay import Frame, Replay, RunKey, parse_key
from .scene import build_rig, force_colour, quat_x

log = logging.getLogger("ripplelab.rig3d")

SPEEDS = {
    "1 (real time)": 1.0,
    "1/2": 0.5,
    "1/5": 0.2,
    "1/10": 0.1,
    "1/20": 0.05,
    "1/50": 0.02,
    "1/100": 0.01,
}
"""Playback speeds offered, real time down to 1/100."""

NONE = "(none)"
SIDE_OFFSET = (0.0, 0.75, 0.0)
"""Where the second rig stands, beside the first (m)."""

BAR_M_PER_A = 0.004
"""Height of a current bar per ampere (m/A)."""

GUI_PERIOD_S = 0.2
"""Time slider and readout follow playback at most this often (s of wall time)."""

ARROW_M_PER_NM = 0.25
"""Length of the torque arrow per newton metre of pulsating torque (m/Nm)."""


class RunCatalog(Protocol):
    """Where the viewer finds runs: stored rig jobs and campaigns' runs in the server."""

    def runs(self) -> list[tuple[RunKey, str]]:
        """(key, label) of the runs that can be replayed, newest first."""

    def load(self, key: RunKey) -> Replay:
        """The replay of one run (raises KeyError for an unknown one)."""


@dataclass
class RigState:
    """What one rig in a client's scene shows."""

    nodes: Any
    replay: Replay | None = None
    colours: list = field(default_factory=lambda: [None] * 4)


@dataclass
class Session:
    """The playback state of one client (browser tab)."""

    client: Any
    rigs: list[RigState]
    gui: dict[str, Any] = field(default_factory=dict)
    playing: bool = False
    t: float = 0.0
    speed: float = 1.0
    scale: float = 2.0e6
    frames_sent: int = 0
    last_gui_t: float = -1e9


def parse_selection(path: str) -> tuple[RunKey | None, RunKey | None]:
    """Run and comparison run named in a websocket request path (``/?run=12&compare=13``;
    a campaign's run as ``run=7-3``)."""
    query = urllib.parse.urlsplit(path or "").query
    qs = urllib.parse.parse_qs(query)

    def one(name: str) -> RunKey | None:
        try:
            return parse_key(qs[name][0])
        except (KeyError, IndexError):
            return None

    return one("run"), one("compare")


def embed_url(
    host: str, port: int, run: RunKey | None = None, compare: RunKey | None = None
) -> str:
    """The URL of the viewer's page that opens ``run`` (and ``compare`` beside it)."""
    q = {k: v for k, v in (("run", run), ("compare", compare)) if v is not None}
    ws = f"ws://{host}:{port}/" + (("?" + urllib.parse.urlencode(q)) if q else "")
    return f"http://{host}:{port}/?" + urllib.parse.urlencode({"websocket": ws})


class RigViewer:
    """The viser server of the 3D rig.

    Parameters
    ----------
    catalog : RunCatalog
        The runs that can be replayed.
    host, port : str, int
        Where viser listens. viser moves to the next free port when ``port`` is taken:
        :attr:`port` is the one it got.
    geometry : RigGeometry, optional
        The rig's dimensions.
    rate_hz : float
        Target frame rate of the ticker.
    ticker : bool
        Start the thread that advances playing sessions (off: call :meth:`step`).
    """

    def __init__(
        self,
        catalog: RunCatalog,
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        geometry: RigGeometry | None = None,
        rate_hz: float = 60.0,
        ticker: bool = True,
    ) -> None:
        import viser  # imported here: the API process starts the viewer, workers never

        self.catalog = catalog
        self.geometry = geometry or RigGeometry()
        self.rate_hz = float(rate_hz)
        self.host = host
        self.server = viser.ViserServer(host=host, port=port, label="ripplelab rig", verbose=False)
        self.port = int(self.server.get_port())
        self._sessions: dict[int, Session] = {}
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self.ticks = 0
        self.frames_sent = 0
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        self._thread = threading.Thread(target=self._run, name="rig3d-ticker", daemon=True)
        if ticker:
            self._thread.start()

    # -- lifecycle ---------------------------------------------------------------------
    def stop(self) -> None:
        """Stop the ticker and the viser server (frees its port)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5)
        self.server.stop()

    def sessions(self) -> dict[int, Session]:
        """The sessions by client id (a copy)."""
        with self._lock:
            return dict(self._sessions)

    def url(self, run: int | None = None, compare: int | None = None) -> str:
        """The viewer's page for ``run`` (and ``compare``)."""
        return embed_url(self.host, self.port, run, compare)

    # -- clients -----------------------------------------------------------------------
    def _request_path(self, client: Any) -> str:
        # viser keeps the websocket connection of each client; its request path carries
        # the page's selection. Not a public attribute: without it, the newest run shows.
        try:
            conn = self.server._websock_server._live_connections[client.client_id]
            return str(conn.request.path)
        except Exception:  # noqa: BLE001 - any viser internals change falls back
            return "/"

    def _connect(self, client: Any) -> None:
        run, compare = parse_selection(self._request_path(client))
        try:
            self._setup(client, run, compare)
        except Exception:  # a broken client must not take the viewer down
            log.exception("rig3d: setting up client %s failed", client.client_id)

    def _disconnect(self, client: Any) -> None:
        with self._lock:
            self._sessions.pop(client.client_id, None)

    def _labels(self) -> tuple[list[str], dict[str, int]]:
        try:
            runs = self.catalog.runs()
        except Exception:
            log.exception("rig3d: listing runs failed")
            runs = []
        by_label = {f"#{jid} {label}": jid for jid, label in runs}
        return [NONE, *by_label], by_label

    def _setup(self, client: Any, run: int | None, compare: int | None) -> None:
        s = Session(client=client, rigs=self._scene(client))
        options, by_label = self._labels()
        label_of = {v: k for k, v in by_label.items()}
        first = label_of.get(run, options[1] if len(options) > 1 else NONE)
        second = label_of.get(compare, NONE)
        _add_gui(s, options, first, second)
        self._bind(s, by_label)
        self._choose(s, 0, first, by_label)
        self._choose(s, 1, second, by_label)
        with self._lock:
            self._sessions[client.client_id] = s

    def _scene(self, client: Any) -> list[RigState]:
        """The client's two rigs (the second, beside the first, hidden until it has a
        run), seen from the front, slightly above (fig. 6.2's view)."""
        g = self.geometry
        client.scene.set_up_direction("+z")
        client.camera.position = (0.55, -0.85, 0.55)
        client.camera.look_at = (0.0, SIDE_OFFSET[1] / 2, 0.12)
        rigs = [RigState(nodes=build_rig(client.scene, g, root="/rig"))]
        rigs.append(RigState(nodes=build_rig(client.scene, g, root="/rig_b", offset=SIDE_OFFSET)))
        rigs[1].nodes.root.visible = False
        return rigs

    def _choose(self, s: Session, idx: int, label: str, by_label: dict[str, int]) -> None:
        """Show the run ``label`` on rig ``idx`` (none for an unknown label)."""
        jid = by_label.get(label)
        try:
            s.rigs[idx].replay = self.catalog.load(jid) if jid is not None else None
            msg = ""
        except Exception as e:  # noqa: BLE001 - shown to the user
            s.rigs[idx].replay = None
            msg = f"Run {label} cannot be replayed: {e}"
        s.rigs[idx].nodes.root.visible = idx == 0 or s.rigs[idx].replay is not None
        durations = [r.replay.duration for r in s.rigs if r.replay is not None]
        s.gui["time"].max = max(durations) if durations else 1.0
        s.gui["status"].content = msg
        self._render(s)

    def _bind(self, s: Session, by_label: dict[str, int]) -> None:
        """What each control of the session's GUI does."""

        @s.gui["run"].on_update
        def _(_e) -> None:
            self._choose(s, 0, s.gui["run"].value, by_label)

        @s.gui["compare"].on_update
        def _(_e) -> None:
            self._choose(s, 1, s.gui["compare"].value, by_label)

        @s.gui["refresh"].on_click
        def _(_e) -> None:
            opts, fresh = self._labels()
            by_label.clear()
            by_label.update(fresh)
            for key in ("run", "compare"):
                cur = s.gui[key].value
                s.gui[key].options = opts
                s.gui[key].value = cur if cur in opts else NONE

        @s.gui["play"].on_click
        def _(_e) -> None:
            s.playing = not s.playing
            s.gui["play"].label = "Pause" if s.playing else "Play"

        @s.gui["time"].on_update
        def _(e) -> None:
            if e.client is not None:  # a person moved it, not the ticker
                s.t = float(s.gui["time"].value)
                self._render(s)

        @s.gui["speed"].on_update
        def _(_e) -> None:
            s.speed = SPEEDS[s.gui["speed"].value]

        @s.gui["scale"].on_update
        def _(_e) -> None:
            s.scale = float(s.gui["scale"].value) * 1e6
            self._render(s)

    # -- playback ----------------------------------------------------------------------
    def step(self, session: Session, dt: float) -> None:
        """Advance a session's playback by ``dt`` seconds of wall time and draw it."""
        if session.playing:
            session.t += dt * session.speed
        self._render(session)

    def _render(self, s: Session) -> None:
        frames = [r.replay.frame(s.t) if r.replay is not None else None for r in s.rigs]
        with s.client.atomic():
            for rig, fr in zip(s.rigs, frames, strict=True):
                if fr is not None:
                    self._draw(rig, fr, s.scale)
            now = time.monotonic()
            if now - s.last_gui_t > GUI_PERIOD_S or not s.playing:
                s.last_gui_t = now
                main = frames[0] or frames[1]
                dur = s.gui["time"].max
                s.gui["time"].value = float(min(s.t % dur if dur > 0 else 0.0, dur))
                if main is not None:
                    s.gui["readout"].content = readout(main)
        s.frames_sent += 1
        self.frames_sent += 1

    def _draw(self, rig: RigState, fr: Frame, scale: float) -> None:
        g = self.geometry
        n = rig.nodes
        n.shaft.wxyz = quat_x(fr.theta)
        # Housing deflection: the sensors' stiffness (1 kN/µm each, §6.5.2) on the arm
        # gives k = sum(k_i y_i^2); drawn exaggerated by ``scale``.
        y = g.sensor_positions()[:, 1]
        k_theta = float(np.sum(1.0e9 * y**2))
        n.housing.wxyz = quat_x(-scale * fr.tau_meas / k_theta)
        forces = g.sensor_forces(fr.tau_meas)
        full = float(np.max(np.abs(g.sensor_forces(max(rig.replay.tau_peak, 1e-9)))))
        for i, (h, f) in enumerate(zip(n.sensors, forces, strict=True)):
            c = force_colour(float(f), full)
            if rig.colours[i] != c:  # a colour message only when the colour changes
                rig.colours[i] = c
                h.color = c
        n.torque_arrow.points = np.array(
            [[[0.0, 0.0, 0.0], [ARROW_M_PER_NM * fr.tau_meas, 0.0, 0.0]]], dtype=np.float32
        )
        for bars, cur in ((n.current_bars, fr.i_true), (n.reference_bars, fr.i_ref)):
            z = np.asarray(cur, dtype=float) * BAR_M_PER_A
            z = np.where(np.abs(z) < 1e-3, np.copysign(1e-3, z), z)
            bars.batched_scales = np.stack([np.ones(3), np.ones(3), z], 1).astype(np.float32)

    def _run(self) -> None:
        period = 1.0 / self.rate_hz
        last = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            dt, last = now - last, now
            for s in list(self.sessions().values()):
                if s.playing:
                    try:
                        self.step(s, dt)
                    except Exception:  # a client that went away mid-frame
                        log.debug("rig3d: frame for client failed", exc_info=True)
            self.ticks += 1
            spare = period - (time.monotonic() - now)
            if spare > 0:
                self._stop.wait(spare)


def _add_gui(s: Session, options: list[str], first: str, second: str) -> None:
    """The session's controls in ``s.gui``: run and side-by-side run, refresh, play, time,
    speed, deflection scale, a status line and the readout."""
    gui = s.client.gui
    s.gui["status"] = gui.add_markdown("")
    s.gui["run"] = gui.add_dropdown("Run", options=options, initial_value=first)
    s.gui["compare"] = gui.add_dropdown("Side by side", options=options, initial_value=second)
    s.gui["refresh"] = gui.add_button("Refresh run list")
    s.gui["play"] = gui.add_button("Play")
    s.gui["time"] = gui.add_slider("Time (s)", min=0.0, max=1.0, step=1e-3, initial_value=0.0)
    s.gui["speed"] = gui.add_dropdown(
        "Playback speed", options=list(SPEEDS), initial_value="1 (real time)"
    )
    s.gui["scale"] = gui.add_slider(
        "Deflection scale (×1e6)", min=0.0, max=20.0, step=0.5, initial_value=s.scale / 1e6
    )
    s.gui["readout"] = gui.add_markdown("")


def readout(fr: Frame) -> str:
    """The numbers beside the scene, with units."""
    names = "abc"
    cur = " · ".join(
        f"i_{names[k]} {fr.i_true[k]:+.2f} A (ref {fr.i_ref[k]:+.2f})" for k in range(3)
    )
    return (
        f"**t** {fr.t:.3f} s · **θ** {np.degrees(fr.theta):.1f}° (state {fr.enc}) · "
        f"**ω** {fr.omega:.2f} rad/s\n\n**pulsating torque** {fr.tau_meas:+.3f} Nm\n\n{cur}"
    )


def start_viewer(
    catalog: RunCatalog, *, host: str, port: int, factory: Callable[..., RigViewer] = RigViewer
) -> tuple[RigViewer | None, str | None]:
    """Start the viewer; on failure return ``(None, reason)`` and log it (the API goes on)."""
    try:
        return factory(catalog, host=host, port=port), None
    except Exception as e:  # noqa: BLE001 - reported in health and on the pages
        log.exception("rig3d: the viser server did not start")
        return None, f"{type(e).__name__}: {e}"
