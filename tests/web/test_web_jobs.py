"""The Jobs page in chromium: forms generated from the kinds' schemas submit real jobs, labelled
in words with units, and a refused one marks each field; the progress bar follows the job's
server-sent events while its row keeps what it knows and the message under Submit follows the
job; cancel reaches a running job; filters are in the URL and say when nothing matches; on a
phone the table scrolls in its card."""

from __future__ import annotations

import re
import time

import httpx
from srvkit import API
from webkit import job_row, open_page, post_job, wait_job, wait_ready

from ripplelab.server import webapp
from ripplelab.server.jobs.kinds import kinds_on_page


def _open_form(page, base: str, kind: str) -> None:
    page.goto(f"{base}/jobs?new={kind}", wait_until="domcontentloaded")
    wait_ready(page)
    assert page.locator("#kind").input_value() == kind


def _submit(page) -> int:
    page.click("#submit")
    page.wait_for_function(
        "() => /Job #\\d+ (queued|running|succeeded|failed|cancelled)/"
        ".test(document.querySelector('#submit-msg').textContent)"
    )
    return int(re.search(r"#(\d+)", page.inner_text("#submit-msg")).group(1))


def test_without_a_kind_in_the_url_the_form_is_the_next_steps_kind(page, web_server):
    """The form opens on the kind submitted by the first result page after Jobs in the
    navigation (the registry's): a rig run, for the Run page."""
    nav = [p for p, _ in webapp.navigation()]
    after = next(p for p in nav[nav.index("jobs") + 1 :] if kinds_on_page(p))
    open_page(page, web_server.url, "/jobs")
    assert page.locator("#kind").input_value() == kinds_on_page(after)[0] == "rig"
    assert page.watch.problems() == []


def test_a_job_from_its_form_succeeds_with_its_progress_bar_moving(page, web_server):
    _open_form(page, web_server.url, "selftest")
    # the form is the kind's schema: its fields with their defaults and limits
    assert page.locator("#f-selftest-n").input_value() == "1000"
    assert page.locator("#f-selftest-steps").get_attribute("max") == "10000"
    page.fill("#f-selftest-duration_s", "6")
    page.fill("#f-selftest-steps", "30")
    job_id = _submit(page)
    bar = job_row(page, job_id).locator("[role=progressbar]")
    seen: list[float] = []
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline:
        state = job_row(page, job_id).get_attribute("data-state")
        value = bar.get_attribute("aria-valuenow")
        if value is not None and (not seen or float(value) != seen[-1]):
            seen.append(float(value))
        if state in ("succeeded", "failed", "cancelled"):
            break
        page.wait_for_timeout(100)
    assert job_row(page, job_id).locator(".state").inner_text() == "succeeded"
    assert seen[-1] == 100.0
    inside = [v for v in seen if 0.0 < v < 100.0]
    assert len(inside) >= 2, seen  # the bar moved through intermediate values
    assert seen == sorted(seen)
    job = httpx.get(f"{web_server.url}{API}/jobs/{job_id}").json()
    assert job["params"]["duration_s"] == 6.0 and job["params"]["steps"] == 30
    assert page.watch.problems() == []


def test_a_rig_run_from_its_form_succeeds_and_opens_on_the_run_page(page, web_server):
    _open_form(page, web_server.url, "rig")
    page.select_option("#f-rig-method", "tdm")
    page.fill("#f-rig-tau_ref", "1.5")
    page.fill("#f-rig-f_hz", "0.5")
    page.fill("#f-rig-revs", "1")
    job_id = _submit(page)
    row = job_row(page, job_id)
    row.locator(".state", has_text="succeeded").wait_for(timeout=240_000)
    row.get_by_role("link", name="View").click()
    page.wait_for_url(re.compile(rf"/run\?job={job_id}"))
    wait_ready(page)
    assert page.locator(".js-plotly-plot").count() > 0
    assert page.watch.problems() == []


def test_a_refused_form_shows_the_api_message(page, web_server):
    _open_form(page, web_server.url, "rig")
    page.fill("#f-rig-tau_ref", "")  # required
    page.click("#submit")
    msg = page.locator("#submit-msg.error")
    msg.wait_for()
    assert "tau_ref" in msg.inner_text()


def test_cancelling_a_running_job_shows_cancelled(page, web_server):
    _open_form(page, web_server.url, "selftest")
    page.fill("#f-selftest-duration_s", "120")
    job_id = _submit(page)
    row = job_row(page, job_id)
    row.locator(".state", has_text="running").wait_for(timeout=120_000)
    row.get_by_role("button", name=f"Cancel job {job_id}").click()
    row.locator(".state", has_text="cancelled").wait_for(timeout=120_000)
    assert httpx.get(f"{web_server.url}{API}/jobs/{job_id}").json()["state"] == "cancelled"
    assert row.get_by_role("button", name=f"Cancel job {job_id}").count() == 0


def test_filters_are_in_the_url(page, web_server, seeded):
    page.goto(f"{web_server.url}/jobs?state=succeeded&kind=rig", wait_until="domcontentloaded")
    wait_ready(page)
    assert page.locator("#st-succeeded").is_checked()
    kinds = page.locator("#jobs tbody tr td:nth-child(2)").all_inner_texts()
    states = page.locator("#jobs tbody tr .state").all_inner_texts()
    assert kinds and set(kinds) == {"rig"} and set(states) == {"succeeded"}
    page.uncheck("#st-succeeded")
    page.wait_for_function("() => !location.search.includes('state=')")
    assert "kind=rig" in page.url


def test_a_running_job_keeps_its_kind_created_and_duration_and_the_submit_message_follows_it(
    page, web_server
):
    open_page(page, web_server.url, "/jobs?new=selftest")
    page.fill("#f-selftest-duration_s", "8")
    page.fill("#f-selftest-steps", "40")
    page.click("#submit")
    msg = page.locator("#submit-msg")
    page.wait_for_function(
        "() => /Job #\\d+/.test(document.querySelector('#submit-msg').textContent)"
    )
    job_id = int(re.search(r"#(\d+)", msg.inner_text()).group(1))
    row = job_row(page, job_id)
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
    open_page(page, web_server.url, "/jobs?new=rig")
    page.select_option("#f-rig-method", "sin")
    page.fill("#f-rig-tau_ref", "1")
    page.fill("#f-rig-f_hz", "1")
    page.fill("#f-rig-revs", "1")
    page.click("#submit")
    page.wait_for_function(
        "() => /Job #\\d+/.test(document.querySelector('#submit-msg').textContent)"
    )
    job_id = int(re.search(r"#(\d+)", page.inner_text("#submit-msg")).group(1))
    row = job_row(page, job_id)
    row.locator(".state", has_text="succeeded").wait_for(timeout=240_000)
    assert row.locator("td").nth(0).inner_text() == "rig"
    assert row.get_by_role("link", name="View").get_attribute("href") == f"/run?job={job_id}"
    page.get_by_role("link", name="View its results").wait_for()
    assert page.watch.problems() == []


def test_a_filter_with_no_match_says_so_and_the_message_goes_when_jobs_match(
    page, web_server, seeded
):
    open_page(page, web_server.url, "/jobs?state=cancelled&kind=production")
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


def test_on_a_phone_the_jobs_table_scrolls_in_its_card_with_messages_on_one_line(
    browser, web_server, seeded
):
    failed = post_job(
        web_server.url, {"kind": "selftest", "params": {"fail": True, "duration_s": 0.2}}
    )
    error = wait_job(web_server.url, failed)["error"]
    assert error
    ctx = browser.new_context(viewport={"width": 400, "height": 800})
    ctx.set_default_timeout(120_000)
    try:
        pg = ctx.new_page()
        open_page(pg, web_server.url, "/jobs")
        cell = job_row(pg, failed).locator("td.message")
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
        view = job_row(pg, seeded["rig_tdm"]).get_by_role("link", name="View")
        box = view.bounding_box()
        assert box["x"] >= 0 and box["x"] + box["width"] <= 400, box
    finally:
        ctx.close()


def _labels(page) -> list[str]:
    return page.locator("#kind-fields label, #kind-fields legend").all_inner_texts()


def test_the_job_forms_label_fields_in_words_with_units(page, web_server):
    open_page(page, web_server.url, "/jobs?new=rig")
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
    open_page(page, web_server.url, "/jobs")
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
    open_page(page, web_server.url, "/jobs?new=campaign")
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
