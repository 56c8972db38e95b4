"""A real `kinegraph serve` killed mid-upload: the capture resumes and the stored motion is identical."""

from __future__ import annotations

import httpx
import pytest
import numpy as np

from factories import auth, chunk_bytes, sha, swing
from procs import env_for, free_port, start_server

pytestmark = pytest.mark.slow


def test_capture_upload_resumes_after_the_server_is_killed_and_the_motion_is_identical(tmp_path):
    from kinegraph.services.store import motion_digest

    m = swing(600, cloud=True, seed=3)
    bounds = [(a, min(a + 50, 600)) for a in range(0, 600, 50)]
    port, env = free_port(), env_for(tmp_path)
    base = f"http://127.0.0.1:{port}/api/v1"
    server = start_server(tmp_path, port, env)
    try:
        with httpx.Client(base_url=base, headers=auth(), timeout=10) as c:
            cap = c.post("/captures", json={"name": "arm raise", "fps": 30, "client_capture_id": "spool-42"}).json()
            for seq, (a, b) in enumerate(bounds[:5]):
                data = chunk_bytes(m, a, b)
                assert c.put(f"/captures/{cap['id']}/chunks/{seq}", content=data,
                             headers={"X-Chunk-SHA256": sha(data)}).status_code == 201
            server.kill()  # crash between chunks
            try:
                c.put(f"/captures/{cap['id']}/chunks/5", content=b"x", headers={"X-Chunk-SHA256": sha(b"x")})
                raise AssertionError("the server should be down")
            except httpx.TransportError:
                pass
            server = start_server(tmp_path, port, env)
            again = c.post("/captures", json={"name": "arm raise", "fps": 30, "client_capture_id": "spool-42"})
            assert again.status_code == 200 and again.json()["id"] == cap["id"]
            status = c.get(f"/captures/{cap['id']}").json()
            assert status["received"] == [0, 1, 2, 3, 4]
            for seq in range(len(bounds)):  # the client re-sends everything it is unsure of
                data = chunk_bytes(m, *bounds[seq])
                r = c.put(f"/captures/{cap['id']}/chunks/{seq}", content=data, headers={"X-Chunk-SHA256": sha(data)})
                assert r.status_code == (200 if seq < 5 else 201)
            fin = c.post(f"/captures/{cap['id']}/finish", json={"last_seq": len(bounds) - 1})
            assert fin.status_code == 200, fin.text
            row = c.get(f"/motions/{fin.json()['motion_id']}").json()
            assert row["sha256"] == motion_digest(m.replace(name="arm raise", sensor=""))
            frames = c.get(f"/motions/{row['id']}/frames", params={"format": "json", "points": False}).json()
            np.testing.assert_array_equal(np.array(frames["joints"], np.float32), m.joints)
    finally:
        server.kill()
