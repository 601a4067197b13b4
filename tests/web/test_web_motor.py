"""The Motor page in chromium: the side panel scrolls within the window, so that its forms'
buttons stay reachable, and the harmonics form shows the fields of the chosen back EMF only."""

from __future__ import annotations

from webkit import open_page


def test_the_motor_side_panel_scrolls_within_the_window_so_create_and_preview_are_reachable(
    page, web_server
):
    open_page(page, web_server.url, "/motor")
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
    open_page(page, web_server.url, "/motor")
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
