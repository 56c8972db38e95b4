"""Publishing: share links, QR codes, and the viewer's public routes (ETag, 304, gzip, 404/410)."""

from __future__ import annotations

import gzip
import io

from PIL import Image

from factories import add_version, auth, make_animation, refused

PKG = {"manifest.json": b'{"format": "kinegraph.viewer/1", "blocks": ["b000.bin"]}', "b000.bin": bytes(range(256)) * 40}


def _published(client):
    anim = make_animation(client)
    vid = add_version(client.app, anim["id"], package=PKG)
    share = client.post("/api/v1/shares", json={"animation_id": anim["id"]}, headers=auth())
    assert share.status_code == 201, share.text
    return anim, vid, share.json()


def test_share_has_viewer_url_and_qr_codes(client):
    anim, vid, share = _published(client)
    assert share["url"] == f"http://kiosk.test:8000/v/{share['token']}" and share["version_id"] == vid
    png = client.get(share["qr_png_url"], headers=auth())
    assert png.status_code == 200 and png.headers["content-type"] == "image/png"
    img = Image.open(io.BytesIO(png.content))
    assert img.size[0] == img.size[1] > 100
    svg = client.get(share["qr_svg_url"], headers=auth())
    assert svg.status_code == 200 and svg.text.lstrip().startswith("<svg")


def test_publishing_an_unbuilt_animation_is_409(client):
    anim = make_animation(client)
    r = client.post("/api/v1/shares", json={"animation_id": anim["id"]}, headers=auth())
    assert r.status_code == 409 and "build" in r.json()["detail"]


def test_public_animation_and_package_with_etag_gzip_and_cache_control(client):
    anim, vid, share = _published(client)
    tok = share["token"]
    pub = client.get(f"/api/v1/public/{tok}").json()
    assert pub["name"] == "anim" and pub["motions"] == [{"id": "m1", "name": "swing"}]
    assert pub["manifest_url"] == f"/api/v1/public/{tok}/package/manifest.json"
    r = client.get(pub["manifest_url"], headers={"Accept-Encoding": "identity"})
    assert r.status_code == 200 and r.content == PKG["manifest.json"] and "no-cache" in r.headers["cache-control"]
    etag = r.headers["etag"]
    again = client.get(pub["manifest_url"], headers={"If-None-Match": etag})
    assert again.status_code == 304 and again.content == b""
    raw = client.get(f"/api/v1/public/{tok}/package/b000.bin", headers={"Accept-Encoding": "gzip"})
    assert raw.headers.get("content-encoding") == "gzip" and raw.content == PKG["b000.bin"]  # httpx decodes
    plain = client.get(f"/api/v1/public/{tok}/package/b000.bin", headers={"Accept-Encoding": "identity"})
    assert "content-encoding" not in plain.headers and plain.content == PKG["b000.bin"]
    refused(client.get(f"/api/v1/public/{tok}/package/nope.bin"), 404, "nope.bin")
    refused(client.get(f"/api/v1/public/{tok}/package/..%2Fgraph.json"), 404, "graph.json")
    assert gzip.decompress(gzip.compress(b"x")) == b"x"


def test_republishing_moves_the_link_to_the_new_version(client):
    anim, vid, share = _published(client)
    vid2 = add_version(client.app, anim["id"], package={**PKG, "manifest.json": b'{"v": 2}'})
    r = client.post(f"/api/v1/shares/{share['id']}/update", headers=auth())
    assert r.status_code == 200 and r.json()["version_id"] == vid2 and r.json()["token"] == share["token"]
    assert client.get(f"/api/v1/public/{share['token']}/package/manifest.json").content == b'{"v": 2}'


def test_unknown_share_is_404_and_revoked_is_410_with_json(client):
    anim, vid, share = _published(client)
    r = client.get("/api/v1/public/AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA")
    refused(r, 404, "share")
    client.delete(f"/api/v1/shares/{share['id']}", headers=auth())
    for path in ("", "/graph.json", "/package/manifest.json"):
        r = client.get(f"/api/v1/public/{share['token']}{path}")
        assert r.status_code == 410 and "revoked" in r.json()["detail"]
    refused(client.get(share["qr_png_url"], headers=auth()), 410, "revoked")


def test_viewer_app_is_served_for_share_paths(client):
    viewer = client.app.state.settings.viewer_dir
    viewer.mkdir(parents=True, exist_ok=True)
    (viewer / "index.html").write_text("<!doctype html><title>viewer</title>")
    (viewer / "player.js").write_text("export const x = 1;")
    assert "viewer" in client.get("/v/sometoken").text
    assert client.get("/v/player.js").text.startswith("export")
    (viewer.parent / "secret.txt").write_text("topsecret")
    for path in ("/v/..%2Fsecret.txt", "/v/%2e%2e/secret.txt", "/v/../secret.txt", "/..%2Fsecret.txt"):
        assert "topsecret" not in client.get(path).text, path
    assert client.get("/").status_code == 200 and "docs" in client.get("/").text
    refused(client.get("/api/v1/nothing"), 404, "/api/v1/nothing")
