"""/docs works on a LAN without internet: Swagger UI is served by the server itself."""

from __future__ import annotations

import re

from factories import refused


def test_docs_page_loads_its_assets_from_this_server(client):
    page = client.get("/docs")
    assert page.status_code == 200 and "swagger-ui" in page.text and "/openapi.json" in page.text
    urls = re.findall(r"""(?:src|href)=['"]([^'"]+)['"]""", page.text)
    assert urls and all(u.startswith("/") for u in urls), urls  # nothing from a CDN
    for u in urls:
        r = client.get(u)
        assert r.status_code == 200 and len(r.content) > 500, u
    refused(client.get("/docs/assets/index.html"), 404, "no docs asset 'index.html'")  # only the page's own files
    assert client.get("/openapi.json").json()["info"]["title"] == "kinegraph"


def test_every_route_reads_as_a_sentence_in_the_docs(client):
    ops = [op for path in client.get("/openapi.json").json()["paths"].values() for op in path.values()]
    assert len(ops) > 30
    for op in ops:  # the one-line docstring is the summary shown in the collapsed list
        assert op["summary"] and op["summary"] == op["description"].strip().splitlines()[0].strip(), op


def test_the_public_package_route_describes_its_caching_as_served(client):
    op = client.get("/openapi.json").json()["paths"]["/api/v1/public/{token}/package/{name}"]["get"]
    assert "long-lived" not in op["summary"] and "revalidate" in op["summary"]  # served as 'public, no-cache'
