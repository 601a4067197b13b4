"""The Campaign page in chromium: charts that share a card with a chooser keep each member's
own title and thesis figure."""

from __future__ import annotations

from webkit import open_page


def test_a_chosen_surface_carries_its_own_thesis_figure(page, web_server, seeded):
    """The campaign's surfaces share a card with a chooser: choosing the calibrated TDM
    surface shows fig. 7.25 in the card's badge as in its title (it kept fig. 7.24's)."""
    open_page(page, web_server.url, f"/campaign?job={seeded['campaign']}")
    card = page.locator("section.card", has=page.locator("select.chooser[id*=surface]"))
    chooser = card.locator("select.chooser")
    value = next(
        v
        for v in chooser.locator("option").evaluate_all("os => os.map(o => o.value)")
        if v == "surface_calibrated_TDM"
    )
    chooser.select_option(value)
    assert "fig. 7.25" in card.locator("h3").inner_text()
    assert card.locator(".badge").inner_text() == "fig. 7.25"
    assert page.watch.problems() == []
