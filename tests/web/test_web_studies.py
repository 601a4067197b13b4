"""The Studies page in chromium: round-off is shown as 0 (the value itself kept in the cell's
title) and small real values are kept."""

from __future__ import annotations

import re

from webkit import open_page


def test_studies_show_round_off_as_zero_and_keep_small_real_values(page, web_server):
    open_page(page, web_server.url, "/studies?study=table-4.1")
    cells = page.locator("table.data tbody td").all_inner_texts()
    assert not [c for c in cells if re.search(r"e-1\d", c)], cells
    ripplelab = page.locator("table.data tbody tr", has=page.locator("th", has_text="ripplelab"))
    nums = [c for r in ripplelab.all() for c in r.locator("td").all_inner_texts()[1:]]
    assert nums and set(nums) == {"0"}, nums
    tiny = page.locator("table.data tbody td[title*='round-off']").first
    assert float(tiny.get_attribute("title").split()[0]) != 0.0  # the value itself, kept
    open_page(page, web_server.url, "/studies?study=fig-4.7")
    cells = page.locator("table.data tbody td").all_inner_texts()
    assert "1.272e-5" in cells  # a real harmonic of 1e-5 is not round-off
    assert not [c for c in cells if re.search(r"e-1\d", c)], cells
    assert page.watch.problems() == []
