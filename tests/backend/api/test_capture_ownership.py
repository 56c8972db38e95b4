"""Issue 13, case 8: a capture belongs to the account token that opened it.

Another agent token can neither get it back through ``POST /captures`` with the same
``client_capture_id`` (409) nor read, upload to or finish it (404, the same answer as for a capture
that does not exist, so agents cannot probe for each other's captures). Admin and api tokens keep
their rights over every capture.
"""

from __future__ import annotations

from pathlib import Path

from factories import auth, chunk_bytes, open_capture, put_chunk, swing


def _token(client, kind: str, name: str) -> str:
    r = client.post("/api/v1/tokens", json={"name": name, "kind": kind}, headers=auth())
    assert r.status_code == 201, r.text
    return r.json()["token"]


def _chunk_files(settings, cid: str) -> list[Path]:
    root = Path(settings.blob_dir) / "captures" / cid
    return sorted(p for p in root.rglob("*") if p.is_file()) if root.exists() else []


def test_another_agent_token_cannot_resume_upload_to_or_finish_a_capture(client, settings):
    a, b = _token(client, "agent", "kiosk a"), _token(client, "agent", "kiosk b")
    m = swing(40)
    cap = open_capture(client, token=a, client_capture_id="take-7")
    assert put_chunk(client, cap["id"], 0, chunk_bytes(m, 0, 20), token=a).status_code == 201
    files = _chunk_files(settings, cap["id"])
    assert len(files) == 1

    # the same client_capture_id from another agent token: refused, nothing opened or changed
    r = client.post("/api/v1/captures", json={"name": "stolen", "fps": 30, "client_capture_id": "take-7"},
                    headers=auth(b))
    assert r.status_code == 409, r.text
    detail = r.json()["detail"]
    assert "client_capture_id" in detail and "another token" in detail and cap["id"] not in r.text
    listed = client.get("/api/v1/captures", headers=auth()).json()
    assert [(c["id"], c["name"]) for c in listed] == [(cap["id"], "arm raise")]

    # its routes answer 404 to the other agent, exactly as for a capture that does not exist
    r = put_chunk(client, cap["id"], 1, chunk_bytes(m, 20, 40), token=b)
    assert r.status_code == 404, r.text
    assert r.json()["detail"] == (f"no capture with id {cap['id']!r} opened by this agent token "
                                  f"(an agent token reaches only the captures it opened)")
    nowhere = put_chunk(client, "0" * 32, 1, chunk_bytes(m, 20, 40), token=b)
    assert nowhere.status_code == 404 and nowhere.json()["detail"] == r.json()["detail"].replace(cap["id"], "0" * 32)
    r = client.post(f"/api/v1/captures/{cap['id']}/finish", json={"last_seq": 0}, headers=auth(b))
    assert r.status_code == 404 and "opened by this agent token" in r.json()["detail"]
    r = client.get(f"/api/v1/captures/{cap['id']}", headers=auth(b))
    assert r.status_code == 404 and "opened by this agent token" in r.json()["detail"]

    # nothing stored: one chunk, no new file, still open, no motion
    st = client.get(f"/api/v1/captures/{cap['id']}", headers=auth()).json()
    assert st["received"] == [0] and st["status"] == "open" and st["motion_id"] is None
    assert _chunk_files(settings, cap["id"]) == files
    assert client.get("/api/v1/motions", headers=auth()).json()["total"] == 0

    # the owner resumes and finishes as before
    again = client.post("/api/v1/captures", json={"name": "arm raise", "fps": 30, "client_capture_id": "take-7"},
                        headers=auth(a))
    assert again.status_code == 200 and again.json()["id"] == cap["id"]
    assert put_chunk(client, cap["id"], 1, chunk_bytes(m, 20, 40), token=a).status_code == 201
    r = client.post(f"/api/v1/captures/{cap['id']}/finish", json={"last_seq": 1}, headers=auth(a))
    assert r.status_code == 200 and r.json()["motion_id"], r.text


def test_admin_and_api_tokens_keep_their_rights_over_an_agents_capture(client):
    agent, api = _token(client, "agent", "kiosk"), _token(client, "api", "script")
    m = swing(40)
    cap = open_capture(client, token=agent, client_capture_id="take-8")
    for token in (api, auth()["Authorization"].split()[1]):
        r = client.post("/api/v1/captures", json={"name": "x", "fps": 30, "client_capture_id": "take-8"},
                        headers=auth(token))
        assert r.status_code == 200 and r.json()["id"] == cap["id"], r.text
        assert client.get(f"/api/v1/captures/{cap['id']}", headers=auth(token)).status_code == 200
    assert put_chunk(client, cap["id"], 0, chunk_bytes(m, 0, 20), token=api).status_code == 201
    assert put_chunk(client, cap["id"], 1, chunk_bytes(m, 20, 40)).status_code == 201
    r = client.post(f"/api/v1/captures/{cap['id']}/finish", json={"last_seq": 1}, headers=auth())
    assert r.status_code == 200 and r.json()["motion_id"], r.text


def test_a_capture_an_admin_opened_is_not_an_agents(client):
    agent = _token(client, "agent", "kiosk")
    cap = open_capture(client, client_capture_id="admin-take")
    r = client.get(f"/api/v1/captures/{cap['id']}", headers=auth(agent))
    assert r.status_code == 404 and "opened by this agent token" in r.json()["detail"]
    r = client.post("/api/v1/captures", json={"name": "x", "fps": 30, "client_capture_id": "admin-take"},
                    headers=auth(agent))
    assert r.status_code == 409 and "client_capture_id" in r.json()["detail"]
