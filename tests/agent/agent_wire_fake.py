"""An in-memory server speaking backend/docs/wire-format.md, as an httpx transport with faults.

Only for the agent's unit tests of retry and resume logic; the end-to-end tests use the real
server.
"""

from __future__ import annotations

import hashlib
import io
import json
import re

import httpx
import numpy as np


def _ranges(nums: list[int]) -> list[list[int]]:
    """Sorted numbers as inclusive [first, last] ranges, as the server summarises ``missing``."""
    out: list[list[int]] = []
    for n in nums:
        if out and out[-1][1] == n - 1:
            out[-1][1] = n
        else:
            out.append([n, n])
    return out


class WireFake:
    def __init__(self, fail_every: int = 0, fail_kind: str = "503") -> None:
        self.captures: dict[str, dict] = {}
        self.requests: list[tuple[str, str]] = []
        self.fail_every = fail_every
        self.fail_kind = fail_kind
        self.n = 0
        self.puts_stored = 0
        self.down = False

    def transport(self) -> httpx.MockTransport:
        return httpx.MockTransport(self.handle)

    def handle(self, req: httpx.Request) -> httpx.Response:
        self.n += 1
        path = req.url.path
        self.requests.append((req.method, path))
        if self.down:
            raise httpx.ConnectError("connection refused", request=req)
        if self.fail_every and self.n % self.fail_every == 0:
            if self.fail_kind == "connect":
                raise httpx.ConnectError("connection refused", request=req)
            return httpx.Response(503, json={"detail": "restarting"})
        if req.headers.get("authorization") != "Bearer agent-token":
            return httpx.Response(401, json={"detail": "bad token"})
        if req.method == "GET" and path == "/api/v1/tokens/me":
            return httpx.Response(200, json={"id": "t1", "name": "kiosk", "kind": "agent"})
        if req.method == "POST" and path == "/api/v1/captures":
            body = json.loads(req.content)
            for c in self.captures.values():
                if c["client_capture_id"] == body["client_capture_id"]:
                    return httpx.Response(200, json=self._public(c))
            cid = f"c{len(self.captures) + 1}"
            self.captures[cid] = {"id": cid, "body": body, "client_capture_id": body["client_capture_id"],
                                  "chunks": {}, "status": "open", "motion_id": None}
            return httpx.Response(201, json=self._public(self.captures[cid]))
        m = re.fullmatch(r"/api/v1/captures/(\w+)(/chunks/(\d+)|/finish)?", path)
        if not m or m.group(1) not in self.captures:
            return httpx.Response(404, json={"detail": "not found"})
        c = self.captures[m.group(1)]
        if req.method == "GET" and m.group(2) is None:
            return httpx.Response(200, json=self._public(c))
        if req.method == "PUT" and m.group(3) is not None:
            seq, data = int(m.group(3)), req.content
            digest = hashlib.sha256(data).hexdigest()
            if digest != req.headers["x-chunk-sha256"]:
                return httpx.Response(400, json={"detail": "checksum mismatch"})
            if seq in c["chunks"]:
                if hashlib.sha256(c["chunks"][seq]).hexdigest() == digest:
                    return httpx.Response(200, json={"stored": False})
                return httpx.Response(409, json={"detail": "different chunk"})
            try:
                z = np.load(io.BytesIO(data), allow_pickle=False)
                z["joints"]
            except Exception:
                return httpx.Response(400, json={"detail": "not an npz"})
            c["chunks"][seq] = data
            self.puts_stored += 1
            return httpx.Response(201, json={"stored": True})
        if req.method == "POST" and m.group(2) == "/finish":
            last = json.loads(req.content)["last_seq"]
            missing = _ranges([i for i in range(last + 1) if i not in c["chunks"]])
            if missing:
                return httpx.Response(409, json={"detail": "missing", "missing": missing})
            c["status"], c["motion_id"] = "finished", c["motion_id"] or f"m-{c['id']}"
            return httpx.Response(200, json={"motion_id": c["motion_id"], "status": "finished"})
        return httpx.Response(405, json={"detail": "method"})

    def _public(self, c: dict) -> dict:
        rec = sorted(c["chunks"])
        top = max(rec, default=-1)
        return {"id": c["id"], "status": c["status"], "received": rec,
                "missing": _ranges([i for i in range(top) if i not in c["chunks"]]), "frames": 0, "motion_id": c["motion_id"]}
