"""Send spooled takes to the server (wire format: backend/docs/wire-format.md) and resume.

The spool is the truth: the uploader opens the capture with the take's ``client_capture_id``
(idempotent), asks the server which chunks it holds, sends the others with their SHA-256, and
finishes the capture. Network errors, timeouts, 5xx and 429 answers are retried with
exponential backoff; other 4xx answers are the server refusing the data and stop the upload
with its message.
"""

from __future__ import annotations

import random
import sys
import threading
import time
from dataclasses import dataclass
from typing import Callable

import httpx

from .chunks import sha256_hex
from .spool import Take


@dataclass(frozen=True)
class UploadParams:
    """Retry and timing knobs of the uploader."""

    backoff_s: float = 0.25          # first wait after a failure
    backoff_max_s: float = 15.0      # longest wait between attempts
    give_up_s: float | None = None   # stop retrying after this long without progress (None: never)
    timeout_s: float = 30.0          # per request
    poll_s: float = 0.2              # how often a live upload looks for new chunks


class UploadRefused(RuntimeError):
    """The server refused the data (4xx other than 408/429); retrying would not help."""


class UploadGaveUp(RuntimeError):
    """The server stayed unreachable for longer than ``give_up_s``."""


def _detail(r: httpx.Response) -> str:
    try:
        d = r.json()
        return str(d.get("detail", d)) if isinstance(d, dict) else str(d)
    except ValueError:
        return r.text[:300]


class Uploader:
    """Uploads takes to one server.

    Parameters
    ----------
    server : str
        Base URL, e.g. ``http://127.0.0.1:8000`` (routes are under ``/api/v1``).
    token : str
        An agent (upload-only) token; sent as ``Authorization: Bearer``, never logged.
    params : UploadParams
    progress : callable, optional
        Called as ``progress(take, sent_chunks, total_chunks, sent_bytes)``.
    transport : httpx.BaseTransport, optional
        For tests.
    """

    def __init__(self, server: str, token: str, params: UploadParams = UploadParams(), *,
                 progress: Callable | None = None, transport: httpx.BaseTransport | None = None,
                 stop: threading.Event | None = None) -> None:
        if not server.startswith(("http://", "https://")):
            raise ValueError(f"server must be an http(s) URL like http://127.0.0.1:8000, got {server!r}")
        if not token:
            raise ValueError("an agent token is needed: --token or KINEGRAPH_AGENT_TOKEN (create one in the editor)")
        self.server = server.rstrip("/")
        self.p = params
        self.progress = progress
        self.stop = stop or threading.Event()
        self.client = httpx.Client(base_url=self.server + "/api/v1", timeout=params.timeout_s,
                                   headers={"Authorization": f"Bearer {token}"}, transport=transport)
        self.retries = 0
        self.put_seconds: list[float] = []   # duration of each stored PUT, for the benchmark

    def close(self) -> None:
        self.client.close()

    # -- one request with retries ----------------------------------------------------------
    def _request(self, method: str, url: str, ok: tuple[int, ...], **kw) -> httpx.Response:
        delay = self.p.backoff_s
        last_progress = time.monotonic()
        while True:
            if self.stop.is_set():
                raise KeyboardInterrupt
            try:
                r = self.client.request(method, url, **kw)
            except httpx.TransportError as exc:
                why = f"{type(exc).__name__}: {exc}"
            else:
                if r.status_code in ok:
                    return r
                if r.status_code in (401, 403):
                    raise UploadRefused(f"{method} {url}: the server refused the token ({r.status_code} "
                                        f"{_detail(r)}); create an agent token and pass --token")
                if r.status_code < 500 and r.status_code not in (408, 429):
                    raise UploadRefused(f"{method} {url}: {r.status_code} {_detail(r)}")
                why = f"{r.status_code} {_detail(r)}"
            if self.p.give_up_s is not None and time.monotonic() - last_progress > self.p.give_up_s:
                raise UploadGaveUp(f"{method} {url} failed for {self.p.give_up_s:g} s; last error: {why}. "
                                   "The take stays in the spool: run 'kinegraph-capture upload' later")
            self.retries += 1
            print(f"kinegraph-capture: {method} {url}: {why}; retrying in {delay:.2f} s", file=sys.stderr, flush=True)
            self.stop.wait(delay * (0.75 + 0.5 * random.random()))
            delay = min(delay * 2, self.p.backoff_max_s)

    # -- the protocol ----------------------------------------------------------------------
    def check(self) -> str | None:
        """Check the token with ``GET /tokens/me`` before a take.

        Returns
        -------
        str or None
            The token's kind (``"agent"``...), or None when the server cannot be reached now
            (the take is then spooled and uploaded when it is back).

        Raises
        ------
        UploadRefused
            The server refuses the token.
        """
        try:
            r = self.client.get("/tokens/me")
        except httpx.TransportError:
            return None
        if r.status_code in (401, 403):
            raise UploadRefused(f"the server refused the token ({r.status_code} {_detail(r)}); "
                                "create an agent token and pass --token")
        if r.status_code != 200:
            return None
        return str(r.json().get("kind"))

    def open_capture(self, take: Take) -> str:
        """Open (or re-open) the take's capture; stores the capture id in the manifest."""
        m = take.manifest
        body = {"name": m["name"], "fps": m["fps"], "joint_set": m["joint_set"], "joint_names": m["joint_names"],
                "sensor": m["sensor"], "intrinsics": m["intrinsics"], "client_capture_id": m["client_capture_id"]}
        r = self._request("POST", "/captures", (200, 201), json=body)
        cid = str(r.json()["id"])
        if m.get("capture_id") != cid or m.get("server") != self.server:
            take.update_manifest(capture_id=cid, server=self.server)
        return cid

    def received(self, capture_id: str) -> set[int]:
        r = self._request("GET", f"/captures/{capture_id}", (200,))
        return {int(s) for s in r.json().get("received", [])}

    def put_chunk(self, take: Take, capture_id: str, seq: int, sha256: str) -> int:
        data = take.read_chunk(seq)
        if sha256_hex(data) != sha256:
            raise UploadRefused(f"spooled chunk {seq} of take {take.id} no longer matches its logged SHA-256 "
                                f"(disk damage); its file is {take.chunk_path(seq)}")
        t0 = time.monotonic()
        self._request("PUT", f"/captures/{capture_id}/chunks/{seq}", (200, 201), content=data,
                      headers={"X-Chunk-SHA256": sha256, "Content-Type": "application/octet-stream"})
        self.put_seconds.append(time.monotonic() - t0)
        return len(data)

    def wait_finished(self, capture_id: str) -> str | None:
        """Poll ``GET /captures/{id}`` after a 202 finish until the server's job has made the motion.

        Returns the motion id (None when asked to stop); raises ``UploadRefused`` when the
        server's job failed (the capture is "open" again with an ``error``).
        """
        delay = self.p.poll_s
        while True:
            st = self._request("GET", f"/captures/{capture_id}", (200,)).json()
            if st.get("status") == "finished" and st.get("motion_id"):
                return str(st["motion_id"])
            if st.get("status") == "open":
                raise UploadRefused(f"the server could not finish capture {capture_id}: "
                                    f"{st.get('error') or 'its finishing job ended without a motion'}")
            if self.stop.wait(delay):
                return None
            delay = min(delay * 1.5, 2.0)

    def upload(self, take: Take, *, follow: bool = False, force: bool = False) -> str | None:
        """Upload every chunk the server lacks and finish the capture.

        Parameters
        ----------
        take : Take
        follow : bool
            The take is still being recorded: keep sending chunks as they are spooled until the
            take is finished.
        force : bool
            Send every chunk again, even those the server reports (``reupload``); the server
            answers 200 for identical bytes and 409 for different ones.

        Returns
        -------
        str or None
            The server's motion id once finished (None when ``follow`` ended unfinished).
        """
        m = take.manifest
        if not force and m.get("uploaded") and m.get("motion_id") and m.get("server") == self.server:
            return m["motion_id"]
        if m["finished"] and m["last_seq"] < 0:
            raise UploadRefused(f"take {take.id} has no chunks (it ended before its first second); nothing to upload")
        capture_id = self.open_capture(take)
        have = set() if force else self.received(capture_id)
        sent_bytes = 0
        while True:
            entries = take.entries()
            finished = take.manifest["finished"]
            todo = [e for e in entries if e.seq not in have]
            for e in todo:
                sent_bytes += self.put_chunk(take, capture_id, e.seq, e.sha256)
                have.add(e.seq)
                if self.progress:
                    self.progress(take, len(have), len(entries), sent_bytes)
            if finished and not todo:
                break
            if not follow and not finished:
                return None
            if not todo:
                if self.stop.wait(self.p.poll_s):
                    return None
        last_seq = len(entries) - 1
        if last_seq < 0:
            raise UploadRefused(f"take {take.id} has no chunks; nothing to upload")
        while True:
            r = self._request("POST", f"/captures/{capture_id}/finish", (200, 202, 409), json={"last_seq": last_seq})
            if r.status_code == 200:
                motion_id = str(r.json()["motion_id"])
                break
            if r.status_code == 202:  # a large take is joined by a server job: wait for it
                motion_id = self.wait_finished(capture_id)
                if motion_id is None:
                    return None
                break
            missing = missing_numbers(r.json().get("missing") or [])
            if not missing:
                raise UploadRefused(f"finish refused: {_detail(r)}")
            for seq in missing:  # the server lost or never got these: send them again
                if seq > last_seq:
                    raise UploadRefused(f"server expects chunk {seq} beyond the take's last chunk {last_seq}")
                self.put_chunk(take, capture_id, seq, entries[seq].sha256)
        take.update_manifest(motion_id=motion_id, uploaded=True, uploaded_at=time.time())
        return motion_id


def missing_numbers(missing: list) -> list[int]:
    """Chunk numbers of a server's ``missing``: inclusive ``[first, last]`` ranges (servers since
    issue 13), or plain numbers (older servers)."""
    out: list[int] = []
    for item in missing:
        if isinstance(item, (list, tuple)):
            first, last = int(item[0]), int(item[1])
            out.extend(range(first, last + 1))
        else:
            out.append(int(item))
    return out


def terminal_progress(take: Take, sent: int, total: int, sent_bytes: int) -> None:
    """Progress line on the terminal (stderr)."""
    end = "\n" if sent >= total and take.manifest["finished"] else ""
    print(f"\r{take.name}: {sent}/{total} chunks sent, {sent_bytes / 1e6:.1f} MB", end=end, file=sys.stderr, flush=True)
