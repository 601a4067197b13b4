"""Dashboard defects a review in headless chromium found, each checked on the real server:
the Jobs list and form, integers in full, the phone navigation, Compare's labels, the Motor
side panel and forms, a job of the wrong kind on the Run page, the explorer's input limits
and the Studies' round-off."""

from __future__ import annotations

import json
import re
import time

import httpx
from srvkit import API
from webkit import wait_ready

FINAL = ("succeeded", "failed", "cancelled")


def _open(page, base: str, path: str) -> None:
    page.goto(f"{base}{path}", wait_until="domcontentloaded")
    wait_ready(page)


def _post_job(base: str, body: dict) -> int:
    r = httpx.post(f"{base}{API}/jobs", json=body, timeout=60)
    assert r.status_code in (200, 201), r.text
    return r.json()["id"]


def _wait_job(base: str, job_id: int, timeout: float = 240) -> dict:
    deadline = time.monotonic() + timeout
    while True:
        job = httpx.get(f"{base}{API}/jobs/{job_id}").json()
        if job["state"] in FINAL:
            return job
        assert time.monotonic() < deadline, f"job {job_id} still {job['state']}"
        time.sleep(0.2)


def _row(page, job_id: int):
    return page.locator(f"tr[data-job-id='{job_id}']")


# ---------------------------------------------------------------- 1, 2: the Jobs list


def test_a_running_job_keeps_its_kind_created_and_duration_and_the_submit_message_follows_it(
    page, web_server
):
    _open(page, web_server.url, "/jobs?new=selftest")
    page.fill("#f-selftest-duration_s", "8")
    page.fill("#f-selftest-steps", "40")
    page.click("#submit")
    msg = page.locator("#submit-msg")
    page.wait_for_function(
        "() => /Job #\\d+/.test(document.querySelector('#submit-msg').textContent)"
    )
    job_id = int(re.search(r"#(\d+)", msg.inner_text()).group(1))
    row = _row(page, job_id)
    row.locator(".state", has_text="running").wait_for(timeout=120_000)
    # progress events (id, state, progress, message) keep arriving: the row keeps the rest
    page.wait_for_function(
        """(id) => {
          const bar = document.querySelector(`tr[data-job-id='${id}'] [role=progressbar]`);
          return bar && Number(bar.getAttribute('aria-valuenow')) > 0; }""",
        arg=job_id,
        timeout=120_000,
    )
    page.wait_for_timeout(1200)  # several events merged
    cells = row.locator("td").all_inner_texts()
    kind, created, duration = cells[0], cells[4], cells[5]
    assert kind == "selftest", cells
    assert created.strip() not in ("", "–"), cells
    assert re.match(r"\d", duration), cells
    assert f"Job #{job_id} running" in msg.inner_text()
    row.locator(".state", has_text="succeeded").wait_for(timeout=240_000)
    assert row.locator("td").nth(0).inner_text() == "selftest"
    # the message under Submit is no longer "queued"
    page.wait_for_function(
        "(id) => document.querySelector('#submit-msg').textContent"
        ".includes(`Job #${id} succeeded`)",
        arg=job_id,
    )
    assert "queued" not in msg.inner_text()
    assert page.watch.problems() == []


def test_a_rig_run_row_shows_its_view_link_after_its_progress_events(page, web_server):
    _open(page, web_server.url, "/jobs?new=rig")
    page.select_option("#f-rig-method", "sin")
    page.fill("#f-rig-tau_ref", "1")
    page.fill("#f-rig-f_hz", "1")
    page.fill("#f-rig-revs", "1")
    page.click("#submit")
    page.wait_for_function(
        "() => /Job #\\d+/.test(document.querySelector('#submit-msg').textContent)"
    )
    job_id = int(re.search(r"#(\d+)", page.inner_text("#submit-msg")).group(1))
    row = _row(page, job_id)
    row.locator(".state", has_text="succeeded").wait_for(timeout=240_000)
    assert row.locator("td").nth(0).inner_text() == "rig"
    assert row.get_by_role("link", name="View").get_attribute("href") == f"/run?job={job_id}"
    page.get_by_role("link", name="View its results").wait_for()
    assert page.watch.problems() == []


def test_a_filter_with_no_match_says_so_and_the_message_goes_when_jobs_match(
    page, web_server, seeded
):
    _open(page, web_server.url, "/jobs?state=cancelled&kind=production")
    assert page.locator("#jobs tbody tr").count() == 0
    note = page.locator("#list-msg")
    assert note.inner_text() == "No job matches these filters."
    assert note.is_visible()
    page.wait_for_timeout(2500)  # the list's periodic refresh keeps the note
    assert note.inner_text() == "No job matches these filters."
    page.uncheck("#st-cancelled")
    page.locator("#jobs tbody tr").first.wait_for()
    page.wait_for_function("() => document.querySelector('#list-msg').textContent === ''")
    assert page.watch.problems() == []


# ---------------------------------------------------------------- 3: integers in full


def test_integers_are_shown_in_full_and_only_other_numbers_in_exponent_form(page, web_server):
    _open(page, web_server.url, "/")
    out = page.evaluate(
        """async () => { const { fmt } = await import('/static/js/dom.js');
          return [1472345678, 223335, 12345678901, -3000000000, 0.000015, 2.5e7 + 0.5, 2.4028]
            .map(v => fmt(v)); }"""
    )
    assert out == [
        "1472345678",
        "223335",
        "12345678901",
        "-3000000000",
        "1.500e-5",
        "2.500e+7",
        "2.403",
    ]


def test_a_seed_of_1e9_or_more_is_shown_in_full_on_run_and_compare(page, web_server, seeded):
    big = 1472345678
    body = {"kind": "rig", "params": {"method": "tdm", "tau_ref": 2.0, "f_hz": 1.0, "revs": 1}}
    job_id = _post_job(web_server.url, {**body, "seed": big})
    assert _wait_job(web_server.url, job_id)["state"] == "succeeded"
    _open(page, web_server.url, f"/run?job={job_id}")
    info = page.locator("#job-info").inner_text()
    assert str(big) in info and "e+" not in info
    _open(page, web_server.url, f"/compare?jobs={job_id},{seeded['rig_tdm']}")
    page.locator("#tbl-metrics").wait_for()
    seed_row = page.locator(
        "#tbl-metrics tbody tr", has=page.locator("th", has_text=re.compile("^Seed$"))
    )
    cells = seed_row.locator("td").all_inner_texts()
    assert str(big) in cells and "7" in cells, cells
    assert page.watch.problems() == []


# ---------------------------------------------------------------- 4: phone widths

CURRENT_TAB_SHOWN = """() => {
  const nav = document.querySelector('.topbar nav');
  const cur = nav.querySelector('[aria-current=page]');
  const n = nav.getBoundingClientRect(), c = cur.getBoundingClientRect();
  return {left: c.left - n.left, right: n.right - c.right, text: cur.textContent};
}"""


def test_on_a_phone_the_nav_shows_the_current_tab_and_the_api_docs_link(browser, web_server):
    ctx = browser.new_context(viewport={"width": 400, "height": 800})
    ctx.set_default_timeout(120_000)
    try:
        pg = ctx.new_page()
        for path, name in [
            ("/", "Home"),
            ("/jobs", "Jobs"),
            ("/compare", "Compare"),
            ("/studies", "Studies"),
        ]:
            _open(pg, web_server.url, path)
            where = pg.evaluate(CURRENT_TAB_SHOWN)
            assert where["text"] == name
            assert where["left"] >= -1 and where["right"] >= -1, (path, where)  # sub-pixel
            docs = pg.locator(".topbar a.apidocs")
            assert docs.is_visible()
            box = docs.bounding_box()
            assert box["x"] >= 0 and box["x"] + box["width"] <= 400, box
            assert docs.get_attribute("href") == "/docs"
    finally:
        ctx.close()


def test_on_a_phone_the_jobs_table_scrolls_in_its_card_with_messages_on_one_line(
    browser, web_server, seeded
):
    failed = _post_job(
        web_server.url, {"kind": "selftest", "params": {"fail": True, "duration_s": 0.2}}
    )
    error = _wait_job(web_server.url, failed)["error"]
    assert error
    ctx = browser.new_context(viewport={"width": 400, "height": 800})
    ctx.set_default_timeout(120_000)
    try:
        pg = ctx.new_page()
        _open(pg, web_server.url, "/jobs")
        cell = _row(pg, failed).locator("td.message")
        assert cell.get_attribute("title") == error  # the full text
        span = cell.locator("span")
        assert span.evaluate("e => getComputedStyle(e).whiteSpace") == "nowrap"
        line = float(span.evaluate("e => parseFloat(getComputedStyle(e).lineHeight) || 20"))
        assert span.bounding_box()["height"] <= 1.5 * line  # one line, not a word per line
        # the page does not scroll sideways: the table does, inside its card
        assert (
            pg.evaluate(
                "document.documentElement.scrollWidth - document.documentElement.clientWidth"
            )
            <= 1
        )
        wrap = pg.locator("#jobs").locator("xpath=..")
        assert wrap.evaluate("e => e.scrollWidth > e.clientWidth && getComputedStyle(e).overflowX")
        # the actions stay in view at the right edge, the table not scrolled sideways
        assert wrap.evaluate("e => e.scrollLeft") == 0
        view = _row(pg, seeded["rig_tdm"]).get_by_role("link", name="View")
        box = view.bounding_box()
        assert box["x"] >= 0 and box["x"] + box["width"] <= 400, box
    finally:
        ctx.close()


# ---------------------------------------------------------------- 5: the Jobs form


def _labels(page) -> list[str]:
    return page.locator("#kind-fields label, #kind-fields legend").all_inner_texts()


def test_the_job_forms_label_fields_in_words_with_units(page, web_server):
    _open(page, web_server.url, "/jobs?new=rig")
    label = lambda id_: page.locator(f"label[for='{id_}']").inner_text()  # noqa: E731
    assert label("f-rig-tau_ref") == "Torque set-point (Nm) *"
    assert label("f-rig-f_hz") == "Speed (Hz) *"
    assert "Star constraint" in label("f-rig-star")
    kinds = httpx.get(f"{web_server.url}{API}/jobs/kinds").json()["data"]
    for kind in kinds:
        page.select_option("#kind", kind["name"])
        texts = [t.replace(" *", "").strip() for t in _labels(page)]
        raw = {n.replace("_", " ") for n in kind["params_schema"].get("properties", {})}
        assert not [t for t in texts if t in raw], (kind["name"], texts)
        if kind["name"] == "calibration":
            assert "Rig log (artifact id) *" in _labels(page)
        if kind["name"] in ("campaign", "tolerance"):
            assert "Speeds (Hz)" in texts
    assert page.watch.problems() == []


def test_the_kind_select_is_wide_enough_for_every_kind(page, web_server):
    _open(page, web_server.url, "/jobs")
    kinds = httpx.get(f"{web_server.url}{API}/jobs/kinds").json()["data"]
    for kind in kinds:
        page.select_option("#kind", kind["name"])
        fits = page.evaluate(
            """() => { const s = document.querySelector('#kind');
              const c = document.createElement('canvas').getContext('2d');
              const st = getComputedStyle(s);
              c.font = `${st.fontWeight} ${st.fontSize} ${st.fontFamily}`;
              const text = s.options[s.selectedIndex].text;
              return {text, need: c.measureText(text).width + 40, have: s.clientWidth}; }"""
        )
        assert fits["need"] <= fits["have"], fits


def test_a_refused_job_shows_each_error_beside_its_field_and_a_summary(page, web_server):
    page.watch.expected_http.add(422)
    _open(page, web_server.url, "/jobs?new=campaign")
    before = httpx.get(f"{web_server.url}{API}/jobs").json()["count"]
    page.fill("#f-campaign-speeds_hz", "1")
    page.click("#submit")
    page.locator("#submit-msg.error").wait_for()
    speeds = page.locator("#f-campaign-speeds_hz")
    err = speeds.locator("xpath=..").locator(".field-error")
    assert err.inner_text() == "Give at least 2 values (1 given)."
    assert speeds.get_attribute("aria-invalid") == "true"
    assert err.get_attribute("id") in speeds.get_attribute("aria-describedby").split()
    summary = page.inner_text("#submit-msg")
    assert summary.startswith("Not submitted") and "Speeds (Hz) (speeds_hz)" in summary, summary
    # corrected, and refused for the seed: only the seed is marked now
    invalid = "() => document.querySelector('#%s').getAttribute('aria-invalid') === 'true'"
    page.fill("#f-campaign-speeds_hz", "1, 2")
    page.fill("#seed", "-1")
    page.click("#submit")
    page.wait_for_function(invalid % "seed")
    seed_err = page.locator("#seed").locator("xpath=..").locator(".field-error")
    assert seed_err.inner_text() == "Must be ≥ 0."
    assert speeds.get_attribute("aria-invalid") is None
    assert page.locator(".field-error").count() == 1
    # and for a field folded in no "More parameters"
    page.fill("#seed", "")
    page.fill("#f-campaign-revs", "0")
    page.click("#submit")
    page.wait_for_function(invalid % "f-campaign-revs")
    assert (
        page.locator("#f-campaign-revs").locator("xpath=..").locator(".field-error").inner_text()
        == "Must be ≥ 1."
    )
    assert page.locator(".field-error").count() == 1
    assert "Logged revolutions (revs)" in page.inner_text("#submit-msg")
    assert httpx.get(f"{web_server.url}{API}/jobs").json()["count"] == before  # nothing queued
    assert page.watch.problems() == []


# ---------------------------------------------------------------- 6: Compare


def test_compare_labels_metrics_with_units_and_shows_no_empty_badge(page, web_server, seeded):
    _open(page, web_server.url, f"/compare?jobs={seeded['rig_tdm']},{seeded['rig_sin']}")
    heads = page.locator("#tbl-metrics tbody th").all_inner_texts()
    assert "Mean speed (Hz)" in heads and "Control samples simulated" in heads, heads
    assert "Largest duty (PWM period)" in heads
    assert not [h for h in heads if re.fullmatch(r"\w+(_\w+)+", h)], heads  # no code name
    assert (
        page.locator("#tbl-metrics tbody th", has_text="Mean speed (Hz)").get_attribute("title")
        == "f_hz_mean"
    )
    empty = page.evaluate(
        """() => Array.from(document.querySelectorAll('.badge'))
          .filter(b => b.offsetParent !== null && !b.textContent.trim()).length"""
    )
    assert empty == 0
    assert page.locator("#rig3d").is_visible()  # two rig runs: the 3D panel is there
    assert page.watch.problems() == []


def test_compare_of_calibrations_shows_no_3d_panel(page, web_server, seeded):
    cals = f"{seeded['calibration']},{seeded['campaign_calibration']}"
    _open(page, web_server.url, f"/compare?calibrations={cals}")
    assert page.locator("#tbl-metrics").is_visible()
    heads = page.locator("#tbl-metrics tbody th").all_inner_texts()
    assert "Cogging estimate RMS (Nm)" in heads, heads
    assert not page.locator("#rig3d").is_visible()
    assert page.locator("#rig3d").bounding_box() is None
    # ticking a rig run brings it back
    page.check(f"#jobs-{seeded['rig_tdm']}")
    page.locator("#rig3d .rig3d").wait_for()
    assert page.watch.problems() == []


# ---------------------------------------------------------------- 7: Motor


def test_the_motor_side_panel_scrolls_within_the_window_so_create_and_preview_are_reachable(
    page, web_server
):
    _open(page, web_server.url, "/motor")
    for d in ("#new-preset", "#new-harmonics", "#new-upload"):
        page.locator(f"{d} > summary").click()
    page.select_option("#h-kind", "harmonics")
    aside = page.locator(".layout > aside")
    dims = aside.evaluate(
        """e => ({h: e.getBoundingClientRect().height, sh: e.scrollHeight,
                  ch: e.clientHeight, vh: innerHeight})"""
    )
    assert dims["h"] <= dims["vh"] - 48, dims  # within the window under the header
    assert dims["sh"] > dims["ch"], dims  # taller than it: it scrolls inside
    page.mouse.wheel(0, 5000)  # the page scrolls to its end: the panel stays in the window
    page.wait_for_timeout(200)
    preview = page.locator("#h-preview")
    preview.evaluate("e => e.scrollIntoView({block: 'nearest'})")
    box = preview.bounding_box()
    assert 0 <= box["y"] and box["y"] + box["height"] <= dims["vh"], box
    preview.click()
    page.wait_for_function(
        "() => document.querySelector('#motor-info').textContent.startsWith('Preview')"
    )
    assert page.watch.problems() == []


def test_the_harmonics_form_shows_only_the_fields_of_the_chosen_back_emf_kind(page, web_server):
    _open(page, web_server.url, "/motor")
    page.locator("#new-harmonics > summary").click()
    ids = ("h-kpeak", "h-rise", "h-nmax", "h-emf")

    def shown():
        return {i: page.locator(f"#{i}").is_visible() for i in ids}

    page.select_option("#h-kind", "sinusoidal")
    assert shown() == {"h-kpeak": True, "h-rise": False, "h-nmax": False, "h-emf": False}
    page.select_option("#h-kind", "trapezoidal")
    assert shown() == {"h-kpeak": True, "h-rise": True, "h-nmax": True, "h-emf": False}
    page.select_option("#h-kind", "harmonics")
    assert shown() == {"h-kpeak": False, "h-rise": False, "h-nmax": False, "h-emf": True}


# ---------------------------------------------------------------- 8: Run and explorer


def test_the_run_page_says_a_campaign_is_not_a_rig_run_and_links_its_page(page, web_server, seeded):
    jid = seeded["campaign"]
    _open(page, web_server.url, f"/run?job={jid}")
    msg = page.locator("#msg")
    assert f"Job {jid} is a campaign, not a rig run." in msg.inner_text()
    assert msg.get_by_role("link").get_attribute("href") == f"/campaign?job={jid}"
    assert page.locator(".js-plotly-plot").count() == 0
    assert not page.locator("#rig3d").is_visible()
    assert page.watch.problems() == []


def test_the_explorer_refuses_a_set_point_beyond_the_inputs_limits(page, web_server):
    sent: list[dict] = []
    page.on(
        "request",
        lambda r: (
            sent.append(json.loads(r.post_data or "{}"))
            if r.url.endswith("/figures/waveform")
            else None
        ),
    )
    _open(page, web_server.url, "/explorer?tau=50")
    msg = page.locator("#msg.error")
    assert "50 Nm refused" in msg.inner_text() and "20" in msg.inner_text()
    assert page.locator("#tau").get_attribute("aria-invalid") == "true"
    assert sent == []
    # a valid set-point draws; then 50 typed in is refused and nothing is sent for it
    page.fill("#tau", "3")
    page.locator("#fig-current-chart").wait_for(timeout=120_000)
    page.fill("#tau", "50")
    page.wait_for_function(
        "() => document.querySelector('#msg').textContent.includes('50 Nm refused')"
    )
    page.wait_for_timeout(600)
    assert sent and {b.get("tau_ref") for b in sent} == {3}
    assert page.watch.problems() == []


# ---------------------------------------------------------------- 9: Studies


def test_studies_show_round_off_as_zero_and_keep_small_real_values(page, web_server):
    _open(page, web_server.url, "/studies?study=table-4.1")
    cells = page.locator("table.data tbody td").all_inner_texts()
    assert not [c for c in cells if re.search(r"e-1\d", c)], cells
    ripplelab = page.locator("table.data tbody tr", has=page.locator("th", has_text="ripplelab"))
    nums = [c for r in ripplelab.all() for c in r.locator("td").all_inner_texts()[1:]]
    assert nums and set(nums) == {"0"}, nums
    tiny = page.locator("table.data tbody td[title*='round-off']").first
    assert float(tiny.get_attribute("title").split()[0]) != 0.0  # the value itself, kept
    _open(page, web_server.url, "/studies?study=fig-4.7")
    cells = page.locator("table.data tbody td").all_inner_texts()
    assert "1.272e-5" in cells  # a real harmonic of 1e-5 is not round-off
    assert not [c for c in cells if re.search(r"e-1\d", c)], cells
    assert page.watch.problems() == []
