"""Issue 13, case 10: security headers on every HTML page (editor, viewer, /docs) and nosniff on
every answer. The browser tests (tests/web: editor.browser, kiosk.browser, viewer.browser) prove
that the editor and the viewer work under the policy with no violation reported."""

from __future__ import annotations

import base64
import hashlib
import os
import re

import pytest
from fastapi.testclient import TestClient

from factories import auth, make_settings
from kgtest import REPO



def _sha(script: str) -> str:
    return "'sha256-" + base64.b64encode(hashlib.sha256(script.encode()).digest()).decode() + "'"


def _assert_page(r, scripts: list[str]) -> dict[str, str]:
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html"), r.text[:200]
    csp = r.headers["content-security-policy"]
    policy = {d.split()[0]: d.split()[1:] for d in csp.split("; ")}
    assert policy["default-src"] == ["'self'"] and policy["frame-ancestors"] == ["'none'"]
    assert policy["object-src"] == ["'none'"] and policy["base-uri"] == ["'self'"]
    assert sorted(policy["script-src"]) == sorted(["'self'", *{_sha(s) for s in scripts}])
    # styles: this origin, and by hash the one stylesheet cytoscape inserts into the editor
    assert sorted(policy["style-src"]) == sorted(["'self'", _sha(".__________cytoscape_container { position: relative; }")])
    assert "unsafe-inline" not in csp and "unsafe-eval" not in csp
    assert r.headers["x-frame-options"] == "DENY"
    assert r.headers["x-content-type-options"] == "nosniff"
    assert r.headers["referrer-policy"] == "no-referrer"
    return policy


def _inline_scripts(html: str) -> list[str]:
    return re.findall(r"<script\b(?![^>]*\bsrc=)[^>]*>(.*?)</script>", html, re.S)


@pytest.fixture
def real_client(tmp_path):
    """The app serving the repository's editor (frontend/) and viewer (viewer/)."""
    from kinegraph.app import create_app

    s = make_settings(tmp_path).model_copy(update={"viewer_dir": REPO / "viewer", "frontend_dir": REPO / "frontend"})
    with TestClient(create_app(s, runner="inline")) as c:
        yield c


def test_the_editor_viewer_and_docs_pages_carry_a_policy_allowing_their_own_inline_scripts_only(real_client):
    editor_html = (REPO / "frontend" / "index.html").read_text()
    viewer_html = (REPO / "viewer" / "index.html").read_text()
    assert _inline_scripts(editor_html) and _inline_scripts(viewer_html)  # their import maps
    for path in ("/", "/library", "/index.html"):
        r = real_client.get(path)
        policy = _assert_page(r, _inline_scripts(editor_html))
        assert "blob:" in policy["img-src"] and policy["connect-src"] == ["'self'"]
        assert r.headers["cache-control"] == "no-cache"
    for path in ("/v/some-share-token", "/v/index.html"):
        policy = _assert_page(real_client.get(path), _inline_scripts(viewer_html))
        assert "'self'" in policy["worker-src"]
    docs = real_client.get("/docs")
    scripts = _inline_scripts(docs.text)
    assert scripts and "SwaggerUIBundle" in scripts[-1]
    _assert_page(docs, scripts)


def test_every_answer_is_nosniff_and_other_html_gets_the_strict_policy(real_client, tmp_path):
    for path, status in (("/api/v1/tokens/me", 401), ("/healthz", 200), ("/src/app.js", 200), ("/v/sw.js", 200),
                         ("/api/v1/nothing", 404)):
        r = real_client.get(path)
        assert r.status_code == status and r.headers["x-content-type-options"] == "nosniff", path
        assert r.headers["referrer-policy"] == "no-referrer"
        assert "content-security-policy" not in r.headers  # a policy is about documents, not data
    r = real_client.get("/api/v1/tokens/me", headers=auth())
    assert r.status_code == 200 and r.headers["x-content-type-options"] == "nosniff"


def test_a_page_without_its_own_policy_and_an_edited_page(tmp_path):
    """The built-in page of a server without the editor gets the strict default; an edited
    index.html is hashed again (its old inline script no longer allowed)."""
    from kinegraph.app import create_app

    front = tmp_path / "frontend"
    s = make_settings(tmp_path)
    with TestClient(create_app(s, runner="inline")) as c:
        r = c.get("/")
        assert "The editor is not installed here" in r.text
        _assert_page(r, [])
        front.mkdir()
        (front / "index.html").write_text("<!doctype html><script>window.a = 1</script><p>one</p>")
        _assert_page(c.get("/"), ["window.a = 1"])
        (front / "index.html").write_text("<!doctype html><script type=importmap>{}</script><p>two, longer</p>")
        st = (front / "index.html").stat()
        os.utime(front / "index.html", ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
        r = c.get("/")
        assert "two" in r.text
        policy = _assert_page(r, ["{}"])
        assert _sha("window.a = 1") not in policy["script-src"]
