"""Accessibility: axe-core's WCAG 2 A and AA rules find no violation on any dashboard page,
with the seeded server's results drawn (charts, tables, job lists, forms).

axe-core is the npm package pinned in ``tests/web/package.json``; ``make test`` installs it
(``npm ci``) and the test injects its ``axe.min.js`` into each page: nothing is fetched while
the test runs. In CI (``CI=true``) a missing axe-core is a failure, never a skip.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from webkit import PAGES, draw_all, page_url, wait_ready

AXE = Path(__file__).resolve().parent / "node_modules" / "axe-core" / "axe.min.js"

RUN_AXE = """async () => {
  const r = await axe.run(document, {
    runOnly: {type: "tag", values: ["wcag2a", "wcag2aa"]},
    iframes: false,
  });
  return r.violations.map(v => ({
    id: v.id, impact: v.impact, help: v.help,
    nodes: v.nodes.map(n => ({target: n.target.join(" "), summary: n.failureSummary})),
  }));
}"""
"""The violations of the WCAG 2 A and AA rules. The 3D rig's iframe (viser's own client, on
the viewer's port) is left out: it is viser's page, not the dashboard's."""


def _need_axe() -> None:
    if AXE.is_file():
        return
    message = f"axe-core is missing ({AXE}): `make test` installs it (npm ci in tests/web)"
    if os.environ.get("CI"):
        pytest.fail(message)
    pytest.skip(message)


def readable(violations: list[dict]) -> str:
    """The violations one rule a paragraph: its id, impact and help, then each element."""
    lines = []
    for v in violations:
        lines.append(f"{v['id']} ({v['impact']}): {v['help']}, {len(v['nodes'])} elements")
        for n in v["nodes"][:8]:
            summary = " ".join(n["summary"].split())
            lines.append(f"  {n['target']}: {summary[:300]}")
        if len(v["nodes"]) > 8:
            lines.append(f"  ... and {len(v['nodes']) - 8} more")
    return "\n".join(lines)


def axe_violations(page) -> list[dict]:
    """axe-core's WCAG 2 A/AA violations on the page as it is."""
    page.add_script_tag(path=str(AXE))
    return page.evaluate(RUN_AXE)


@pytest.mark.parametrize("name", PAGES, ids=[p or "home" for p in PAGES])
def test_no_page_violates_a_wcag_2_a_or_aa_rule(page, web_server, seeded, name):
    _need_axe()
    page.goto(page_url(web_server.url, name, seeded), wait_until="domcontentloaded")
    wait_ready(page)
    draw_all(page)  # every chart, those below the fold drawn as they come near
    page.wait_for_timeout(500)  # plotly's responsive redraw and late rows
    violations = axe_violations(page)
    assert not violations, f"/{name}:\n{readable(violations)}"
    assert page.watch.problems() == []


def test_a_tolerance_study_on_the_campaign_page_violates_no_rule(page, web_server, seeded):
    """The campaign page's other kind of result (distributions, percentiles)."""
    _need_axe()
    page.goto(f"{web_server.url}/campaign?job={seeded['tolerance']}", wait_until="domcontentloaded")
    wait_ready(page)
    draw_all(page)
    page.wait_for_timeout(500)
    violations = axe_violations(page)
    assert not violations, f"/campaign (tolerance):\n{readable(violations)}"
    assert page.watch.problems() == []
