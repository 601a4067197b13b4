"""Fixtures of the browser tests: a real server seeded with results, Debian's chromium.

In CI (``CI=true``) a missing chromium is a failure, never a skip: ``make test`` installs it.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from webkit import Watch, chromium_path, launch, post_job, seed, start_server, wait_job  # noqa: E402


def _need_browser() -> None:
    if chromium_path() is not None:
        return
    if os.environ.get("CI"):
        pytest.fail("chromium is missing: `make test` installs it with apt (make chromium)")
    pytest.skip("chromium is not installed: run `make chromium`")


@pytest.fixture(scope="session")
def web_server(tmp_path_factory):
    """One ``ripplelab serve`` for the browser tests (a process pool of 2 workers)."""
    _need_browser()
    server = start_server(tmp_path_factory.mktemp("web") / "data")
    yield server
    server.stop()


@pytest.fixture(scope="session")
def seeded(web_server, tmp_path_factory) -> dict[str, int]:
    """The ids of the seed results (rig runs, campaign, tolerance, sensitivity, calibration)."""
    return seed(web_server.url, tmp_path_factory.mktemp("seed"))


BIG_SEED = 1472345678
"""A seed of 1e9 or more: shown in full, never in exponent form."""


@pytest.fixture(scope="session")
def big_seed_rig(web_server) -> tuple[int, int]:
    """A rig run of seed :data:`BIG_SEED`: (its job id, the seed)."""
    body = {"kind": "rig", "params": {"method": "tdm", "tau_ref": 2.0, "f_hz": 1.0, "revs": 1}}
    job_id = post_job(web_server.url, {**body, "seed": BIG_SEED})
    assert wait_job(web_server.url, job_id)["state"] == "succeeded"
    return job_id, BIG_SEED


@pytest.fixture(scope="session")
def browser():
    _need_browser()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = launch(p)
        yield b
        b.close()


@pytest.fixture(scope="session")
def context(browser):
    """One browsing context for the session: plotly.min.js is parsed once and cached."""
    ctx = browser.new_context(viewport={"width": 1280, "height": 800}, accept_downloads=True)
    ctx.set_default_timeout(120_000)
    yield ctx
    ctx.close()


@pytest.fixture
def page(context, web_server) -> Iterator:
    """A fresh tab; ``page.watch`` collects console errors and failed requests."""
    pg = context.new_page()
    pg.watch = Watch(origin=web_server.url).attach(pg)
    yield pg
    pg.close()
