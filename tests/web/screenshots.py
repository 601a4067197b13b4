"""A screenshot of every dashboard page, with real results: ``make screenshots``.

Starts ``ripplelab serve`` on a temporary data directory and a free loopback port, seeds it
(two rig runs, a reduced campaign, a tolerance study, a sensitivity sweep, a production line,
a calibration of uploaded logs), opens each page in Debian's chromium at 1280 px wide and writes
``<out>/<page>.png`` (and ``explorer-narrow.png`` at 420 px). Stops the server.

Usage: ``python tests/web/screenshots.py [OUT_DIR]`` (default ``docs/screenshots``).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from webkit import ROOT, draw_all, launch, seed, start_server, wait_ready  # noqa: E402


def views(ids: dict[str, int]) -> list[tuple[str, str, int]]:
    """(file name, path and query, viewport width) of each screenshot."""
    return [
        ("home", "/", 1280),
        ("motor", "/motor?motor=cdu", 1280),
        ("explorer", "/explorer?motor=cdu&method=tdm&tau=2&overlay=SIN", 1280),
        ("explorer-narrow", "/explorer?motor=cdu&method=tdm&tau=2&overlay=SIN", 420),
        ("studies", "/studies?study=table-4.2", 1280),
        ("jobs", "/jobs?new=rig", 1280),
        ("run", f"/run?job={ids['rig_sin']}", 1280),
        ("campaign", f"/campaign?job={ids['campaign']}", 1280),
        ("tolerance", f"/campaign?job={ids['tolerance']}", 1280),
        ("calibration", f"/calibration?calibration={ids['campaign_calibration']}", 1280),
        ("sensitivity", f"/sensitivity?job={ids['sensitivity']}", 1280),
        ("production", f"/production?job={ids['production']}", 1280),
        ("compare", f"/compare?jobs={ids['rig_tdm']},{ids['rig_sin']}", 1280),
    ]


def main(out: Path) -> None:
    from playwright.sync_api import sync_playwright

    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="ripplelab-shots-") as tmp:
        server = start_server(Path(tmp) / "data")
        try:
            t0 = time.monotonic()
            ids = seed(server.url, Path(tmp))
            print(f"seeded in {time.monotonic() - t0:.0f} s: {ids}")
            with sync_playwright() as p:
                browser = launch(p)
                contexts = {}
                for name, path, width in views(ids):
                    if width not in contexts:
                        contexts[width] = browser.new_context(
                            viewport={"width": width, "height": 900}, device_scale_factor=1
                        )
                    page = contexts[width].new_page()
                    page.goto(server.url + path, wait_until="domcontentloaded", timeout=180_000)
                    wait_ready(page)
                    draw_all(page)  # the charts below the fold are drawn as they come near
                    page.wait_for_timeout(1500)  # responsive redraws
                    target = out / f"{name}.png"
                    page.screenshot(path=str(target), full_page=True)
                    print(f"{target.relative_to(ROOT) if target.is_relative_to(ROOT) else target}")
                    page.close()
                browser.close()
        finally:
            server.stop()


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "screenshots")
