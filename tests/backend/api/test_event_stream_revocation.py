"""Issue 13, case 8: a job's event stream checks its token again and ends once it is revoked.

Served by a real uvicorn (in a thread) so the stream is read as it arrives; the job is a queued row
that no runner takes, so only the revocation can end the stream.
"""

from __future__ import annotations

import json
import socket
import threading
import time

import httpx
import uvicorn

from factories import auth, make_settings


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Served:
    """``create_app(settings)`` served by uvicorn on a free port of 127.0.0.1 in a thread."""

    def __init__(self, settings) -> None:
        from kinegraph.app import create_app

        self.app = create_app(settings)
        self.port = free_port()
        self.server = uvicorn.Server(uvicorn.Config(self.app, host="127.0.0.1", port=self.port, log_level="warning"))
        self.thread = threading.Thread(target=self.server.run, daemon=True)

    def __enter__(self) -> "_Served":
        self.thread.start()
        deadline = time.monotonic() + 30
        while not self.server.started:
            assert self.thread.is_alive() and time.monotonic() < deadline, "uvicorn did not start"
            time.sleep(0.05)
        self.base = f"http://127.0.0.1:{self.port}"
        return self

    def __exit__(self, *exc) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=30)


def _events(lines):
    """(event, data) pairs of a server-sent-event stream."""
    event = None
    for line in lines:
        if line.startswith("event: "):
            event = line[7:]
        elif line.startswith("data: "):
            yield event, json.loads(line[6:])


def test_a_job_event_stream_ends_soon_after_its_token_is_revoked(tmp_path):
    from kinegraph.db.models import Job

    settings = make_settings(tmp_path, start_runner=False, stream_token_recheck_seconds=0.3)
    with _Served(settings) as srv, httpx.Client(base_url=srv.base, timeout=30) as c:
        tok = c.post("/api/v1/tokens", json={"name": "script", "kind": "api"}, headers=auth()).json()
        with srv.app.state.session_factory() as s:
            s.add(Job(id="1" * 32, kind="build", status="queued"))
            s.commit()
        with c.stream("GET", f"/api/v1/jobs/{'1' * 32}/events", headers=auth(tok["token"])) as r:
            assert r.status_code == 200
            events = _events(r.iter_lines())
            first = next(events)
            assert first[0] == "job" and first[1]["status"] == "queued"
            assert c.delete(f"/api/v1/tokens/{tok['id']}", headers=auth()).status_code == 204
            t0 = time.monotonic()
            rest = list(events)  # ends when the server closes the stream (httpx's read timeout, 30 s, otherwise)
            assert time.monotonic() - t0 < 15
        assert rest and rest[-1][0] == "error" and "revoked" in rest[-1][1]["detail"], rest
        assert all(e == "job" for e, _ in rest[:-1])
        # a new stream with the revoked token is refused at once
        r = c.get(f"/api/v1/jobs/{'1' * 32}/events", headers=auth(tok["token"]))
        assert r.status_code == 401 and "revoked" in r.json()["detail"]
