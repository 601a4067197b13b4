"""The Compare page in chromium: metrics labelled in words with units (seeds in full), no
empty badge, and the 3D panel only while a rig run is ticked."""

from __future__ import annotations

import re

from webkit import open_page


def test_a_seed_of_1e9_or_more_is_shown_in_full_in_the_metrics(
    page, web_server, seeded, big_seed_rig
):
    job_id, big = big_seed_rig
    open_page(page, web_server.url, f"/compare?jobs={job_id},{seeded['rig_tdm']}")
    page.locator("#tbl-metrics").wait_for()
    seed_row = page.locator(
        "#tbl-metrics tbody tr", has=page.locator("th", has_text=re.compile("^Seed$"))
    )
    cells = seed_row.locator("td").all_inner_texts()
    assert str(big) in cells and "7" in cells, cells
    assert page.watch.problems() == []


def test_compare_labels_metrics_with_units_and_shows_no_empty_badge(page, web_server, seeded):
    open_page(page, web_server.url, f"/compare?jobs={seeded['rig_tdm']},{seeded['rig_sin']}")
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
    open_page(page, web_server.url, f"/compare?calibrations={cals}")
    assert page.locator("#tbl-metrics").is_visible()
    heads = page.locator("#tbl-metrics tbody th").all_inner_texts()
    assert "Cogging estimate RMS (Nm)" in heads, heads
    assert not page.locator("#rig3d").is_visible()
    assert page.locator("#rig3d").bounding_box() is None
    # ticking a rig run brings it back
    page.check(f"#jobs-{seeded['rig_tdm']}")
    page.locator("#rig3d .rig3d").wait_for()
    assert page.watch.problems() == []
