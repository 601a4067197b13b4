"""The Run page in chromium: a rig run's parameters with its seed in full, and a job of
another kind said to be one, with a link to the page that shows it."""

from __future__ import annotations

import re

from webkit import open_page


def test_a_seed_of_1e9_or_more_is_shown_in_full(page, web_server, big_seed_rig):
    job_id, big = big_seed_rig
    open_page(page, web_server.url, f"/run?job={job_id}")
    info = page.locator("#job-info").inner_text()
    assert str(big) in info and "e+" not in info
    assert page.watch.problems() == []


def test_the_run_page_says_a_campaign_is_not_a_rig_run_and_links_its_page(page, web_server, seeded):
    jid = seeded["campaign"]
    open_page(page, web_server.url, f"/run?job={jid}")
    msg = page.locator("#msg")
    # the kinds in words, from their titles in the registry ("a chapter 7 campaign")
    assert re.search(rf"Job {jid} is a [\w ]*campaign, not a rig run\.", msg.inner_text())
    assert msg.get_by_role("link").get_attribute("href") == f"/campaign?job={jid}"
    assert page.locator(".js-plotly-plot").count() == 0
    assert not page.locator("#rig3d").is_visible()
    assert page.watch.problems() == []
