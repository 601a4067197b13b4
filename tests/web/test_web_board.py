"""The figure board in chromium: a page draws its first chart before it asks for the others,
which are drawn as their cards scroll near; a chart drawn from the smallest and largest
point of each pixel column says so, a zoom fetches and draws every logged point of the
visible range, and its CSV holds every logged point; the explorer drops a request its
inputs outdated. No console error anywhere."""

from __future__ import annotations

import csv
import io
import re

import httpx
import numpy as np
from webkit import draw_all, open_page

from ripplelab.figures import values

FIGURE_REQUESTS = "/api/v1/figures/"


def _figure_requests(page) -> list[str]:
    got: list[str] = []
    page.on("request", lambda r: got.append(r.url) if FIGURE_REQUESTS in r.url else None)
    return got


def test_the_first_chart_is_drawn_before_the_others_are_asked_for(page, web_server, seeded):
    """The campaign page: its first chart is drawn with the first answer (the other charts'
    cards laid out as stubs); the charts below the fold are asked for and drawn when they
    scroll near, every one of them in the end."""
    asked = _figure_requests(page)
    open_page(page, web_server.url, f"/campaign?job={seeded['campaign']}")
    assert "first=1" in asked[0] and "width=" in asked[0], asked
    cards = page.locator("#board .card:has(.chart)")
    n = cards.count()
    drawn = page.locator("#board .card[data-drawn]")
    assert n > 5 and drawn.count() >= 1
    assert page.locator("#fig-summary[data-drawn] .js-plotly-plot").count() == 1
    last = cards.nth(n - 1)
    assert last.get_attribute("id") == "fig-cogging-error"
    assert last.get_attribute("data-drawn") is None  # far below the fold: not yet
    assert not any("cogging_error" in u for u in asked)  # nor asked for
    assert draw_all(page) == n
    assert drawn.count() == n and page.locator("#board .js-plotly-plot").count() == n
    later = [u for u in asked[1:] if "keys=" in u]
    assert later and all("first=" not in u for u in later)
    assert page.watch.problems() == []


def _logged(base: str, job_id: int, key: str, name: str) -> tuple[np.ndarray, np.ndarray]:
    """A chart's trace at full resolution, as the API sends it for the CSV."""
    r = httpx.get(f"{base}/api/v1/figures/jobs/{job_id}", params={"full": "true", "keys": key})
    fig = r.json()["figures"][0]["figure"]
    t = next(t for t in fig["data"] if t["name"] == name)
    return values(t["x"]).astype(float), values(t["y"]).astype(float)


TRUE = "true motor torque"
TRACE = """([id, name]) => {
  const t = document.querySelector(id)._fullData.find(t => t.name === name);
  return [Array.from(t.x), Array.from(t.y)]; }"""


def test_a_zoom_draws_every_logged_point_of_the_range(page, web_server, seeded):
    """The Run page's torque (two revolutions of 4096 states): drawn cut to the chart's
    width, it says so; zoomed to 0.05 revolution it is every logged point there; a double
    click draws the whole again."""
    jid = seeded["rig_tdm"]
    open_page(page, web_server.url, f"/run?job={jid}")
    note = page.locator("#fig-torque .chart-note")
    assert "of 8,192 points a trace" in note.inner_text()
    x_full, y_full = _logged(web_server.url, jid, "torque", TRUE)
    x, y = page.evaluate(TRACE, ["#fig-torque-chart", TRUE])
    assert len(x) < len(x_full) / 4
    assert min(y) == y_full.min() and max(y) == y_full.max()  # the peaks survive
    page.evaluate(
        """() => new Promise(r => {
          const gd = document.querySelector('#fig-torque-chart');
          gd.addEventListener('rl:zoomed', r, {once: true});
          Plotly.relayout(gd, {'xaxis.range': [0.5, 0.55]}); })"""
    )
    x, y = map(np.asarray, page.evaluate(TRACE, ["#fig-torque-chart", TRUE]))
    inside = (x_full >= 0.5) & (x_full <= 0.55)
    np.testing.assert_array_equal(x[1:-1], x_full[inside].astype(np.float32))
    np.testing.assert_array_equal(y[1:-1], y_full[inside].astype(np.float32))
    assert "Every point of the zoomed range" in note.inner_text()
    page.evaluate(
        """() => new Promise(r => {
          const gd = document.querySelector('#fig-torque-chart');
          gd.addEventListener('rl:zoomed', r, {once: true});
          Plotly.relayout(gd, {'xaxis.autorange': true}); })"""
    )
    x, _ = page.evaluate(TRACE, ["#fig-torque-chart", TRUE])
    assert len(x) < len(x_full) / 4 and x[0] == 0.0 and x[-1] == x_full[-1]
    assert page.watch.problems() == []


DECODE = """async () => {
  const { decodeTrace } = await import('/static/js/charts.js');
  const b64 = (typed) => btoa(String.fromCharCode(...new Uint8Array(typed.buffer)));
  const spec = (typed, dtype) => ({ dtype, bdata: b64(typed) });
  const y = Float32Array.from([0.5, -1.25, NaN, 3e-8]);
  const t = {
    type: 'scatter', x: spec(Uint16Array.from([0, 1, 2, 65535]), 'u2'), y: spec(y, 'f4'),
    z: { ...spec(Float64Array.from([1, 2, 3, 4]), 'f8'), shape: '2, 2' },
    w: { dtype: 'c16', bdata: 'AAAA' },
  };
  const d = decodeTrace(t);
  return {
    x: d.x instanceof Uint16Array && Array.from(d.x),
    y: d.y instanceof Float32Array && Array.from(d.y, (v) => (Number.isNaN(v) ? 'NaN' : v)),
    zLeft: d.z === t.z, wLeft: d.w === t.w, copied: d !== t && typeof t.y.bdata === 'string',
  };
}"""


def test_typed_array_specs_are_decoded_as_plotly_would(page, web_server):
    """The board hands plotly.js the typed arrays of the server's one-dimensional specs,
    decoded by the browser (values bit for bit, NaN gaps kept); a spec of two dimensions
    or of a dtype plotly does not know is left to plotly.js, and the figure is not changed."""
    open_page(page, web_server.url, "/")
    got = page.evaluate(DECODE)
    assert got["x"] == [0, 1, 2, 65535]
    assert got["y"] == [0.5, -1.25, "NaN", np.float32(3e-8).item()]
    assert got["zLeft"] and got["wLeft"] and got["copied"]
    assert page.watch.problems() == []


def test_the_csv_of_a_cut_chart_holds_every_logged_point(page, web_server, seeded):
    jid = seeded["rig_tdm"]
    open_page(page, web_server.url, f"/run?job={jid}")
    with page.expect_download() as d:
        page.locator("#fig-torque .csv").click()
    rows = list(csv.reader(io.StringIO(open(d.value.path(), encoding="utf-8").read())))
    head, body = rows[0], rows[1:]
    x_full, y_full = _logged(web_server.url, jid, "torque", TRUE)
    assert len(body) == x_full.size == 8192
    col = head.index(f"{TRUE}: torque (Nm)")
    np.testing.assert_allclose([float(r[col]) for r in body], y_full, rtol=1e-6)
    np.testing.assert_allclose([float(r[col - 1]) for r in body], x_full, rtol=1e-6)
    assert page.watch.problems() == []


def test_the_csv_of_a_bundle_has_a_column_per_set_point(page, web_server, seeded):
    """The campaign's cogging per set-point (fig. 7.21): drawn as one trace of every
    set-point's line, its CSV holds each set-point's own columns, every logged point."""
    jid = seeded["campaign"]
    open_page(page, web_server.url, f"/campaign?job={jid}")
    draw_all(page)
    drawn = page.evaluate(
        "() => document.querySelector('#fig-cogging-runs-chart')._fullData.map(t => t.name)"
    )
    assert drawn[0] == "set-points"
    r = httpx.get(
        f"{web_server.url}/api/v1/figures/jobs/{jid}",
        params={"full": "true", "keys": "cogging_runs"},
    )
    traces = r.json()["figures"][0]["figure"]["data"]
    assert len(traces) > len(drawn)
    with page.expect_download() as d:
        page.locator("#fig-cogging-runs .csv").click()
    rows = list(csv.reader(io.StringIO(open(d.value.path(), encoding="utf-8").read())))
    head, body = rows[0], rows[1:]
    assert len(head) == 2 * len(traces)  # x and y of each set-point
    first = traces[0]  # its x, then its y
    assert head[0].startswith(f"{first['name']}: ") and head[1].startswith(f"{first['name']}: ")
    np.testing.assert_allclose(
        [float(r[1]) for r in body], values(first["y"]).astype(float), rtol=1e-6
    )
    assert page.watch.problems() == []


def test_the_explorer_draws_the_newest_input_and_drops_an_outdated_request(page, web_server):
    open_page(page, web_server.url, "/explorer?motor=cdu&method=tdm&tau=2")
    page.evaluate(
        """() => { const m = document.querySelector('#method');
          for (const v of ['sin', 'plm', 'mcm']) {
            m.value = v; m.dispatchEvent(new Event('change', {bubbles: true})); } }"""
    )
    page.wait_for_function(
        "() => JSON.parse(document.body.dataset.view || '{}').method === 'mcm'"
        " && document.body.dataset.busy === '0'"
    )
    names = page.evaluate(
        "() => document.querySelector('#fig-waveform-chart')._fullData.map(t => t.name)"
    )
    assert names == ["MCM i_a", "MCM i_b", "MCM i_c", "MCM torque"]
    page.wait_for_url(re.compile(r"method=mcm"))  # the URL follows once the charts are drawn
    assert page.watch.problems() == []
