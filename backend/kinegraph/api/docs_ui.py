"""The OpenAPI page at ``/docs``, served from this server alone.

FastAPI's default page loads Swagger UI from a CDN, so on a kiosk LAN without internet ``/docs``
stayed blank. Here the Swagger UI files come from the ``swagger-ui-bundle-v2`` package and are
served under ``/docs/assets/``.
"""

from __future__ import annotations

from fastapi import FastAPI, HTTPException
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse

from kinegraph.security_headers import page_headers

ASSETS = "/docs/assets"
#: the only files the page needs (nothing else of the package is served)
_FILES = {"swagger-ui-bundle.js", "swagger-ui.css", "favicon-32x32.png"}


def install_docs(app: FastAPI) -> None:
    """Add ``GET /docs`` and its assets to ``app`` (created with ``docs_url=None``).

    Each operation's summary is the first line of its docstring, so the collapsed list in /docs reads as sentences
    ("Upload a motion file ...") rather than function names ("Upload").
    """
    from swagger_ui_bundle import swagger_ui_path

    plain_openapi = app.openapi

    def openapi() -> dict:
        if app.openapi_schema is None:
            schema = plain_openapi()
            for ops in schema.get("paths", {}).values():
                for op in ops.values():
                    if isinstance(op, dict) and op.get("description"):
                        op["summary"] = op["description"].strip().splitlines()[0].strip()
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi

    @app.get("/docs", include_in_schema=False)
    def docs() -> HTMLResponse:
        """Swagger UI of the OpenAPI schema, with local assets (its inline start-up script allowed by hash)."""
        page = get_swagger_ui_html(openapi_url=app.openapi_url or "/openapi.json", title=f"{app.title} - API",
                                   swagger_js_url=f"{ASSETS}/swagger-ui-bundle.js",
                                   swagger_css_url=f"{ASSETS}/swagger-ui.css",
                                   swagger_favicon_url=f"{ASSETS}/favicon-32x32.png")
        page.headers.update(page_headers(bytes(page.body).decode("utf-8")))
        return page

    @app.get(ASSETS + "/{name}", include_in_schema=False)
    def docs_asset(name: str) -> FileResponse:
        """One Swagger UI file."""
        if name not in _FILES:
            raise HTTPException(404, f"no docs asset {name!r}")
        return FileResponse(f"{swagger_ui_path}/{name}", headers={"Cache-Control": "public, max-age=86400"})
