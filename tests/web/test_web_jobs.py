"""The Jobs page in chromium: forms generated from the kinds' schemas submit real jobs, the
progress bar follows the job's server-sent events, and cancel reaches a running job."""

from __future__ import annotations

import re
import time

import httpx
from srvkit import API
from webkit import wait_ready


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


def _row(page, job_id: int):
    return page.locator(f"tr[data-job-id='{job_id}']")


def test_a_job_from_its_form_succeeds_with_its_progress_bar_moving(page, web_server):
    _open_form(page, web_server.url, "selftest")
    # the form is the kind's schema: its fields with their defaults and limits
    assert page.locator("#f-selftest-n").input_value() == "1000"
    assert page.locator("#f-selftest-steps").get_attribute("max") == "10000"
    page.fill("#f-selftest-duration_s", "6")
    page.fill("#f-selftest-steps", "30")
    job_id = _submit(page)
    bar = _row(page, job_id).locator("[role=progressbar]")
    seen: list[float] = []
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline:
        state = _row(page, job_id).get_attribute("data-state")
        value = bar.get_attribute("aria-valuenow")
        if value is not None and (not seen or float(value) != seen[-1]):
            seen.append(float(value))
        if state in ("succeeded", "failed", "cancelled"):
            break
        page.wait_for_timeout(100)
    assert _row(page, job_id).locator(".state").inner_text() == "succeeded"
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
    row = _row(page, job_id)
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
    row = _row(page, job_id)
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
