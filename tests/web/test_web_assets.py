"""The dashboard's files as the server serves them: pages at /, plotly from the plotly wheel
and its cartesian bundle from web/static/vendor, Swagger UI and ReDoc from local assets, and
nothing in them that names another host."""

from __future__ import annotations

import json
import posixpath
import re

import pytest
from fastapi.testclient import TestClient

from ripplelab.server.config import Settings
from ripplelab.server.main import create_app
from ripplelab.server.webapp import PAGES, PLOTLY_2D, WEB_DIR, plotly_js

EXTERNAL = re.compile(r"""(?:src|href)\s*=\s*["']?(?:https?:)?//""", re.I)


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    settings = Settings(data_dir=tmp_path_factory.mktemp("assets") / "data", executor="thread")
    with TestClient(create_app(settings)) as c:
        yield c


@pytest.mark.parametrize("path", ["/", *(f"/{p}" for p in PAGES)])
def test_pages_are_html_that_load_only_local_files(client, path):
    r = client.get(path)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    assert not EXTERNAL.search(r.text), path
    for ref in re.findall(r"""(?:src|href)="(/[^"]+)\"""", r.text):
        assert client.get(ref).status_code == 200, ref


def test_plotly_is_the_bundle_of_the_plotly_wheel(client):
    r = client.get("/static/vendor/plotly.min.js")
    assert r.status_code == 200 and "javascript" in r.headers["content-type"]
    assert r.content == plotly_js().read_bytes()


VERSION = re.compile(rb"plotly\.js (?:\(cartesian - minified\) )?v(\d+\.\d+\.\d+)")


def _plotly_version(js: bytes) -> str:
    return VERSION.search(js[:400])[1].decode()


def test_the_cartesian_bundle_is_the_vendored_one_of_the_wheels_plotly_js_version(client):
    """The 2D charts' bundle is served from web/static/vendor with its licence beside it,
    and is the plotly.js version of the wheel's full bundle (a page draws its 2D and 3D
    charts with the same plotly.js)."""
    r = client.get("/static/vendor/plotly-cartesian.min.js")
    assert r.status_code == 200 and "javascript" in r.headers["content-type"]
    assert r.content == PLOTLY_2D.read_bytes()
    assert "max-age" in r.headers["cache-control"]
    assert _plotly_version(r.content) == _plotly_version(plotly_js().read_bytes())
    licence = (PLOTLY_2D.parent / "plotly-cartesian.LICENSE").read_text()
    assert "MIT License" in licence and "Plotly" in licence


@pytest.mark.parametrize("path", ["/docs", "/redoc"])
def test_api_docs_use_local_assets(client, path):
    r = client.get(path)
    assert r.status_code == 200
    assert not EXTERNAL.search(r.text)
    assets = re.findall(r"""(?:src|href)=["'](/static/[^"']+)""", r.text)
    assert assets
    for a in assets:
        body = client.get(a)
        assert body.status_code == 200, a
        assert b"cdn.redoc.ly" not in body.content and b"cdn.jsdelivr.net" not in body.content


def test_every_module_the_pages_import_is_served(client):
    """Each module and each module it imports is served: files of ``web/static/js`` and the
    registry's ``site.js``, which the server generates."""
    for js in (WEB_DIR / "static" / "js").rglob("*.js"):
        url = "/" + js.relative_to(WEB_DIR).as_posix()
        assert client.get(url).status_code == 200, url
        for imp in re.findall(r"""from\s+["'](\.{1,2}/[^"']+)["']""", js.read_text()):
            target = posixpath.normpath(posixpath.join(posixpath.dirname(url), imp))
            r = client.get(target)
            assert r.status_code == 200 and "javascript" in r.headers["content-type"], (url, imp)


IMPORT = re.compile(r"""^\s*(?:import|export)\s[^;]*?from\s+["'](\.{1,2}/[^"']+)["']""", re.M)


def _imports(url: str) -> set[str]:
    """Every module that the module at ``url`` imports, directly or not."""
    seen: set[str] = set()
    todo = [url]
    while todo:
        u = todo.pop()
        if u in seen:
            continue
        seen.add(u)
        if u != "/static/js/site.js":  # generated, imports nothing
            text = (WEB_DIR / u.lstrip("/")).read_text()
            todo += [
                posixpath.normpath(posixpath.join(posixpath.dirname(u), i))
                for i in IMPORT.findall(text)
            ]
    return seen - {url}


@pytest.mark.parametrize("name", ["index", *PAGES])
def test_each_page_preloads_every_module_it_imports(client, name):
    """A page as served names each module of its import graph (``modulepreload``): the
    browser asks for them at once instead of one level of imports after another; a second
    load with the page's ETag is a 304."""
    r = client.get("/" if name == "index" else f"/{name}")
    (page_module,) = re.findall(r'<script type="module" src="([^"]+)"', r.text)
    preloaded = re.findall(r'<link rel="modulepreload" href="([^"]+)"', r.text)
    # site.js at its versioned URL, where the page's import map sends the modules' imports
    (imap,) = re.findall(r'<script type="importmap">([^<]+)</script>', r.text)
    site = json.loads(imap)["imports"]["/static/js/site.js"]
    assert site in preloaded and site.startswith("/static/js/site.js?v="), name
    assert r.text.index("importmap") < r.text.index('type="module"'), name
    paths = [u.split("?")[0] for u in preloaded]
    assert sorted(paths) == sorted(_imports(page_module)), name
    fixed = client.get(site)
    assert (
        "immutable" in fixed.headers["cache-control"]
        and fixed.text == client.get("/static/js/site.js").text
    )
    again = client.get(r.url, headers={"If-None-Match": r.headers["etag"]})
    assert again.status_code == 304


def test_site_js_is_the_registrys_and_no_file_shadows_it(client):
    """``/static/js/site.js`` exports what the pages import from it, generated by the server."""
    assert not (WEB_DIR / "static" / "js" / "site.js").exists()
    body = client.get("/static/js/site.js").text
    for name in ("PAGES", "RESULT_PAGE", "PAGE_KINDS", "KINDS"):
        assert f"export const {name} = " in body, name


def test_the_api_keeps_its_json_404(client):
    r = client.get("/no-such-page")
    assert r.status_code == 404 and r.json() == {"detail": "Not Found"}
