"""The dashboard's files as the server serves them: pages at /, plotly from the plotly wheel,
Swagger UI and ReDoc from local assets, and nothing in them that names another host."""

from __future__ import annotations

import re

import pytest
from fastapi.testclient import TestClient

from ripplelab.server.config import Settings
from ripplelab.server.main import create_app
from ripplelab.server.webapp import PAGES, WEB_DIR, plotly_js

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
    for js in (WEB_DIR / "static" / "js").rglob("*.js"):
        rel = js.relative_to(WEB_DIR).as_posix()
        assert client.get(f"/{rel}").status_code == 200, rel
        for imp in re.findall(r"""from\s+["'](\.{1,2}/[^"']+)["']""", js.read_text()):
            assert (js.parent / imp).resolve().is_file(), (rel, imp)


def test_the_api_keeps_its_json_404(client):
    r = client.get("/no-such-page")
    assert r.status_code == 404 and r.json() == {"detail": "Not Found"}
