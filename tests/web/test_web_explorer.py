"""The method explorer in chromium: its inputs redraw the charts, and the plotted torque is
what the methods promise on the cdu motor (TDM flat, eq. 2.3 with the reference met at every
encoder state; SIN rippled by the non-sinusoidal back EMF and the cogging, §4.2.1); a
set-point beyond the input's limits is refused without a request."""

from __future__ import annotations

import json
import re

import numpy as np
from webkit import open_page, wait_ready

TRACES = """(id) => document.querySelector(id)._fullData.map(t => ({
  name: t.name, x: Array.from(t.x), y: Array.from(t.y)}))"""


def _open(page, base: str, query: str) -> None:
    page.goto(f"{base}/explorer?{query}", wait_until="domcontentloaded")
    wait_ready(page)


def _redraw(page, action) -> None:
    """Run ``action`` (an input change) and wait for the charts it causes to be drawn."""
    page.evaluate(
        """() => { window.__drawn = false;
          document.addEventListener('rl:rendered',
            () => { window.__drawn = true; }, {once: true}); }"""
    )
    action()
    page.wait_for_function("() => window.__drawn === true", timeout=120_000)


def _xy(page, chart: str, prefix: str) -> tuple[np.ndarray, np.ndarray]:
    for t in page.evaluate(TRACES, f"#fig-{chart}-chart"):
        if t["name"].startswith(prefix):
            return np.asarray(t["x"], dtype=float), np.asarray(t["y"], dtype=float)
    raise AssertionError(f"no trace {prefix!r} on the {chart} chart")


def _trace(page, chart: str, prefix: str) -> np.ndarray:
    """A plotted trace on a grid of 720 mechanical angles (each trace is drawn from the
    smallest and largest of its states in every pixel column, at their own angles)."""
    x, y = _xy(page, chart, prefix)
    return np.interp(np.linspace(0.0, 359.0, 720), x, y)


def test_changing_the_method_changes_the_plotted_current(page, web_server):
    _open(page, web_server.url, "motor=cdu&method=sin&tau=2")
    x, _ = _xy(page, "waveform", "SIN i_a")
    # the cdu motor's 4096 encoder states, at most two a pixel column of the chart
    width = page.evaluate("() => document.querySelector('#fig-waveform-chart').clientWidth")
    assert len(x) <= 2 * (width - 90) + 2 < 4096 and x[-1] == 360 * 4095 / 4096
    assert "of 4,096 points" in page.locator("#fig-waveform .chart-note").inner_text()
    i_sin = _trace(page, "waveform", "SIN i_a")
    _redraw(page, lambda: page.select_option("#method", "tdm"))
    i_tdm = _trace(page, "waveform", "TDM i_a")
    page.wait_for_url(re.compile(r"method=tdm"))  # the URL follows once the charts are drawn
    # TDM shapes the current to the back EMF and the cogging: amperes apart from SIN
    assert np.max(np.abs(i_tdm - i_sin)) > 0.5
    # keyboard: the focused method list moves to the next method with the arrow key
    page.focus("#method")
    _redraw(page, lambda: page.keyboard.press("ArrowDown"))
    assert page.locator("#method").input_value() == "plm"
    assert not np.allclose(_trace(page, "waveform", "PLM i_a"), i_tdm, atol=1e-3)
    assert page.watch.problems() == []


def test_on_cdu_tdm_torque_is_flat_and_sin_torque_is_not(page, web_server):
    _open(page, web_server.url, "motor=cdu&method=tdm&tau=2")
    # every point drawn (each column's smallest and largest state) is the reference
    tau_tdm = _xy(page, "waveform", "TDM torque")[1]
    np.testing.assert_allclose(tau_tdm, 2.0, atol=2e-5)  # float32 payload, 2 Nm reference
    _redraw(page, lambda: page.select_option("#method", "sin"))
    tau_sin = _trace(page, "waveform", "SIN torque")
    assert abs(tau_sin.mean() - 2.0) < 0.05
    ripple = 100 * tau_sin.std() / 2.0  # RMS pulsating torque, % of the reference
    assert ripple > 10.0, ripple
    assert np.ptp(tau_sin) > 100 * np.ptp(tau_tdm)
    assert page.watch.problems() == []


def test_overlay_torque_input_and_fdm_limits(page, web_server):
    """Overlays add the methods' traces; typing a torque redraws after the pause; FDM's L
    and N reach the server (a tighter current limit changes the current)."""
    _open(page, web_server.url, "motor=cdu&method=fdm&tau=2")
    _redraw(page, lambda: page.check("#ov-sin"))
    names = [t["name"] for t in page.evaluate(TRACES, "#fig-waveform-chart")]
    assert any(n.startswith("SIN") for n in names) and any(n.startswith("FDM") for n in names)
    page.wait_for_url(re.compile(r"overlay=SIN"))
    _redraw(page, lambda: page.fill("#tau", "4"))
    np.testing.assert_allclose(_trace(page, "waveform", "FDM torque").mean(), 4.0, rtol=0.02)
    i_default = _trace(page, "waveform", "FDM i_a")
    # N below the back-EMF limit: the API refuses (eq. 2.16 under-constrained), the page says so
    page.watch.expected_http.add(422)
    page.fill("#N", "3")
    page.locator("#msg.error", has_text="under-constrained").wait_for()
    page.fill("#L", "5")
    page.fill("#N", "11")
    page.wait_for_function(
        "() => { const v = JSON.parse(document.body.dataset.view || '{}');"
        " return v.L === '5' && v.N === '11'; }"
    )
    page.wait_for_url(re.compile(r"L=5.*N=11|N=11.*L=5"))
    assert page.locator("#msg.error").count() == 0
    assert np.max(np.abs(_trace(page, "waveform", "FDM i_a") - i_default)) > 0.1
    # L and N belong to FDM: other methods disable them
    page.select_option("#method", "tdm")
    assert page.locator("#N").is_disabled()
    assert page.watch.problems() == []


def test_the_explorer_refuses_a_set_point_beyond_the_inputs_limits(page, web_server):
    sent: list[dict] = []
    page.on(
        "request",
        lambda r: (
            sent.append(json.loads(r.post_data or "{}"))
            if "/figures/waveform?" in r.url
            else None
        ),
    )
    open_page(page, web_server.url, "/explorer?tau=50")
    msg = page.locator("#msg.error")
    assert "50 Nm refused" in msg.inner_text() and "20" in msg.inner_text()
    assert page.locator("#tau").get_attribute("aria-invalid") == "true"
    assert sent == []
    # a valid set-point draws; then 50 typed in is refused and nothing is sent for it
    page.fill("#tau", "3")
    page.locator("#fig-waveform-chart").wait_for(timeout=120_000)
    page.fill("#tau", "50")
    page.wait_for_function(
        "() => document.querySelector('#msg').textContent.includes('50 Nm refused')"
    )
    page.wait_for_timeout(600)
    assert sent and {b.get("tau_ref") for b in sent} == {3}
    assert page.watch.problems() == []
