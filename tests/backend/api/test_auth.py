"""Who may do what: account, agent and share tokens on every route (DESIGN.md section 7)."""

from __future__ import annotations

import re

import pytest

from factories import ADMIN, add_version, auth, make_animation, new_token, refused

CAPTURE_ROUTES = {("POST", "/api/v1/captures"), ("GET", "/api/v1/captures/{capture_id}"),
                  ("PUT", "/api/v1/captures/{capture_id}/chunks/{seq}"), ("POST", "/api/v1/captures/{capture_id}/finish"),
                  ("GET", "/api/v1/tokens/me"), ("POST", "/api/v1/agents/heartbeat"),
                  ("POST", "/api/v1/agents/commands/{command_id}/result")}


def _routes(app):
    out = []
    for path, ops in app.openapi()["paths"].items():
        if path.startswith("/api/v1/public"):
            continue
        for method in ops:
            out.append((method.upper(), path))
    return out


def _call(client, method, path, token):
    url = re.sub(r"\{seq\}", "0", re.sub(r"\{[a-z_]+\}", "nothing", path))
    headers = {} if token is None else {"Authorization": f"Bearer {token}", "X-Chunk-SHA256": "0" * 64}
    return client.request(method, url, headers=headers, json={} if method in ("POST", "PATCH") else None)


@pytest.fixture
def tokens(sqlite_client):
    anim = make_animation(sqlite_client)
    add_version(sqlite_client.app, anim["id"])
    share = sqlite_client.post("/api/v1/shares", json={"animation_id": anim["id"]}, headers=auth()).json()
    return {"agent": new_token(sqlite_client, "agent"), "api": new_token(sqlite_client, "api"),
            "share": share["token"], "wrong": "kg_" + "x" * 43, "anim": anim, "share_obj": share}


def test_every_route_refuses_no_token_a_wrong_token_and_a_share_token(sqlite_client, tokens):
    routes = _routes(sqlite_client.app)
    assert len(routes) > 25
    for method, path in routes:
        for token in (None, tokens["wrong"], tokens["share"]):
            r = _call(sqlite_client, method, path, token)
            assert r.status_code == 401, (method, path, token and token[:4], r.status_code, r.text)
            assert r.json()["detail"]


def test_agent_tokens_reach_only_the_capture_routes(sqlite_client, tokens):
    for method, path in _routes(sqlite_client.app):
        r = _call(sqlite_client, method, path, tokens["agent"])
        if (method, path) in CAPTURE_ROUTES:
            assert r.status_code != 403, (method, path)
        else:
            assert r.status_code == 403, (method, path, r.status_code)
            assert "agent" in r.json()["detail"]


def test_api_tokens_edit_but_do_not_manage_tokens(sqlite_client, tokens):
    h = auth(tokens["api"])
    assert sqlite_client.get("/api/v1/motions", headers=h).status_code == 200
    refused(sqlite_client.post("/api/v1/tokens", json={"name": "x"}, headers=h), 403, "api token", "scope")
    refused(sqlite_client.get("/api/v1/tokens", headers=h), 403, "api token", "scope")
    r = sqlite_client.patch(f"/api/v1/animations/{tokens['anim']['id']}", json={"name": "renamed"}, headers=h)
    assert r.status_code == 200 and r.json()["name"] == "renamed"


def test_revoked_account_token_stops_working(sqlite_client):
    tok = new_token(sqlite_client, "api")
    me = sqlite_client.get("/api/v1/tokens/me", headers=auth(tok)).json()
    assert me["kind"] == "api" and "token" not in me
    assert sqlite_client.delete(f"/api/v1/tokens/{me['id']}", headers=auth()).status_code == 204
    refused(sqlite_client.get("/api/v1/motions", headers=auth(tok)), 401, "unknown or revoked token")
    listed = sqlite_client.get("/api/v1/tokens", headers=auth()).json()
    assert all("token" not in t for t in listed) and all(tok not in str(t) for t in listed)


def test_share_token_reads_only_its_own_animation_and_revocation_is_410(sqlite_client, tokens):
    other = make_animation(sqlite_client, name="other")
    graph_b = {"format": "kinegraph.graph/1", "fps": 30, "motions": [{"id": "m1", "name": "secret", "frames": 9,
                                                                        "loop": None}], "transitions": [], "params": {}}
    add_version(sqlite_client.app, other["id"], graph_b)
    tok = tokens["share"]
    pub = sqlite_client.get(f"/api/v1/public/{tok}")
    assert pub.status_code == 200 and pub.json()["name"] == "anim"
    assert "secret" not in sqlite_client.get(f"/api/v1/public/{tok}/graph.json").text
    refused(sqlite_client.get(f"/api/v1/animations/{other['id']}/graph", headers=auth(tok)), 401, "unknown or revoked token")
    refused(sqlite_client.get(f"/api/v1/public/{tok[:-1]}x"), 404, "share")
    assert sqlite_client.delete(f"/api/v1/shares/{tokens['share_obj']['id']}", headers=auth()).status_code == 204
    r = sqlite_client.get(f"/api/v1/public/{tok}")
    assert r.status_code == 410 and "revoked" in r.json()["detail"]
    refused(sqlite_client.get(f"/api/v1/public/{tok}/package/manifest.json"), 410, "revoked")


def test_share_tokens_are_long_and_distinct(sqlite_client, tokens):
    toks = {sqlite_client.post("/api/v1/shares", json={"animation_id": tokens["anim"]["id"]}, headers=auth()).json()["token"]
            for _ in range(20)}
    assert len(toks) == 20
    assert all(len(t) >= 32 and re.fullmatch(r"[A-Za-z0-9_-]+", t) for t in toks)  # 32 base64url chars = 192 bits


def test_admin_token_is_stored_hashed(sqlite_client):
    raw = (sqlite_client.app.state.settings.data_dir / "kinegraph.db").read_bytes()
    assert ADMIN.encode() not in raw
