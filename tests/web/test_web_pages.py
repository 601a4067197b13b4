"""Every dashboard page in chromium: it draws its view with no console error, no failed or
refused request and nothing fetched from outside the server, also when every request outside
127.0.0.1 is blocked; its controls are labelled; it fits 1280 and 420 px wide, and on a phone
its navigation shows the current tab and the API docs link. Numbers are shown alike on every
page: integers in full."""

from __future__ import annotations

import pytest
from webkit import (
    CHART_PAGES,
    PAGES,
    Watch,
    draw_all,
    is_local,
    open_page,
    page_url,
    wait_ready,
)

from ripplelab.server import webapp
from ripplelab.server.jobs.kinds import kinds_on_page, result_pages

UNLABELLED = """() => Array.from(document.querySelectorAll('input, select, textarea, button'))
  .filter(e => e.type !== 'hidden' && e.offsetParent !== null)
  .filter(e => !(e.labels && e.labels.length) && !e.getAttribute('aria-label')
               && !e.getAttribute('aria-labelledby')
               && !(e.tagName === 'BUTTON' && e.textContent.trim()))
  .map(e => e.outerHTML.slice(0, 120))"""

OVERFLOW = "(() => document.documentElement.scrollWidth - document.documentElement.clientWidth)()"

CHART_WIDTHS = """() => Array.from(document.querySelectorAll('.js-plotly-plot'))
  .map(e => e.getBoundingClientRect().width)"""


def _no_sideways_scroll(page, width: int) -> None:
    try:
        page.wait_for_function(f"{OVERFLOW} <= 1", timeout=60_000)
    except Exception:
        raise AssertionError(
            f"the page scrolls sideways at {width} px by {page.evaluate(OVERFLOW)} px"
        ) from None


def _check_page(page, url: str, name: str) -> None:
    page.goto(url, wait_until="domcontentloaded")
    wait_ready(page)
    page.wait_for_timeout(300)  # late console errors
    if name in CHART_PAGES or name == "compare":
        draw_all(page)  # those below the fold are drawn as they come near
        n = page.locator(".js-plotly-plot").count()
        assert n > 0, f"/{name} drew no chart"
        # every chart has real data: a trace with points
        empty = page.evaluate(
            """() => Array.from(document.querySelectorAll('.js-plotly-plot'))
              .filter(gd => !(gd._fullData || []).some(t =>
                 (t.x && t.x.length) || (t.y && t.y.length) || (t.z && t.z.length)))
              .map(gd => gd.id)"""
        )
        assert not empty, f"/{name}: charts without data: {empty}"
        assert page.locator(".card .csv").count() >= n  # a CSV download beside each chart
    shown = page.locator(".msg.error:not(:empty)")
    assert shown.count() == 0, shown.all_inner_texts()
    assert page.evaluate(UNLABELLED) == []
    _no_sideways_scroll(page, 1280)
    page.set_viewport_size({"width": 420, "height": 800})
    _no_sideways_scroll(page, 420)  # once plotly's responsive redraw has run
    widths = page.evaluate(CHART_WIDTHS)
    assert all(0 < w <= 420 for w in widths), widths
    page.set_viewport_size({"width": 1280, "height": 800})


def test_the_pages_are_the_servers_and_the_chart_pages_are_among_them():
    """The tests' pages are the server's navigation (its job-kind registry's), and every page
    the tests expect to draw charts on load is one of them."""
    assert PAGES == ("", *webapp.PAGES)
    assert [p for p, _ in webapp.navigation()] == list(PAGES)
    assert CHART_PAGES <= set(PAGES), CHART_PAGES - set(PAGES)


@pytest.mark.parametrize("name", [p.name for p in result_pages()])
def test_a_result_pages_new_job_link_opens_the_form_of_its_first_kind(page, web_server, name):
    """The registry's first kind on a page is the one its "New job" link submits."""
    open_page(page, web_server.url, f"/{name}")
    link = page.locator("#new-link")
    if link.count():
        assert link.get_attribute("href") == f"/jobs?new={kinds_on_page(name)[0]}"
    assert page.watch.problems() == []


@pytest.mark.parametrize("name", PAGES, ids=[p or "home" for p in PAGES])
def test_every_page_draws_without_errors(page, web_server, seeded, name):
    _check_page(page, page_url(web_server.url, name, seeded), name)
    assert page.watch.problems() == []


@pytest.mark.parametrize("name", PAGES, ids=[p or "home" for p in PAGES])
def test_every_page_works_offline(browser, web_server, seeded, name):
    """Every request outside 127.0.0.1 is aborted: the page still draws, and tried none."""
    ctx = browser.new_context(viewport={"width": 1280, "height": 800})
    ctx.set_default_timeout(180_000)
    blocked: list[str] = []

    def gate(route):
        if is_local(route.request.url):
            route.continue_()
        else:
            blocked.append(route.request.url)
            route.abort("internetdisconnected")

    ctx.route("**/*", gate)
    try:
        pg = ctx.new_page()
        watch = Watch(origin=web_server.url).attach(pg)
        _check_page(pg, page_url(web_server.url, name, seeded), name)
        assert blocked == []
        assert watch.problems() == []
    finally:
        ctx.close()


@pytest.mark.parametrize("path", ["/docs", "/redoc"])
def test_api_docs_render_from_local_assets(browser, web_server, path):
    """Swagger UI and ReDoc draw the API's operations with every outside request blocked."""
    ctx = browser.new_context(viewport={"width": 1280, "height": 800})
    blocked: list[str] = []

    def gate(route):
        if is_local(route.request.url):
            route.continue_()
        else:
            blocked.append(route.request.url)
            route.abort()

    ctx.route("**/*", gate)
    try:
        pg = ctx.new_page()
        watch = Watch(origin=web_server.url).attach(pg)
        pg.goto(web_server.url + path, wait_until="load", timeout=180_000)
        pg.get_by_text("/api/v1/jobs/kinds").first.wait_for(state="attached", timeout=180_000)
        pg.wait_for_timeout(500)
        assert blocked == []
        assert watch.problems() == []
    finally:
        ctx.close()


def test_the_url_reproduces_the_view(page, web_server, seeded):
    """A run page opened from its link shows that job; the explorer restores its inputs."""
    jid = seeded["rig_sin"]
    page.goto(f"{web_server.url}/run?job={jid}", wait_until="domcontentloaded")
    wait_ready(page)
    assert page.locator("#job").input_value() == str(jid)
    title = page.locator(".card h3").all_inner_texts()
    assert any(f"job {jid}" in t for t in title), title
    page.goto(
        f"{web_server.url}/explorer?motor=cdu&method=fdm&tau=3&L=9&N=20&overlay=SIN,TDM*",
        wait_until="domcontentloaded",
    )
    wait_ready(page)
    assert page.locator("#method").input_value() == "fdm"
    assert page.locator("#tau").input_value() == "3"
    assert page.locator("#L").input_value() == "9"
    assert page.locator("#ov-sin").is_checked() and page.locator("#ov-tdmstar").is_checked()
    names = page.evaluate(
        "() => document.querySelector('#fig-waveform-chart')._fullData.map(t => t.name)"
    )
    assert any(n.startswith("FDM") for n in names) and any(n.startswith("TDM*") for n in names)
    assert page.watch.problems() == []


def test_integers_are_shown_in_full_and_only_other_numbers_in_exponent_form(page, web_server):
    open_page(page, web_server.url, "/")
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
            open_page(pg, web_server.url, path)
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
