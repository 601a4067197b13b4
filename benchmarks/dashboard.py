"""Dashboard speed in Debian's chromium on a real ``ripplelab serve``.

1. Navigation to the first drawn chart of each page (a warm browser: plotly.min.js cached,
   as for a person moving between pages, and the server's first-request caches warm; the
   first cold load is printed apart), median of 7 with its quartiles: on the page's clock,
   from the start of the navigation to the animation frame after the first that paints a
   chart, each navigation from a page that has settled (drawn what is near the viewport,
   nothing left to run). Beside it, the median of 5 navigations each made as soon as the
   page before had painted its first chart (the browser then waits for that page's task
   in progress, a chart being drawn, before it leaves). The campaign page shows a default
   campaign (6 configurations x 30 set-points at 4096 encoder states).
2. The campaign page read to its end: from navigation until every chart is drawn, each card
   scrolled into view in turn as a person reading down the page (charts below the fold are
   drawn as they come near), median of 3.
3. What a default campaign's page and a rig run's page move over the wire, every chart
   drawn: the sum of the transfer sizes (headers and compressed bodies) of the page and of
   every response it fetched (Resource Timing; cached files count 0).
4. A line chart as the server sends one (two points a pixel) drawn with SVG (``scatter``,
   plotly.js's cartesian bundle, as the pages draw it) and with WebGL (``scattergl``, the
   full bundle) in the same browser: the first draw and a redraw.
5. The explorer on the cdu motor (4096 encoder states): 20 input changes (method, star
   constraint, cogging compensation, torque), each timed in the page from the input's change
   event to the end of ``Plotly.react`` of every chart it redraws (request, figure build,
   transfer, drawing). Prints p50 and p90; the last line is ``explorer_update_ms: <p50>``.
6. The memory the server's figure cache holds for the default campaign and for its
   calibration, every chart built and two views sent (tracemalloc, in a server on the same
   store once the browser is done).

The load average of the machine is printed before and after: other work on the cores moves
every figure. Usage: ``python benchmarks/dashboard.py``. Seeds the server with small real
jobs and a default campaign first, so the result pages have something to draw.
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
from pathlib import Path
from urllib.parse import urlsplit

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "tests" / "web"), str(ROOT)]  # the server package, not server.py here
from webkit import (  # noqa: E402
    API,
    draw_all,
    launch,
    post_job,
    seed,
    start_server,
    wait_job,
    wait_ready,
)

CHANGES = [
    ("#method", "sin"),
    ("#method", "tdm"),
    ("#star", True),
    ("#method", "plm"),
    ("#star", False),
    ("#cogging", False),
    ("#method", "mcm"),
    ("#cogging", True),
    ("#tau", "3"),
    ("#method", "tdm"),
    ("#tau", "1.5"),
    ("#method", "sin"),
    ("#star", True),
    ("#method", "fdm"),
    ("#star", False),
    ("#tau", "4"),
    ("#method", "tdm"),
    ("#cogging", False),
    ("#method", "plm"),
    ("#cogging", True),
]

TIMED_CHANGE = """async ([sel, value]) => {
  const el = document.querySelector(sel);
  const drawn = new Promise(r => document.addEventListener('rl:rendered', r, {once: true}));
  const t0 = performance.now();
  if (typeof value === 'boolean') el.checked = value; else el.value = value;
  el.dispatchEvent(new Event('change', {bubbles: true}));
  await drawn;
  return performance.now() - t0;
}"""

LAST_DRAWN = """() => Math.max(...Array.from(document.querySelectorAll('.card[data-drawn]'))
  .map(c => Number(c.dataset.drawn)))"""
"""When the last chart was drawn, in ms since the navigation began (board.js stamps each)."""

TRANSFERRED = """() => {
  const entries = [...performance.getEntriesByType('navigation'),
                   ...performance.getEntriesByType('resource')];
  return entries.map(e => [e.name, e.transferSize]);
}"""


def load() -> str:
    return "load average " + " / ".join(f"{v:.2f}" for v in os.getloadavg())


FIRST_FRAME = """(() => {
  // the frame after the first one that paints a chart (that one has been drawn and
  // handed on): its time since the navigation began, on the page's clock
  const look = () => {
    if (!document.querySelector('.js-plotly-plot .main-svg')) requestAnimationFrame(look);
    else requestAnimationFrame(() => { window.__firstChart = performance.now(); });
  };
  requestAnimationFrame(look);
})();"""
"""Installed in every page (``add_init_script``): when its first chart has been painted."""


def first_chart_ms(page, url: str) -> float:
    """Navigation to the first frame that paints a chart, in ms on the page's clock (its
    time origin is the navigation's start). Playwright's ``wait_for_selector`` is not the
    clock: it looks again after 20, 50, 100 and 100 ms, then every 500 ms, so a chart drawn
    at 0.3 s is often seen at 0.8 s."""
    page.goto(url, wait_until="commit", timeout=300_000)
    page.wait_for_function(
        "() => window.__firstChart !== undefined", polling="raf", timeout=300_000
    )
    return float(page.evaluate("() => window.__firstChart"))


def every_chart_ms(page, url: str) -> tuple[float, float, int]:
    """(first chart, every chart drawn, number of charts) in ms since the navigation."""
    first = first_chart_ms(page, url)
    n = draw_all(page)
    return first, float(page.evaluate(LAST_DRAWN)), n


def wire(page, url: str) -> tuple[int, str]:
    """Bytes over the wire for the page at ``url`` with every chart drawn, and its largest
    responses in words."""
    page.goto(url, wait_until="commit", timeout=300_000)
    wait_ready(page)
    draw_all(page)
    page.wait_for_timeout(500)  # late responses (the 3D panel's health check)
    entries = page.evaluate(TRANSFERRED)
    largest = []
    for u, size in sorted(entries, key=lambda e: -e[1])[:4]:
        parts = urlsplit(u)
        largest.append(
            f"{parts.path}{'?' + parts.query if parts.query else ''} {size / 1e3:.0f} kB"
        )
    return sum(size for _, size in entries), ", ".join(largest)


def default_campaign(base: str) -> tuple[int, int]:
    """A campaign with the job's defaults (6 configurations x 30 set-points, 2 revs) and the
    calibration it made: their ids."""
    jid = post_job(base, {"kind": "campaign", "params": {}, "seed": 7})
    job = wait_job(base, jid, timeout=1800)
    if job["state"] != "succeeded":
        raise RuntimeError(f"the default campaign {jid} {job['state']}: {job['error']}")
    cals = httpx.get(f"{base}{API}/calibrations", params={"limit": 200}).json()["data"]
    return jid, next(c["id"] for c in cals if c["job_id"] == jid)


def pages_of(ids: dict[str, int]) -> dict[str, str]:
    """Each page's address, on the seeded results."""
    return {
        "motor": "/motor?motor=cdu",
        "explorer": "/explorer?motor=cdu&method=tdm&tau=2",
        "studies": "/studies?study=table-4.2",
        "run": f"/run?job={ids['rig_tdm']}",
        "campaign": f"/campaign?job={ids['campaign_default']}",
        "calibration": f"/calibration?calibration={ids['calibration_default']}",
        "sensitivity": f"/sensitivity?job={ids['sensitivity']}",
        "production": f"/production?job={ids['production']}",
        "compare": f"/compare?jobs={ids['rig_tdm']},{ids['rig_sin']}",
    }


SETTLED = """() => new Promise((resolve) => {
  // two idle periods in a row with (nearly) the longest deadline the browser grants (50
  // ms): no task waits, the charts near the viewport are drawn. True once settled, false
  // when 20 s passed without (then the next navigation leaves a busy page)
  let calm = 0;
  let done = false;
  const end = (settled) => { if (!done) { done = true; resolve(settled); } };
  const look = (d) => {
    if (done) return;
    calm = d.timeRemaining() >= 45 ? calm + 1 : 0;
    if (calm >= 2) end(true); else requestIdleCallback(look, { timeout: 1000 });
  };
  requestIdleCallback(look, { timeout: 1000 });
  setTimeout(() => end(false), 20000);
})"""
"""Resolves once the page has settled: nothing left to draw or run."""

UNSETTLED: list[str] = []
"""The pages a timed navigation left before they had settled (printed at the end)."""


def settled_first_chart_ms(page, url: str) -> float:
    """:func:`first_chart_ms` from a page that has settled (as a person leaves a page they
    have looked at): the previous page's last charts would otherwise be drawn while the
    browser waits to leave it (one chart of 22,000 points is a task of about 100 ms), and
    that wait is counted in the next page's time."""
    if not page.evaluate(SETTLED):
        UNSETTLED.append(page.url)
    return first_chart_ms(page, url)


def navigation(page, base: str, pages: dict[str, str]) -> None:
    cold = first_chart_ms(page, base + pages["motor"])
    print(f"first chart, cold browser (plotly.min.js fetched, compiled): {cold:.0f} ms")
    for name, path in pages.items():
        first_chart_ms(page, base + path)  # the server's first-request caches
        runs = [settled_first_chart_ms(page, base + path) for _ in range(7)]
        rushed = [first_chart_ms(page, base + path) for _ in range(5)]
        print(
            f"navigation -> first chart, {name}: {statistics.median(runs):.0f} ms "
            f"(quartiles {_quartiles(runs)}; leaving the page as soon as its first chart "
            f"is painted: {statistics.median(rushed):.0f} ms)"
        )


def _quartiles(v: list[float]) -> str:
    q = statistics.quantiles(v, n=4)
    return f"{q[0]:.0f}-{q[2]:.0f}"


def campaign_read(page, url: str) -> None:
    every_chart_ms(page, url)  # warm-up
    runs = [every_chart_ms(page, url) for _ in range(3)]
    first = statistics.median(r[0] for r in runs)
    last = statistics.median(r[1] for r in runs)
    print(
        f"campaign (default), {runs[0][2]} charts read to the end: first chart {first:.0f} ms, "
        f"every chart drawn {last:.0f} ms after navigation"
    )


LINE_CHART = """async ([type, traces, points]) => {
  // scatter with the page's plotly.js (the cartesian bundle), scattergl with the full one
  const P = type === 'scattergl'
    ? await (await import('/static/js/charts.js')).whenPlotlyFull() : window.Plotly;
  const div = document.createElement('div');
  div.style.width = '448px';
  document.body.append(div);
  const data = (s) => Array.from({length: traces}, (_, k) => ({type, mode: 'lines',
    x: Float32Array.from({length: points}, (_, i) => 360 * i / points),
    y: Float32Array.from({length: points}, (_, i) => Math.sin(i / 40 + k + s) + 0.1 * Math.cos(i)),
    name: `trace ${k}`}));
  const times = [];
  for (let r = 0; r < 6; r += 1) {
    const t0 = performance.now();
    await P.react(div, data(r), {height: 420});
    times.push(performance.now() - t0);
  }
  P.purge(div);
  div.remove();
  const redraws = times.slice(1).sort((a, b) => a - b);
  return [times[0], redraws[2]];
}"""


def svg_or_webgl(page, url: str) -> None:
    """A line chart as the server sends it (cut to two points a pixel) drawn as SVG
    (``scatter``) and as WebGL (``scattergl``): its first draw and a redraw."""
    page.goto(url, wait_until="domcontentloaded")
    wait_ready(page)
    for traces, points in ((9, 716), (31, 716), (4, 1646)):
        cells = []
        for kind in ("scatter", "scattergl"):
            first, redraw = page.evaluate(LINE_CHART, [kind, traces, points])
            cells.append(f"{kind} first {first:.0f} ms, redraw {redraw:.0f} ms")
        print(f"line chart, {traces} traces x {points} points: {'; '.join(cells)}")


def explorer(page, url: str) -> float:
    """The explorer's p50 over :data:`CHANGES` (ms), printed with its p90."""
    page.goto(url, wait_until="domcontentloaded")
    wait_ready(page)
    for change in CHANGES[:4]:  # warm-up: numba kernels, server caches
        page.evaluate(TIMED_CHANGE, list(change))
    times = sorted(page.evaluate(TIMED_CHANGE, list(c)) for c in CHANGES)
    points = page.evaluate(
        "() => document.querySelector('#fig-waveform-chart')._fullData[0].y.length"
    )
    p50 = statistics.median(times)
    p90 = times[int(0.9 * (len(times) - 1))]
    print(
        f"explorer on cdu, 4096 encoder states ({points} points a trace drawn), "
        f"{len(times)} input changes: p50 {p50:.0f} ms, p90 {p90:.0f} ms, min {times[0]:.0f} ms"
    )
    return p50


def cache_memory(data_dir: Path, job_id: int, calibration_id: int) -> None:
    """What the server's figure cache (``ripplelab.server.figurecache``) holds for a
    default campaign and for its calibration: the memory traced (tracemalloc: Python
    objects and numpy arrays) after their every figure is built and sent, in a server on
    the same store."""
    import gc
    import tracemalloc

    from fastapi.testclient import TestClient

    from ripplelab.server.config import Settings
    from ripplelab.server.figurecache import FigureCache
    from ripplelab.server.main import create_app

    settings = Settings(data_dir=data_dir, workers=1, viser=False)
    app = create_app(settings)
    paths = (
        ("a default campaign's figures", f"{API}/figures/jobs/{job_id}"),
        ("its calibration's figures", f"{API}/figures/calibrations/{calibration_id}"),
    )
    with TestClient(app) as client:
        for _, path in paths:  # the modules the builders import, loaded once and for all
            client.get(path, params={"width": 1000}).raise_for_status()
        cache = app.state.figure_sets = FigureCache(settings.artifacts_dir)
        for what, path in paths:
            gc.collect()
            tracemalloc.start()
            before = tracemalloc.get_traced_memory()[0]
            for width in (1100, 1200):  # every figure built, two views of them kept
                client.get(path, params={"width": width}).raise_for_status()
            gc.collect()
            held = tracemalloc.get_traced_memory()[0] - before
            tracemalloc.stop()
            print(f"figure cache, {what} with every chart built, two views: {held / 1e6:.1f} MB")
        print(f"  sets kept at most: {cache.sets}")


def main() -> None:
    from playwright.sync_api import sync_playwright

    print(f"before: {load()}")
    with tempfile.TemporaryDirectory(prefix="ripplelab-bench-") as tmp:
        server = start_server(Path(tmp) / "data")
        try:
            ids = seed(server.url, Path(tmp))
            ids["campaign_default"], ids["calibration_default"] = default_campaign(server.url)
            base, pages = server.url, pages_of(ids)
            with sync_playwright() as p:
                browser = launch(p)
                context = browser.new_context(viewport={"width": 1280, "height": 800})
                context.add_init_script(FIRST_FRAME)
                page = context.new_page()
                navigation(page, base, pages)
                campaign_read(page, base + pages["campaign"])
                for name in ("campaign", "run"):
                    total, largest = wire(page, base + pages[name])
                    print(f"over the wire, {name} page, every chart drawn: {total / 1e3:.0f} kB")
                    print(f"  largest: {largest}")
                svg_or_webgl(page, base + pages["explorer"])
                p50 = explorer(page, base + pages["explorer"])
                browser.close()
        finally:
            server.stop()
        cache_memory(Path(tmp) / "data", ids["campaign_default"], ids["calibration_default"])
    print(f"after: {load()}")
    if UNSETTLED:
        print(f"left before they settled (20 s): {len(UNSETTLED)} pages, {sorted(set(UNSETTLED))}")
    print(f"explorer_update_ms: {p50:.1f}")


if __name__ == "__main__":
    main()
