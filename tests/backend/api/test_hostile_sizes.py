"""Issue 13, cases 1-7 and 11: hostile and unlucky input sizes against a served ``kinegraph serve``.

Every case asserts the 4xx and that its message names the problem, that nothing was stored (no
database rows, no files in the blob folder, nothing in the server's temporary folder) and, where
the case is about memory, that the server's peak resident memory grew by less than ``BOUND``.

Peak memory is the served process's ``VmHWM`` (/proc/<pid>/status), reset before each request by
writing 5 to /proc/<pid>/clear_refs, so each figure is that request's own peak over the resident
size just before it (after the same request once unmeasured, so one-time imports do not count). ``test_the_memory_probe_sees_a_real_allocation`` shows the probe measures:
a legitimate upload of about 100 MB grows it by well over ``BOUND``.
"""

from __future__ import annotations

import hashlib
import io
import os
import socket
import sqlite3
import struct
import subprocess
import sys
import time
import zipfile
import zlib
from pathlib import Path

import numpy as np
import pytest

from factories import ADMIN, chunk_bytes, swing

httpx = pytest.importorskip("httpx")

#: Peak resident-memory growth allowed for one refused hostile request (MB). Before issue 13 the
#: cases grew the server by 244 MB to 1.5 GB; a refusal from headers needs a few MB.
BOUND_MB = 40
H = {"Authorization": f"Bearer {ADMIN}"}

pytestmark = pytest.mark.skipif(not Path("/proc/self/clear_refs").exists(), reason="needs Linux /proc")


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Served:
    def __init__(self, root: Path) -> None:
        self.root, self.data, self.tmp = root, root / "data", root / "tmp"
        self.data.mkdir()
        self.tmp.mkdir()
        self.port = _port()
        self.base = f"http://127.0.0.1:{self.port}"
        exe = str(Path(sys.executable).with_name("kinegraph"))
        env = {**os.environ, "KINEGRAPH_ADMIN_TOKEN": ADMIN, "KINEGRAPH_PUBLIC_BASE_URL": self.base,
               "KINEGRAPH_BODY_READ_TIMEOUT_S": "1.5", "KINEGRAPH_MAX_JSON_FRAMES": "500",
               "KINEGRAPH_MAX_POINTS_PER_REQUEST": "20000", "KINEGRAPH_MAX_JSON_POINTS": "800",
               "KINEGRAPH_MAX_CHUNKS_PER_CAPTURE": "1000",
               "TMPDIR": str(self.tmp)}
        self.log = open(root / "server.log", "wb")
        self.proc = subprocess.Popen([exe, "serve", "--host", "127.0.0.1", "--port", str(self.port), "--data",
                                      str(self.data)], env=env, stdout=self.log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            assert self.proc.poll() is None, (root / "server.log").read_text()[-3000:]
            try:
                if httpx.get(f"{self.base}/healthz", timeout=2).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            time.sleep(0.2)
        else:
            raise RuntimeError("server did not start")
        self.client = httpx.Client(base_url=self.base, headers=H, timeout=60)

    def stop(self) -> None:
        self.client.close()
        self.proc.terminate()
        try:
            self.proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.log.close()

    # ---------------------------------------------------------------- memory
    def _status(self, key: str) -> int:
        for line in open(f"/proc/{self.proc.pid}/status"):
            if line.startswith(key + ":"):
                return int(line.split()[1]) * 1024
        raise KeyError(key)

    def peak_growth_mb(self, fn, warm: bool = True):
        """(result of fn(), the server's peak resident memory during it over its size before, MB).

        With ``warm``, ``fn`` runs once unmeasured first, so what is measured is the request's own
        memory, not modules imported the first time such a file is read (the depth-PNG reader
        imports 60 MB of code once)."""
        if warm:
            fn()
        with open(f"/proc/{self.proc.pid}/clear_refs", "w") as f:
            f.write("5")
        before = self._status("VmRSS")
        out = fn()
        grew = (self._status("VmHWM") - before) / 2**20
        print(f"peak RSS growth {grew:.1f} MB", file=sys.stderr)
        return out, grew

    # ---------------------------------------------------------------- what is stored
    def rows(self, table: str) -> int:
        with sqlite3.connect(self.data / "kinegraph.db") as db:
            return db.execute(f"SELECT count(*) FROM {table}").fetchone()[0]

    def files(self) -> list[str]:
        """Every file in the blob folder and the server's temporary folder."""
        out = []
        for top in (self.data / "blobs", self.tmp):
            for dirpath, _dirs, names in os.walk(top):
                out += [os.path.relpath(os.path.join(dirpath, n), self.root) for n in names]
        return sorted(out)


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    s = Served(tmp_path_factory.mktemp("hostile"))
    yield s
    s.stop()


@pytest.fixture
def clean(served):
    """Asserts that a test leaves the stored state as it found it (rows and files)."""
    before = {t: served.rows(t) for t in ("motions", "capture_chunks")}, served.files()
    yield served
    time.sleep(0.05)
    after = {t: served.rows(t) for t in ("motions", "capture_chunks")}, served.files()
    assert after == before, f"stored state changed: {before} -> {after}"


def _answer(sock: socket.socket) -> str:
    """A whole HTTP answer (head and its Content-Length of body) from a raw socket."""
    buf = b""
    while b"\r\n\r\n" not in buf:
        part = sock.recv(65536)
        if not part:
            return buf.decode(errors="replace")
        buf += part
    head, _, body = buf.partition(b"\r\n\r\n")
    n = next((int(ln.split(b":")[1]) for ln in head.split(b"\r\n") if ln.lower().startswith(b"content-length:")), 0)
    while len(body) < n and (part := sock.recv(65536)):
        body += part
    return (head + b"\r\n\r\n" + body).decode(errors="replace")


def _capture(s: Served, joints: int = 20) -> str:
    r = s.client.post("/api/v1/captures", json={"name": "hostile", "fps": 30, "joint_set": "kinect_v1"})
    assert r.status_code == 201, r.text
    return r.json()["id"]


def _put(s: Served, cid: str, seq: int, data: bytes):
    return s.client.put(f"/api/v1/captures/{cid}/chunks/{seq}", content=data,
                        headers={"X-Chunk-SHA256": hashlib.sha256(data).hexdigest()})


def _npz(members: dict[str, bytes], compress: bool = True) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return buf.getvalue()


def _npy(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, a)
    return buf.getvalue()


def _npy_header(shape: tuple, dtype: str = "<f4") -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": dtype, "fortran_order": False, "shape": shape})
    return buf.getvalue()


M = swing(20, cloud=True)
GOOD = chunk_bytes(M, 0, 20)


def _members(data: bytes) -> dict[str, bytes]:
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        return {n: zf.read(n) for n in zf.namelist()}


# ------------------------------------------------------------------------------- case 1
def test_case1_chunk_with_extra_inflating_members_is_refused_from_headers(clean):
    s = clean
    cid = _capture(s)
    zeros = _npy_header((12_000_000,)) + bytes(48_000_000)  # 48 MB of zeros each, ~47 kB deflated
    body = _npz({**_members(GOOD), **{f"pad{k}.npy": zeros for k in range(8)}})
    assert len(body) < 1_000_000
    r, grew = s.peak_growth_mb(lambda: _put(s, cid, 0, body))
    assert r.status_code == 422 and "'pad" in r.json()["detail"] and "not an array of the wire format" in r.json()["detail"]
    assert grew < BOUND_MB, f"refusing the padded chunk took {grew:.0f} MB"
    assert s.client.get(f"/api/v1/captures/{cid}").json()["received"] == []


def test_case1_known_member_padded_past_its_header_is_refused(clean):
    s = clean
    cid = _capture(s)
    members = _members(GOOD)
    members["valid.npy"] = members["valid.npy"] + bytes(40_000_000)  # header says 20 bools, 40 MB follow
    body = _npz(members)
    r, grew = s.peak_growth_mb(lambda: _put(s, cid, 0, body))
    assert r.status_code == 400 and "valid.npy" in r.json()["detail"] and "declares" in r.json()["detail"]
    assert grew < BOUND_MB, f"{grew:.0f} MB"


def test_case1_live_preview_reads_only_the_last_frame(clean):
    """A stored legitimate chunk: polling the preview reads a frame, not the chunk, every time."""
    s = clean
    m = swing(30, cloud=True)
    n = 1_500_000  # a 18 MB cloud in the last frame
    pts = np.random.default_rng(1).normal(0, 0.5, (n, 3)).astype(np.float32)
    offs = np.concatenate([np.zeros(30, np.int64), [n]])
    data = chunk_bytes(m, 0, 30, points=pts, point_offsets=offs, colors=None)
    cid = _capture(s)
    assert _put(s, cid, 0, data).status_code == 201
    try:
        def poll():
            return [s.client.get(f"/api/v1/captures/{cid}/preview", params={"points": 2000}) for _ in range(5)]

        answers, grew = s.peak_growth_mb(poll, warm=False)
        assert all(a.status_code == 200 for a in answers)
        assert len(answers[-1].json()["points"]) == 2000 and answers[-1].json()["valid"] is True
        assert grew < 15, f"five previews took {grew:.0f} MB"
    finally:  # leave nothing behind: delete the capture's chunk row and file as the test found them
        with sqlite3.connect(s.data / "kinegraph.db") as db:
            db.execute("DELETE FROM capture_chunks WHERE capture_id = ?", (cid,))
        for p in (s.data / "blobs" / "captures" / cid).glob("*"):
            p.unlink()
        (s.data / "blobs" / "captures" / cid).rmdir()


# ------------------------------------------------------------------------------- case 2
def _png(w: int, h: int, bits: int = 16) -> bytes:
    """A valid PNG of w x h zero pixels (greyscale), built row by row so it costs little to make."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    comp = zlib.compressobj(9)
    row = b"\x00" + bytes(w * bits // 8)
    idat = b"".join(comp.compress(row) for _ in range(h)) + comp.flush()
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, bits, 0, 0, 0, 0))
            + chunk(b"IDAT", idat) + chunk(b"IEND", b""))


def _upload(s: Served, name: str, data: bytes):
    return s.client.post("/api/v1/motions", files={"file": (name, data, "application/octet-stream")})


def test_case2_zip_of_huge_depth_pngs_is_refused_from_their_headers(clean):
    s = clean
    big = _png(8000, 8000)  # 128 MB of pixels, ~125 kB as a PNG
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as zf:
        for k in range(6):
            zf.writestr(f"depth/{k:04d}.png", big)
    r, grew = s.peak_growth_mb(lambda: _upload(s, "frames.zip", buf.getvalue()))
    assert r.status_code == 413, r.text
    assert "8000x8000" in r.json()["detail"] and "pixels" in r.json()["detail"]
    assert grew < BOUND_MB, f"{grew:.0f} MB"


def test_case2_many_frames_within_the_pixel_limit_are_refused_by_the_budget(clean):
    s = clean
    frame = _png(4000, 4000)  # 16 M pixels each: allowed alone; 40 of them decode past 768 MiB
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as zf:
        for k in range(40):
            zf.writestr(f"{k:04d}.png", frame)
    r, grew = s.peak_growth_mb(lambda: _upload(s, "frames.zip", buf.getvalue()))
    assert r.status_code == 413, r.text
    assert "40 PNG depth frames of 4000x4000" in r.json()["detail"] and "KINEGRAPH_MAX_DECODE_BYTES" in r.json()["detail"]
    assert grew < BOUND_MB, f"{grew:.0f} MB"


def test_case2_pillow_decompression_bomb_is_4xx_not_500(tmp_path, monkeypatch):
    """Pillow's own bomb check (here tripped by lowering its limit) becomes a 413 ReaderError."""
    from PIL import Image

    from kinegraph.motion.io.budget import BudgetError
    from kinegraph.motion.io.depth_png import read_depth_png

    monkeypatch.setattr(Image, "MAX_IMAGE_PIXELS", 1000)
    p = tmp_path / "0001.png"
    p.write_bytes(_png(64, 64))
    with pytest.raises(BudgetError, match="decompression bomb") as info:
        read_depth_png(p)
    assert info.value.status == 413


# ------------------------------------------------------------------------------- case 3
def _bvh(joints: int, frames: int) -> bytes:
    lines = ["HIERARCHY", "ROOT Hips", "{", "  OFFSET 0 0 0", "  CHANNELS 1 Xposition"]
    for k in range(joints - 1):
        lines += [f"  JOINT J{k}", "  {", "    OFFSET 0 1 0", "    CHANNELS 0", "  }"]
    lines += ["}", "MOTION", f"Frames: {frames}", "Frame Time: 0.033333"]
    return ("\n".join(lines) + "\n" + "0\n" * frames).encode()


def test_case3_bvh_of_many_joints_and_frames_is_refused_before_parsing(clean):
    s = clean
    data = _bvh(256, 20_000)
    assert len(data) < 60_000
    r, grew = s.peak_growth_mb(lambda: _upload(s, "many.bvh", data))
    assert r.status_code == 413, r.text
    d = r.json()["detail"]
    assert "20000 frames of 256 joints" in d and "KINEGRAPH_MAX_DECODE_BYTES" in d
    assert grew < BOUND_MB, f"{grew:.0f} MB"


def test_case3_utkinect_zip_that_inflates_is_refused(clean):
    s = clean
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("actionLabel.txt", "s01_e01\nwalk: 1 2\n")
        zf.writestr("joints_s01_e01.txt", b"0 " * 120_000_000)  # 240 MB of text, ~230 kB deflated
    r, grew = s.peak_growth_mb(lambda: _upload(s, "take.zip", buf.getvalue()))
    assert r.status_code == 413, r.text
    assert "would expand from" in r.json()["detail"] and "UTKinect" in r.json()["detail"]
    assert grew < BOUND_MB, f"{grew:.0f} MB"


# ------------------------------------------------------------------------------- case 4
def test_case4_sequence_numbers_are_bounded_and_missing_is_ranges(clean):
    s = clean
    cid = _capture(s)
    r = _put(s, cid, 1_000_000, GOOD)
    assert r.status_code == 422 and "beyond the limit of 1000 chunks" in r.json()["detail"]
    r = s.client.post(f"/api/v1/captures/{cid}/finish", json={"last_seq": 5000})
    assert r.status_code == 422 and "KINEGRAPH_MAX_CHUNKS_PER_CAPTURE" in r.json()["detail"]
    st = s.client.get(f"/api/v1/captures/{cid}").json()
    assert st["received"] == [] and st["missing"] == []
    # the ranges themselves (no files stored: a pure function of the numbers)
    from kinegraph.services.captures import gaps

    assert gaps([999], 1000) == [(0, 998)]
    assert gaps([0, 2, 3, 7], 8) == [(1, 1), (4, 6)]
    assert gaps([], 3) == [(0, 2)] and gaps([0, 1, 2], 3) == []


def test_case4_a_capture_with_a_far_chunk_answers_small(served):
    s = served
    cid = _capture(s)
    assert _put(s, cid, 999, chunk_bytes(M, 0, 20)).status_code == 201
    st = s.client.get(f"/api/v1/captures/{cid}")
    assert st.json()["missing"] == [[0, 998]] and st.json()["missing_count"] == 999
    assert len(st.content) < 2000
    r = s.client.post(f"/api/v1/captures/{cid}/finish", json={"last_seq": 999})
    assert r.status_code == 409 and r.json()["missing"] == [[0, 998]] and len(r.content) < 2000
    listing = s.client.get("/api/v1/captures")
    assert listing.status_code == 200 and len(listing.content) < 20_000


# ------------------------------------------------------------------------------- case 5
def test_case5_chunk_over_its_own_limit_is_refused_before_reading(clean):
    s = clean
    cid = _capture(s)

    def send():
        with socket.create_connection(("127.0.0.1", s.port), timeout=10) as sock:
            sock.sendall((f"PUT /api/v1/captures/{cid}/chunks/0 HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {ADMIN}\r\n"
                          f"X-Chunk-SHA256: {'0' * 64}\r\nContent-Length: {400 * 2**20}\r\n\r\n").encode())
            sock.sendall(bytes(1024))
            return _answer(sock)

    answer, grew = s.peak_growth_mb(send)
    assert answer.startswith("HTTP/1.1 413") and "KINEGRAPH_MAX_CHUNK_BYTES" in answer
    assert grew < BOUND_MB


def test_case5_streamed_chunk_past_the_limit_is_cut_off(clean, monkeypatch):
    """Without a Content-Length (chunked encoding) the body is counted as it streams to disk."""
    s = clean
    cid = _capture(s)
    sent = 0

    def body():
        nonlocal sent
        for _ in range(80):  # 80 MB, past the 64 MiB chunk limit
            sent += 1
            yield bytes(2**20)

    def send():
        return s.client.put(f"/api/v1/captures/{cid}/chunks/0", content=body(), headers={"X-Chunk-SHA256": "0" * 64})

    try:
        r, grew = s.peak_growth_mb(send)
        assert r.status_code == 413 and "KINEGRAPH_MAX_CHUNK_BYTES" in r.json()["detail"]
    except httpx.HTTPError:  # the server may close the connection while the client still sends
        grew = 0
    assert grew < BOUND_MB, f"{grew:.0f} MB"


def test_case5_a_body_that_stalls_is_answered_408(clean):
    s = clean
    cid = _capture(s)
    with socket.create_connection(("127.0.0.1", s.port), timeout=20) as sock:
        t0 = time.monotonic()
        sock.sendall((f"PUT /api/v1/captures/{cid}/chunks/0 HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {ADMIN}\r\n"
                      f"X-Chunk-SHA256: {'0' * 64}\r\nContent-Length: {50 * 2**20}\r\n\r\n0123456789").encode())
        answer = _answer(sock)
        waited = time.monotonic() - t0
    assert answer.startswith("HTTP/1.1 408"), answer[:200]
    assert "stopped arriving" in answer and "after 10 bytes" in answer
    assert 1.0 < waited < 15, waited
    # the same for a motion upload (a multipart body)
    with socket.create_connection(("127.0.0.1", s.port), timeout=20) as sock:
        sock.sendall((f"POST /api/v1/motions HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {ADMIN}\r\n"
                      f"Content-Type: multipart/form-data; boundary=XyZ\r\nContent-Length: {100 * 2**20}\r\n\r\n"
                      f"--XyZ\r\nContent-Disposition: form-data; name=\"file\"; filename=\"a.npz\"\r\n\r\nPK").encode())
        answer = _answer(sock)
    assert answer.startswith("HTTP/1.1 408"), answer[:200]
    assert "stopped arriving" in answer


def test_case5_stalled_bodies_hold_no_database_connection(clean):
    """Twenty chunk bodies that stall (more than the 15 pooled connections) leave the server
    answering: /healthz and a request that reads the database answer at once, not after the
    stalled bodies time out."""
    s = clean
    cid = _capture(s)
    socks = []
    try:
        for _ in range(20):
            sock = socket.create_connection(("127.0.0.1", s.port), timeout=20)
            sock.sendall((f"PUT /api/v1/captures/{cid}/chunks/0 HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {ADMIN}\r\n"
                          f"X-Chunk-SHA256: {'0' * 64}\r\nContent-Length: {2**20}\r\n\r\n0123").encode())
            socks.append(sock)
        time.sleep(0.2)
        t0 = time.monotonic()
        assert s.client.get("/healthz").status_code == 200
        assert s.client.get(f"/api/v1/captures/{cid}").status_code == 200
        waited = time.monotonic() - t0
        assert waited < 0.7, f"answered after {waited:.2f} s: the stalled bodies hold the database"
        answers = [_answer(sock) for sock in socks]
        assert all(a.startswith("HTTP/1.1 408") for a in answers), answers[0][:100]
    finally:
        for sock in socks:
            sock.close()


# ------------------------------------------------------------------------------- case 6
def _stored_motion(s: Served, frames: int, points_per_frame: int) -> dict:
    m = swing(frames, name="long")
    rng = np.random.default_rng(0)
    offs = np.arange(frames + 1, dtype=np.int64) * points_per_frame
    pts = (m.joints[np.repeat(np.arange(frames), points_per_frame), 0] +
           rng.normal(0, 0.02, (frames * points_per_frame, 3))).astype(np.float32)
    m = m.replace(points=pts, point_offsets=offs)
    from kinegraph.motion.io import save_npz

    buf = io.BytesIO()
    save_npz(m, buf)
    r = _upload(s, "long.npz", buf.getvalue())
    assert r.status_code == 201, r.text
    return r.json()[0]


def test_case6_json_frames_come_in_pages_and_healthz_stays_fast(served):
    s = served
    row = _stored_motion(s, 20_000, 2)
    mid = row["id"]
    try:
        r, grew = s.peak_growth_mb(lambda: s.client.get(f"/api/v1/motions/{mid}/frames", params={"format": "json"}))
        assert r.status_code == 200
        page = r.json()
        # a page of at most max_json_points (800 here: 400 frames of 2 points) ...
        assert page["start"] == 0 and page["stop"] == 400 and page["next_start"] == 400
        assert len(page["joints"]) == 400 and len(page["points"]) == 800 and page["point_offsets"][-1] == 800
        assert r.headers["x-kinegraph-next-start"] == "400" and 'rel="next"' in r.headers["link"]
        assert grew < BOUND_MB, f"{grew:.0f} MB"
        # ... and max_json_frames (500 here) frames; the next page follows on
        r = s.client.get(f"/api/v1/motions/{mid}/frames", params={"format": "json", "points": "false", "start": 400})
        page = r.json()
        assert (page["start"], page["stop"], page["next_start"], len(page["joints"])) == (400, 900, 900, 500)
        assert np.allclose(page["joints"], swing(20_000).joints[400:900])
        # the cloud caps a page: 20,000 points at 2 a frame is 10,000 frames of npz
        r = s.client.get(f"/api/v1/motions/{mid}/frames", params={"start": 100})
        z = np.load(io.BytesIO(r.content))
        assert z["joints"].shape[0] == 10_000 and z["points"].shape[0] == 20_000 and r.headers["x-kinegraph-next-start"] == "10100"
        assert str(z["name"]) == "long"
        # skeleton only: the whole motion in one streamed npz, identical to the stored frames
        r, grew = s.peak_growth_mb(lambda: s.client.get(f"/api/v1/motions/{mid}/frames", params={"points": "false"}))
        z = np.load(io.BytesIO(r.content))
        assert z["joints"].shape == (20_000, 20, 3) and "link" not in r.headers
        assert np.array_equal(z["joints"], swing(20_000).joints)
        assert grew < BOUND_MB, f"{grew:.0f} MB"
        # /healthz answers quickly while frame pages are being read
        import threading

        stop = threading.Event()

        def reader():
            with httpx.Client(base_url=s.base, headers=H, timeout=60) as c:
                while not stop.is_set():
                    c.get(f"/api/v1/motions/{mid}/frames", params={"format": "json", "points": "false"})

        threads = [threading.Thread(target=reader) for _ in range(3)]
        for t in threads:
            t.start()
        try:
            time.sleep(0.3)
            worst = 0.0
            for _ in range(10):
                t0 = time.monotonic()
                assert s.client.get("/healthz").status_code == 200
                worst = max(worst, time.monotonic() - t0)
                time.sleep(0.05)
        finally:
            stop.set()
            for t in threads:
                t.join()
        assert worst < 1.0, f"/healthz took {worst:.2f} s under three JSON readers"
    finally:
        assert s.client.delete(f"/api/v1/motions/{mid}").status_code == 204


# ------------------------------------------------------------------------------- case 7
def test_case7_long_path_segments_are_4xx(clean):
    s = clean
    for path in ("/" + "a" * 300, "/v/" + "b" * 300, "/v/x/" + "é" * 200, "/assets/" + "c" * 256 + "/x.js"):
        r = s.client.get(path)
        assert r.status_code == 414, (path[:20], r.status_code)
        assert "more than 255" in r.json()["detail"]
    assert s.client.get("/" + "a" * 255).status_code == 200  # the editor's page for an unknown path


def test_case7_npy_header_declaring_a_huge_shape_is_4xx(clean):
    s = clean
    cid = _capture(s)
    members = _members(GOOD)
    for name, shape, dtype in (("joint_conf.npy", (10**12,), "|u1"), ("points.npy", (10**12, 3), "<f4"),
                               ("joints.npy", (10**6, 10**6, 3), "<f4"), ("valid.npy", (20, 10**11), "|b1")):
        hostile = {**members, name: _npy_header(shape, dtype) + b"\0" * 64}
        r, grew = s.peak_growth_mb(lambda: _put(s, cid, 0, _npz(hostile)))
        assert 400 <= r.status_code < 500, (name, r.status_code, r.text)
        assert name[:-4] in r.json()["detail"], r.json()["detail"]
        assert grew < BOUND_MB
    # the same shapes in a native motion upload
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("joints.npy", _npy_header((10**12, 20, 3)))
        zf.writestr("timestamps_us.npy", _npy(np.zeros(1, np.int64)))
        zf.writestr("joint_conf.npy", _npy(np.zeros((1, 20), np.uint8)))
    r = _upload(s, "huge.npz", buf.getvalue())
    assert r.status_code in (413, 422) and "joints" in r.json()["detail"]


# ------------------------------------------------------------------------------- case 11
def test_case11_csv_with_a_million_extra_columns_is_refused(clean):
    from kinegraph.motion.joints import KINECT_V1_NAMES

    s = clean
    cols = ["Timestamp"] + [f"{j}{a}" for j in KINECT_V1_NAMES for a in "XYZ"] + ["User-ID", "Action"]
    extra = [f"x{k}" for k in range(1_000_000)]
    header = ",".join(cols + extra) + ","
    rows = [",".join([str(33.3 * f)] + ["0"] * 60 + ["1", "wave"] + ["0"] * 1_000_000) + "," for f in range(3)]
    data = ("\n".join([header, *rows]) + "\n").encode()
    r, grew = s.peak_growth_mb(lambda: _upload(s, "wide.csv", data))
    assert r.status_code == 422, r.text
    assert "1,000,063 columns" in r.json()["detail"]
    assert grew < BOUND_MB, f"{grew:.0f} MB"


def test_case11_csv_without_a_usable_frame_is_refused(clean):
    from kinegraph.motion.joints import KINECT_V1_NAMES

    s = clean
    cols = ["Timestamp"] + [f"{j}{a}" for j in KINECT_V1_NAMES for a in "XYZ"] + ["User-ID", "Action"]
    rows = [",".join([str(33.3 * f)] + ["0"] * 60 + ["1", "wave"]) + "," for f in range(30)]
    data = ("\n".join([",".join(cols) + ",", *rows]) + "\n").encode()
    r = _upload(s, "zeros.csv", data)
    assert r.status_code == 422, r.text
    assert "no usable frame" in r.json()["detail"] and "30 frames" in r.json()["detail"]


# ------------------------------------------------------------------------------- the probe
def test_the_memory_probe_sees_a_real_allocation(served):
    """The probe is not blind: a legitimate ~100 MB upload grows the server by well over BOUND."""
    s = served
    m = swing(100, name="cloudy")
    n = 8_000_000
    pts = np.random.default_rng(2).normal(0, 0.5, (n, 3)).astype(np.float32)
    m = m.replace(points=pts, point_offsets=np.linspace(0, n, 101).astype(np.int64))
    from kinegraph.motion.io import save_npz

    buf = io.BytesIO()
    save_npz(m, buf)
    r, grew = s.peak_growth_mb(lambda: _upload(s, "cloudy.npz", buf.getvalue()), warm=False)
    assert r.status_code == 201, r.text
    assert grew > 2 * BOUND_MB, f"a 96 MB cloud grew the server by only {grew:.0f} MB: the probe does not measure"
    assert s.client.delete(f"/api/v1/motions/{r.json()[0]['id']}").status_code == 204
