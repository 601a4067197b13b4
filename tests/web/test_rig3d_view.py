"""The 3D rig in headless Chromium (WebGL through SwiftShader): it renders, it plays,
and two browser tabs keep independent playback."""

from __future__ import annotations

import io
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "server"))  # test_rig3d, srvkit
from test_rig3d import Catalog, free_port, synthetic_run  # noqa: E402

from ripplelab.server.rig3d.viewer import RigViewer  # noqa: E402

CHROMIUM_ARGS = [
    "--no-sandbox",
    "--use-gl=angle",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
]
SCREENSHOT = Path(__file__).resolve().parents[2] / "docs" / "screenshots" / "rig3d.png"


@pytest.fixture(scope="module")
def browser():
    exe = shutil.which("chromium")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is missing: `make test` installs it with apt")
        pytest.skip("chromium is not installed (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, headless=True, args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture
def viewer():
    runs = {1: synthetic_run(f_hz=0.5), 2: synthetic_run(f_hz=0.25, tau_amp=0.1)}
    v = RigViewer(Catalog(runs), host="127.0.0.1", port=free_port())
    yield v
    v.stop()


def wait_for(pred, timeout: float = 180.0, what: str = "condition"):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        out = pred()
        if out:
            return out
        time.sleep(0.25)
    raise AssertionError(f"timed out waiting for {what}")


def open_view(browser, v: RigViewer, run: int, errors: list[str]):
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    before = set(v.sessions())
    page.goto(v.url(run), wait_until="load")
    new = wait_for(lambda: set(v.sessions()) - before, what="the viewer's client session")
    return page, v.sessions()[new.pop()]


def canvas_spread(page) -> float:
    from PIL import Image

    png = page.locator("canvas").first.screenshot(timeout=90_000)
    img = np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=float)
    return float(img.std())


def test_canvas_renders_plays_and_tabs_are_independent(browser, viewer):
    """One tab renders the rig (a canvas that is not blank) and, after Play, the rotor's
    angle read back from the server has advanced; a second tab on another run stays
    where it was."""
    errors: list[str] = []
    page, session = open_view(browser, viewer, 1, errors)
    other, session_2 = open_view(browser, viewer, 2, errors)
    assert session is not session_2
    assert (session.rigs[0].replay.label, session_2.rigs[0].replay.label) == ("run 1", "run 2")
    page.get_by_role("button", name="Play").click()
    wait_for(lambda: session.playing, what="play pressed")
    wait_for(lambda: session.t > 0.3, what="playback time to advance")
    q = session.rigs[0].nodes.shaft.wxyz
    assert abs(2 * np.arctan2(q[1], q[0])) > 0.0, "the rotor has turned"
    assert not session_2.playing and session_2.t == 0.0, "tab 2 did not move with tab 1"
    wait_for(lambda: canvas_spread(page) > 5.0, timeout=60, what="a canvas that is not blank")
    if os.environ.get("RIPPLELAB_SCREENSHOTS"):  # make screenshots
        SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(SCREENSHOT), timeout=90_000)
    assert not [e for e in errors if "WebGL" not in e], errors
    page.close()
    other.close()


CAMPAIGN = {
    "speeds_hz": [0.5, 1.0],
    "torques": [1.0, 3.0],
    "configurations": ["SIN", "TDM"],
    "revs": 1,
    "induced": False,
}


def test_run_and_compare_pages_embed_the_view_on_their_runs(browser, tmp_path):
    """The Run page's iframe opens the viewer on the run the page shows, and follows the
    page's choice; the Compare page puts its first two rig runs side by side; the Campaign
    page replays the campaign's runs."""
    from urllib.parse import parse_qs, unquote, urlsplit

    import httpx
    from srvkit import API, LiveServer

    vport = free_port()
    srv = LiveServer(
        tmp_path / "data", env={"RIPPLELAB_VISER": "true", "RIPPLELAB_VISER_PORT": str(vport)}
    ).start(timeout=240)
    try:
        ids = []
        with httpx.Client(base_url=srv.url + API, timeout=60) as c:
            for method in ("sin", "tdm"):
                params = {"method": method, "tau_ref": 2.0, "f_hz": 1.0, "revs": 1}
                r = c.post("/jobs", json={"kind": "rig", "params": params, "seed": 5})
                ids.append(r.json()["id"])
            r = c.post("/jobs", json={"kind": "campaign", "params": CAMPAIGN, "seed": 5})
            campaign = r.json()["id"]
            for jid in [*ids, campaign]:
                wait_for(
                    lambda jid=jid: c.get(f"/jobs/{jid}").json()["state"] == "succeeded",
                    what=f"rig job {jid}",
                )
            viewer = c.get("/health").json()["viewer"]
        assert viewer["running"], viewer

        def selection(page) -> dict:
            src = page.locator("#rig3d iframe").get_attribute("src")
            assert urlsplit(src).port == viewer["port"]
            ws = parse_qs(urlsplit(src).query)["websocket"][0]
            return parse_qs(urlsplit(unquote(ws)).query)

        page = browser.new_page(viewport={"width": 1280, "height": 800})
        page.goto(f"{srv.url}/run?job={ids[0]}")
        page.locator("#rig3d iframe").wait_for(state="attached", timeout=120_000)
        assert selection(page) == {"run": [str(ids[0])]}
        page.select_option("#job", str(ids[1]))
        wait_for(lambda: selection(page) == {"run": [str(ids[1])]}, what="the iframe to follow")
        page.goto(f"{srv.url}/compare?jobs={ids[1]},{ids[0]}")
        page.locator("#rig3d iframe").wait_for(state="attached", timeout=120_000)
        sel = selection(page)
        assert {sel["run"][0], sel["compare"][0]} == {str(i) for i in ids}
        # the Campaign page replays its runs: uncalibrated SIN beside calibrated TDM at the
        # largest set-point kept, then the run chosen in its list
        runs = httpx.get(f"{srv.url}{API}/results/{campaign}").json()["summary"]["replay"]["runs"]
        key = {(r["stage"], r["configuration"], r["tau_ref"]): k for k, r in enumerate(runs)}
        sin, tdm = key[("uncalibrated", "SIN", 3.0)], key[("calibrated", "TDM", 3.0)]
        page.goto(f"{srv.url}/campaign?job={campaign}")
        page.locator("#rig3d iframe").wait_for(state="attached", timeout=120_000)
        assert selection(page) == {"run": [f"{campaign}-{sin}"], "compare": [f"{campaign}-{tdm}"]}
        page.select_option("#replay-run", f"{campaign}-{key[('calibrated', 'SIN', 1.0)]}")
        want = {
            "run": [f"{campaign}-{key[('calibrated', 'SIN', 1.0)]}"],
            "compare": [f"{campaign}-{tdm}"],
        }
        wait_for(lambda: selection(page) == want, what="the campaign's iframe to follow")
        assert f"replay={campaign}-" in page.url
        page.close()
    finally:
        srv.stop()
