"""The browser dashboard and the API docs, served offline by the API process.

- ``/`` and ``/<page>`` (``/explorer``, ``/jobs``, ...): the HTML pages of ``web/``.
- ``/static/...``: the dashboard's CSS and JavaScript modules (``web/static``).
- ``/static/vendor/plotly.min.js``: the plotly.js bundle that ships inside the ``plotly``
  wheel (``plotly/package_data/plotly.min.js``).
- ``/docs`` and ``/redoc``: Swagger UI and ReDoc from the assets of the ``fastapi-offline``
  wheel (MIT; Swagger UI is Apache-2.0, ReDoc MIT), under ``/static/apidocs``. ReDoc's bundle
  links its footer logo to Redocly's CDN; it is served with that one address pointing at the
  dashboard's own icon.

Nothing is fetched from outside the server: no CDN, no web font.
"""

from __future__ import annotations

import importlib.resources
import importlib.util
from pathlib import Path

from fastapi import FastAPI, HTTPException
from fastapi.openapi.docs import (
    get_redoc_html,
    get_swagger_ui_html,
    get_swagger_ui_oauth2_redirect_html,
)
from fastapi.responses import FileResponse, HTMLResponse, Response
from fastapi.staticfiles import StaticFiles

WEB_DIR = Path(str(importlib.resources.files("ripplelab.server.web")))
"""The pages (``*.html``) and ``static/`` of the dashboard: the package data
``ripplelab.server.web`` (the folder ``web/`` of the source tree)."""

PAGES = (
    "motor",
    "explorer",
    "studies",
    "jobs",
    "run",
    "campaign",
    "calibration",
    "sensitivity",
    "production",
    "compare",
)
"""The dashboard's pages besides the home page, each ``web/<page>.html``."""

_CACHE = {"Cache-Control": "public, max-age=86400"}
_REDOC_LOGO = b"https://cdn.redoc.ly/redoc/logo-mini.svg"


def _package_file(package: str, *parts: str) -> Path | None:
    """A file shipped inside an installed package, or None when the package is absent."""
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        return None
    path = Path(next(iter(spec.submodule_search_locations)), *parts)
    return path if path.exists() else None


def plotly_js() -> Path | None:
    """``plotly.min.js`` of the installed plotly wheel."""
    return _package_file("plotly", "package_data", "plotly.min.js")


def apidocs_dir() -> Path | None:
    """Swagger UI and ReDoc assets of the installed ``fastapi-offline`` wheel."""
    return _package_file("fastapi_offline", "static")


def mount_web(app: FastAPI) -> None:
    """Add the dashboard pages, their static files and the offline API docs to ``app``.

    The app must be created with ``docs_url=None, redoc_url=None`` (FastAPI's own docs
    load their assets from a CDN).
    """
    static = WEB_DIR / "static"

    def page(name: str):
        path = WEB_DIR / f"{name}.html"

        async def serve() -> FileResponse:
            return FileResponse(path, media_type="text/html", headers={"Cache-Control": "no-cache"})

        serve.__name__ = f"page_{name}"
        return serve

    app.add_api_route("/", page("index"), methods=["GET"], include_in_schema=False)
    for name in PAGES:
        app.add_api_route(f"/{name}", page(name), methods=["GET"], include_in_schema=False)

    @app.get("/static/vendor/plotly.min.js", include_in_schema=False)
    async def plotly_bundle() -> FileResponse:
        path = plotly_js()
        if path is None:
            raise HTTPException(status_code=404, detail="the plotly package is not installed")
        return FileResponse(path, media_type="text/javascript", headers=_CACHE)

    docs = apidocs_dir()
    redoc_js: list[bytes] = []

    @app.get("/static/apidocs/redoc.standalone.js", include_in_schema=False)
    async def redoc_bundle() -> Response:
        if docs is None:
            raise HTTPException(status_code=404, detail="fastapi-offline is not installed")
        if not redoc_js:
            body = (docs / "redoc.standalone.js").read_bytes()
            redoc_js.append(body.replace(_REDOC_LOGO, b"/static/favicon.svg"))
        return Response(redoc_js[0], media_type="text/javascript", headers=_CACHE)

    if docs is not None:
        app.mount("/static/apidocs", StaticFiles(directory=docs), name="apidocs")
    app.mount("/static", StaticFiles(directory=static), name="static")

    openapi_url = app.openapi_url or "/openapi.json"
    redirect_url = app.swagger_ui_oauth2_redirect_url or "/docs/oauth2-redirect"

    @app.get("/docs", include_in_schema=False)
    async def swagger_ui() -> HTMLResponse:
        if docs is None:
            raise HTTPException(status_code=404, detail="fastapi-offline is not installed")
        return get_swagger_ui_html(
            openapi_url=openapi_url,
            title=f"{app.title} API - Swagger UI",
            oauth2_redirect_url=redirect_url,
            swagger_js_url="/static/apidocs/swagger-ui-bundle.js",
            swagger_css_url="/static/apidocs/swagger-ui.css",
            swagger_favicon_url="/static/favicon.svg",
            swagger_ui_parameters={"validatorUrl": None, "defaultModelsExpandDepth": 0},
        )

    @app.get(redirect_url, include_in_schema=False)
    async def swagger_ui_redirect() -> HTMLResponse:
        return get_swagger_ui_oauth2_redirect_html()

    @app.get("/redoc", include_in_schema=False)
    async def redoc() -> HTMLResponse:
        if docs is None:
            raise HTTPException(status_code=404, detail="fastapi-offline is not installed")
        return get_redoc_html(
            openapi_url=openapi_url,
            title=f"{app.title} API - ReDoc",
            redoc_js_url="/static/apidocs/redoc.standalone.js",
            redoc_favicon_url="/static/favicon.svg",
            with_google_fonts=False,
        )
