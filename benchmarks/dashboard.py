"""Dashboard speed in Debian's chromium on a real ``ripplelab serve``.

1. Navigation to the first drawn chart of each page (a warm browser: plotly.min.js cached,
   as for a person moving between pages; the first cold load is printed apart).
2. The explorer on the cdu motor (4096 encoder states): 20 input changes (method, star
   constraint, cogging compensation, torque), each timed in the page from the input's change
   event to the end of ``Plotly.react`` of every chart it redraws (request, figure build,
   transfer, drawing). Prints p50 and p90; the last line is ``explorer_update_ms: <p50>``.

Usage: ``python benchmarks/dashboard.py``. Seeds the server with small real jobs first, so the
result pages have something to draw.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "tests" / "web"), str(ROOT)]  # the server package, not server.py here
from webkit import launch, seed, start_server, wait_ready  # noqa: E402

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


def first_chart_ms(page, url: str, selector: str = ".js-plotly-plot") -> float:
    t0 = time.perf_counter()
    page.goto(url, wait_until="commit", timeout=300_000)
    page.wait_for_selector(f"{selector} .main-svg", timeout=300_000, state="attached")
    return 1e3 * (time.perf_counter() - t0)


def main() -> None:
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory(prefix="ripplelab-bench-") as tmp:
        server = start_server(Path(tmp) / "data")
        try:
            ids = seed(server.url, Path(tmp))
            base = server.url
            pages = {
                "motor": "/motor?motor=cdu",
                "explorer": "/explorer?motor=cdu&method=tdm&tau=2",
                "studies": "/studies?study=table-4.2",
                "run": f"/run?job={ids['rig_tdm']}",
                "campaign": f"/campaign?job={ids['campaign']}",
                "calibration": f"/calibration?calibration={ids['campaign_calibration']}",
                "sensitivity": f"/sensitivity?job={ids['sensitivity']}",
                "compare": f"/compare?jobs={ids['rig_tdm']},{ids['rig_sin']}",
            }
            with sync_playwright() as p:
                browser = launch(p)
                ctx = browser.new_context(viewport={"width": 1280, "height": 800})
                page = ctx.new_page()
                cold = first_chart_ms(page, base + pages["motor"])
                print(f"first chart, cold browser (plotly.min.js fetched, compiled): {cold:.0f} ms")
                for name, path in pages.items():
                    first_chart_ms(page, base + path)  # the server's first-request caches
                    runs = [first_chart_ms(page, base + path) for _ in range(3)]
                    print(f"navigation -> first chart, {name}: {statistics.median(runs):.0f} ms")
                page.goto(base + pages["explorer"], wait_until="domcontentloaded")
                wait_ready(page)
                for change in CHANGES[:4]:  # warm-up: numba kernels, server caches
                    page.evaluate(TIMED_CHANGE, list(change))
                times = [page.evaluate(TIMED_CHANGE, list(c)) for c in CHANGES]
                states = page.evaluate(
                    "() => document.querySelector('#fig-current-chart')._fullData[0].y.length"
                )
                times.sort()
                p50 = statistics.median(times)
                p90 = times[int(0.9 * (len(times) - 1))]
                print(
                    f"explorer on cdu, {states} encoder states, {len(times)} input changes: "
                    f"p50 {p50:.0f} ms, p90 {p90:.0f} ms, min {times[0]:.0f} ms"
                )
                browser.close()
        finally:
            server.stop()
    print(f"explorer_update_ms: {p50:.1f}")


if __name__ == "__main__":
    main()
