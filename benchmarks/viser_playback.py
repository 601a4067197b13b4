"""Scene update rate of the 3D rig viewer while it replays a rig run.

Starts a :class:`server.rig3d.viewer.RigViewer` on a loopback port with one real rig run
(cdu motor, SIN at 3 Nm, 0.75 Hz, 2 revolutions), connects 1 and then 2 websocket
clients that speak viser's protocol and read every message it sends, plays the run on
each client and counts the frames the server pushes per second per client.

Last line: ``viser_update_hz: X`` (the lowest per-client rate over the 1- and 2-client
runs). Run: ``.venv/bin/python benchmarks/viser_playback.py``.
"""

from __future__ import annotations

import asyncio
import socket
import sys
import threading
import time
from pathlib import Path

import numpy as np

# benchmarks/server.py would shadow the ``server`` package: import from the project root.
sys.path[0] = str(Path(__file__).resolve().parents[1])

from ripplelab.server.rig3d.replay import Replay  # noqa: E402
from ripplelab.server.rig3d.viewer import RigViewer  # noqa: E402

SECONDS = 5.0


def rig_run() -> dict[str, np.ndarray]:
    from ripplelab.sim.rig import OperatingPoint, run_method
    from ripplelab.sim.spec import motor_from_spec

    run = run_method(
        motor_from_spec({"preset": "cdu"}),
        "SIN",
        OperatingPoint(tau_ref=3.0, f_hz=0.75),
        revs=2,
        seed=1,
    )
    return {k: np.asarray(getattr(run, k)) for k in ("t", "omega", "tau_meas", "i_ref", "i_true")}


class OneRun:
    def __init__(self, arrays):
        self.arrays = arrays

    def runs(self):
        return [(1, "SIN 3 Nm 0.75 Hz")]

    def load(self, job_id):
        return Replay(self.arrays, label="SIN 3 Nm 0.75 Hz")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def camera_message() -> bytes:
    """What a browser sends first: its camera (viser sets a client up on it)."""
    import msgspec
    from viser import _messages

    msg = _messages.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0),
        position=(0.5, -0.8, 0.5),
        fov=1.0,
        near=0.01,
        far=100.0,
        image_height=800,
        image_width=1280,
        look_at=(0.0, 0.0, 0.1),
        up_direction=(0.0, 0.0, 1.0),
    )
    return msgspec.msgpack.encode(msg.as_serializable_dict())


async def drain(url: str, stop: asyncio.Event, counts: list[int]) -> None:
    """A client that reads everything the server sends, as fast as it comes."""
    import viser
    import websockets

    async with websockets.connect(
        url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None
    ) as ws:
        await ws.send(camera_message())
        while not stop.is_set():
            try:
                await asyncio.wait_for(ws.recv(), timeout=0.2)
                counts[0] += 1
            except TimeoutError:
                pass


def measure(v: RigViewer, n_clients: int) -> list[float]:
    stop = asyncio.Event()
    counts = [[0] for _ in range(n_clients)]
    loop = asyncio.new_event_loop()
    url = f"ws://127.0.0.1:{v.port}/?run=1"
    before = set(v.sessions())

    async def main():
        tasks = [asyncio.create_task(drain(url, stop, c)) for c in counts]
        while len(set(v.sessions()) - before) < n_clients:
            await asyncio.sleep(0.05)
        sessions = [v.sessions()[i] for i in set(v.sessions()) - before]
        for s in sessions:
            s.playing = True
        f0 = [s.frames_sent for s in sessions]
        t0 = time.perf_counter()
        await asyncio.sleep(SECONDS)
        dt = time.perf_counter() - t0
        rates = [(s.frames_sent - f) / dt for s, f in zip(sessions, f0, strict=True)]
        stop.set()
        await asyncio.gather(*tasks)
        return rates

    th_result: list = []
    th = threading.Thread(target=lambda: th_result.append(loop.run_until_complete(main())))
    th.start()
    th.join()
    loop.close()
    return th_result[0]


def main() -> None:
    arrays = rig_run()
    v = RigViewer(OneRun(arrays), host="127.0.0.1", port=free_port(), rate_hz=60)
    try:
        worst = float("inf")
        for n in (1, 2):
            rates = measure(v, n)
            print(f"{n} client(s): " + ", ".join(f"{r:.1f} Hz" for r in rates))
            worst = min(worst, *rates)
    finally:
        v.stop()
    print(f"ticker target: {v.rate_hz:.0f} Hz")
    print(f"viser_update_hz: {worst:.1f}")


if __name__ == "__main__":
    main()
