"""Kiosk mode against a real server: the editor's start/stop commands, live preview, restarts."""

from __future__ import annotations

import os
import signal
import time

import httpx
import numpy as np
import pytest

from agent_server import finish_ok, motion_frames, no_leftover_agents, run_agent, server  # noqa: F401  (fixtures)
from kinegraph_capture.chunks import decode_chunk
from kinegraph_capture.spool import Spool

pytestmark = pytest.mark.slow


def _wait(what, fn, timeout=40.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = fn()
        if v:
            return v
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


def _get(server, path):
    r = httpx.get(server.url + "/api/v1" + path, headers=server.admin_headers, timeout=10)
    r.raise_for_status()
    return r.json()


def _command(server, agent_id, **body):
    r = httpx.post(f"{server.url}/api/v1/agents/{agent_id}/commands", json=body, headers=server.admin_headers, timeout=10)
    r.raise_for_status()
    return r.json()["id"]


def _result(server, agent_id, cid):
    for c in _get(server, f"/agents/{agent_id}/commands"):
        if c["id"] == cid and c["status"] in ("done", "failed"):
            return c
    return None


def test_editor_starts_and_stops_a_take_with_a_live_preview(server, tmp_path):
    kiosk = run_agent(["kiosk", "--source", "synthetic", "--kiosk-name", "hall kiosk", "--chunk-frames", "10"],
                      tmp_path, server)
    agent = _wait("the kiosk's heartbeat", lambda: next((a for a in _get(server, "/agents")
                                                         if a["name"] == "hall kiosk" and a["online"]), None))
    assert agent["state"] == "idle" and "synthetic" in agent["info"]["source"]
    aid = agent["id"]
    # A stop without a take fails with a reason.
    idle_stop = _command(server, aid, action="stop")
    r = _wait("stop result", lambda: _result(server, aid, idle_stop))
    assert r["status"] == "failed" and "no take" in r["result"]["error"]
    start = _command(server, aid, action="start", name="welcome wave")
    r = _wait("start result", lambda: _result(server, aid, start))
    assert r["status"] == "done" and r["result"]["capture_id"]
    capture_id = r["result"]["capture_id"]
    # The editor's live preview shows frames while the take is recorded.
    prev = _wait("a preview frame", lambda: (lambda p: p if p.get("frame") is not None else None)(
        _get(server, f"/captures/{capture_id}/preview?points=500")))
    assert prev["valid"] and len(prev["joints"]) == 20 and 0 < len(prev["points"]) <= 500
    a = _wait("recording state", lambda: next((x for x in _get(server, "/agents") if x["id"] == aid
                                                and x["state"] == "recording"), None))
    assert a["info"]["take"] == "welcome wave" and a["info"]["capture_id"] == capture_id
    twice = _command(server, aid, action="start", name="another")
    assert _wait("second start", lambda: _result(server, aid, twice))["status"] == "failed"
    stop = _command(server, aid, action="stop")
    assert _wait("stop result", lambda: _result(server, aid, stop))["result"]["capture_id"] == capture_id
    cap = _wait("the finished capture", lambda: (lambda c: c if c["status"] == "finished" else None)(
        _get(server, f"/captures/{capture_id}")))
    # the server finishes the capture before the agent hears so and writes it into its spool
    take = _wait("the agent's record of the upload", lambda: next((t for t in Spool(tmp_path).takes()
                                                                   if t.manifest.get("uploaded")), None))
    assert len(Spool(tmp_path).takes()) == 1
    m = take.manifest
    assert m["motion_id"] == cap["motion_id"], (m, cap)
    assert cap["frames"] == m["frames"] >= 10, (m, cap)
    got = motion_frames(server, cap["motion_id"])  # a long take's cloud comes in pages
    want = np.concatenate([decode_chunk(take.read_chunk(e.seq))["joints"] for e in take.entries()])
    assert got["joints"].tobytes() == want.tobytes()
    # A command redelivered after a crash gets its stored answer, not a second take.
    ledger = (tmp_path / "kiosk-commands.json").read_text()
    assert start in ledger and stop in ledger
    os.killpg(kiosk.pid, signal.SIGTERM)
    finish_ok(kiosk, timeout=30)
    assert len(Spool(tmp_path).takes()) == 1
