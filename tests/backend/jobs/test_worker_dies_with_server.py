"""Issue 13, case 9: the job worker pool dies with its server.

``kill -9`` of the server process alone (not its process group): its pool workers exit within a
bounded wait instead of running the job on with no server; the restarted server runs the job
again (a second attempt, so the orphan did not finish it) and it succeeds.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path

import httpx
import pytest

from factories import auth
from procs import env_for, free_port, start_long_build, start_server, wait_job

pytestmark = [pytest.mark.slow, pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")]


def _stat(pid: int) -> tuple[str, int] | None:
    """(state, parent pid) of a process, or None once it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return None
    fields = text[text.rindex(")") + 2:].split()
    return fields[0], int(fields[1])


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def _children(pid: int) -> dict[int, str]:
    """Child pids of ``pid`` with their command lines."""
    out = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            st = _stat(int(d.name))
            if st is not None and st[1] == pid:
                out[int(d.name)] = _cmdline(int(d.name))
    return out


def _alive(pid: int) -> bool:
    st = _stat(pid)
    return st is not None and st[0] not in ("Z", "X")  # a zombie has exited (its new parent may not reap it)


def test_kill_9_of_the_server_alone_ends_its_workers_and_the_restarted_server_resumes_the_job(tmp_path):
    port, env = free_port(), env_for(tmp_path, KINEGRAPH_JOB_LEASE_SECONDS="3")
    base = f"http://127.0.0.1:{port}"
    server = start_server(tmp_path, port, env)
    workers: dict[int, str] = {}
    try:
        with httpx.Client(base_url=base, headers=auth(), timeout=30) as c:
            get = lambda p: c.get(p)  # noqa: E731
            aid, running = start_long_build(c)
            job = running
            assert running["status"] == "running", running
            workers = {pid: cmd for pid, cmd in _children(server.p.pid).items() if "spawn_main" in cmd}
            assert workers, _children(server.p.pid)

            os.kill(server.p.pid, signal.SIGKILL)  # the server alone, not its process group
            server.p.wait(timeout=10)
            deadline = time.monotonic() + 20
            while any(_alive(p) for p in workers) and time.monotonic() < deadline:
                time.sleep(0.05)
            left = [p for p in workers if _alive(p)]
            assert not left, f"workers {left} outlived their server: {[workers[p] for p in left]}"

            server = start_server(tmp_path, port, env)
            done = wait_job(get, job["id"], {"succeeded", "failed", "cancelled"}, timeout=120)
            assert done["status"] == "succeeded" and done["attempts"] == 2, done
            assert c.get(f"/api/v1/animations/{aid}/graph").status_code == 200
            assert len(c.get(f"/api/v1/animations/{aid}/versions").json()) == 1
    finally:
        server.kill()
        for pid, cmd in workers.items():  # orphans of a failed run are in the dead server's group: end them here
            if _alive(pid) and _stat(pid)[1] != server.p.pid and _cmdline(pid) == cmd:
                os.kill(pid, signal.SIGKILL)
