"""Kiosk mode: agents heartbeat, receive the operator's start/stop commands and report results."""

from __future__ import annotations

from datetime import timedelta

from factories import auth, new_token, open_capture, refused


def _beat(client, tok, state="idle", **info):
    r = client.post("/api/v1/agents/heartbeat", json={"name": "kiosk 1", "state": state, "info": info}, headers=auth(tok))
    assert r.status_code == 200, r.text
    return r.json()


def test_operator_starts_and_stops_a_take_through_heartbeats(client):
    tok = new_token(client, "agent", "kiosk")
    first = _beat(client, tok, device="kinect_v1")
    aid = first["agent_id"]
    assert first["commands"] == []
    agents = client.get("/api/v1/agents", headers=auth()).json()
    assert [(a["id"], a["online"], a["info"]["device"]) for a in agents] == [(aid, True, "kinect_v1")]
    r = client.post(f"/api/v1/agents/{aid}/commands", json={"action": "start", "name": "arm raise"}, headers=auth())
    assert r.status_code == 201
    cmds = _beat(client, tok)["commands"]
    assert [(c["action"], c["args"]) for c in cmds] == [("start", {"name": "arm raise"})]
    assert _beat(client, tok, state="recording")["commands"] == []  # delivered once
    url = f"/api/v1/agents/commands/{cmds[0]['id']}/result"
    theirs = open_capture(client, new_token(client, "agent", "kiosk 2"), client_capture_id="x")["id"]
    for bad in ("nope", theirs):  # an unknown capture, or another agent's: refused, the command stays open
        r = client.post(url, json={"status": "done", "capture_id": bad}, headers=auth(tok))
        assert r.status_code == 422 and "not a capture this agent opened" in r.json()["detail"], r.text
    assert client.get(f"/api/v1/agents/{aid}/commands", headers=auth()).json()[0]["status"] != "done"
    mine = open_capture(client, tok, client_capture_id=cmds[0]["id"])["id"]
    res = client.post(url, json={"status": "done", "capture_id": mine}, headers=auth(tok))
    assert res.status_code == 200 and res.json()["status"] == "done" and res.json()["result"] == {"capture_id": mine}
    listed = client.get(f"/api/v1/agents/{aid}/commands", headers=auth()).json()
    assert listed[0]["status"] == "done"


def test_undelivered_commands_come_again_and_other_agents_cannot_report_them(client):
    from kinegraph.db.models import AgentCommand

    tok, other = new_token(client, "agent", "a"), new_token(client, "agent", "b")
    aid = _beat(client, tok)["agent_id"]
    _beat(client, other)
    cid = client.post(f"/api/v1/agents/{aid}/commands", json={"action": "stop"}, headers=auth()).json()["id"]
    assert len(_beat(client, tok)["commands"]) == 1
    with client.app.state.session_factory() as s:  # the agent crashed long ago after receiving it
        c = s.get(AgentCommand, cid)
        c.delivered_at = c.delivered_at - timedelta(minutes=5)
        s.commit()
    assert [c["id"] for c in _beat(client, tok)["commands"]] == [cid]
    r = client.post(f"/api/v1/agents/commands/{cid}/result", json={"status": "done"}, headers=auth(other))
    refused(r, 404, "no command", cid)


def test_start_needs_a_name_and_agents_cannot_command(client):
    tok = new_token(client, "agent")
    aid = _beat(client, tok)["agent_id"]
    refused(client.post(f"/api/v1/agents/{aid}/commands", json={"action": "start"}, headers=auth()), 422, "name")
    refused(client.post(f"/api/v1/agents/{aid}/commands", json={"action": "stop"}, headers=auth(tok)), 403, "agent token", "scope")
    refused(client.get("/api/v1/agents", headers=auth(tok)), 403, "agent token", "scope")
