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


def test_a_map_opens_its_3d_surface_on_demand(page, web_server, seeded):
    """The speed × torque card draws a map (a heatmap, 2D, with the cartesian plotly.js);
    its "3D view" button draws the same grid as a 3D surface in the card (the full
    plotly.js, WebGL), for the member chosen, and draws the map again when released."""
    open_page(page, web_server.url, f"/campaign?job={seeded['campaign']}")
    card = page.locator("section.card", has=page.locator("select.chooser[id*=surface]"))
    card.scroll_into_view_if_needed()
    chart = card.locator(".chart")
    types = "c => c._fullData.map(t => t.type)"
    page.wait_for_function(
        "c => c._fullData && c._fullData.length", arg=chart.element_handle(), timeout=60_000
    )
    assert chart.evaluate(types) == ["heatmap"]
    z = "c => Array.from(c._fullData[0].z, row => Array.from(row)).flat()"
    z_map = chart.evaluate(z)
    button = card.locator("button.alt")
    assert button.inner_text() == "3D view" and button.get_attribute("aria-pressed") == "false"
    button.click()
    page.wait_for_function(
        "c => c._fullData && c._fullData[0].type === 'surface' && c.querySelector('canvas')",
        arg=chart.element_handle(),
        timeout=120_000,
    )
    assert button.get_attribute("aria-pressed") == "true"
    assert "in 3D" in card.locator("h3").inner_text()
    assert chart.evaluate(z) == z_map and z_map  # the same grid
    # another member is drawn in 3D too
    card.locator("select.chooser").select_option("surface_calibrated_TDM")
    page.wait_for_function(
        "c => c._fullData[0].type === 'surface' && c._fullData[0].name.includes('calibrated')"
        " && !c._fullData[0].name.includes('uncalibrated')",
        arg=chart.element_handle(),
        timeout=120_000,
    )
    assert card.locator(".badge").inner_text() == "fig. 7.25"
    button.click()
    page.wait_for_function(
        "c => c._fullData[0].type === 'heatmap'", arg=chart.element_handle(), timeout=60_000
    )
    assert button.get_attribute("aria-pressed") == "false"
    assert page.watch.problems() == []
