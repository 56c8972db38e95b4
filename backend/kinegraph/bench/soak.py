"""Soak on loopback: 20 clients mixing every kind of request, 5 % of them malformed, for minutes.

Starts a real ``kinegraph serve`` (SQLite, in-process runner, its own TMPDIR) in a temporary
folder, publishes an animation of two skeleton-only demo motions, then:

1. **reference** — one client runs each kind of request once, in turn (latencies alone), and
   ``/healthz`` is timed on the idle server;
2. **soak** — ``clients`` clients for ``seconds`` seconds, each picking at random: motion uploads
   (15 %), chunked capture uploads with a preview and finish (20 %), live previews (15 %), public
   package reads (25 %), frame downloads as JSON or npz (10 %), builds (5 %), ``/healthz`` (5 %)
   and malformed requests (5 %, every 20th request of a client, staggered: garbage or padded
   chunks, a bad checksum, a sequence number past the limit, a truncated npz, a hostile BVH, a 300-byte path segment, a bad JSON body, a CSV
   without a usable frame, a frame range outside the motion, an npy header of 10^12 elements),
   while ``/healthz`` is timed twice a second and the server's resident memory sampled;
3. **after** — jobs are given a minute to end, then counted, and the blob folder and the
   server's TMPDIR are searched for files no database row refers to.

Figures: requests, 5xx answers (must be 0), malformed requests answered 4xx (must be all),
other failures, the server's resident memory after warm-up (the first fifth of the soak) and at
the end, its growth against ``RSS_BOUND_MB``, the peak, stuck jobs, leftover files, and the
p50 latency and ``/healthz`` p95 under load beside the reference's.
"""

from __future__ import annotations

import asyncio
import functools
import hashlib
import io
import os
import random
import sqlite3
import tempfile
import time
from pathlib import Path

import numpy as np

from kinegraph.bench.served import free_port, start_server, stop_server

DESCRIPTION = "20 clients mixing uploads, chunks, previews, packages, frames and builds, 5 % malformed (loopback)"
ADMIN = "soak-bench-admin-token-0123456789abcdef"
#: Growth of the API server's resident memory from warm-up to the end that the soak allows (MB):
#: every request is bounded (decode budget, chunk and page limits), so memory must level off;
#: the margin covers SQLite's page cache, Python's allocator arenas and caches filling up.
RSS_BOUND_MB = 150
#: What each request kind's share of the mix is (malformed: MALFORMED_SHARE).
MIX = {"upload": 15, "capture": 20, "preview": 15, "package": 25, "frames": 10, "build": 5, "healthz": 5}
MALFORMED_SHARE = 0.05
_MALFORMED_EVERY = round(1 / MALFORMED_SHARE)




def _h() -> dict[str, str]:
    return {"Authorization": f"Bearer {ADMIN}"}






# ------------------------------------------------------------------------------ memory
def _rss(pid: int) -> int:
    try:
        for line in open(f"/proc/{pid}/status"):
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def _children(pid: int) -> list[int]:
    out = []
    try:
        for tid in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{tid}/children") as f:
                out += [int(c) for c in f.read().split()]
    except OSError:
        pass
    return out + [g for c in out for g in _children(c)]


# ------------------------------------------------------------------------------ payloads
def _motion(frames: int, seed: int, name: str):
    from kinegraph.motion.types import Motion

    rng = np.random.default_rng(seed)
    base = rng.normal(0, 0.3, (1, 20, 3)).astype(np.float32) + np.array([0, 1, 2.5], np.float32)
    t = np.arange(frames)[:, None, None]
    joints = base + 0.1 * np.sin(2 * np.pi * t / 40.0 + np.arange(3)).astype(np.float32)
    return Motion.from_joints(joints, 30.0, name=name)


def _npz_bytes(m) -> bytes:
    from kinegraph.motion.io import save_npz

    buf = io.BytesIO()
    save_npz(m, buf)
    return buf.getvalue()


def _chunk(seq: int, frames: int = 30, points: int = 500, seed: int = 0, **extra) -> bytes:
    rng = np.random.default_rng(seed * 1000 + seq)
    t = (np.arange(frames) + seq * frames) * 33_333
    j = rng.normal(0, 0.3, (frames, 20, 3)).astype(np.float32) + np.float32(2.0)
    offs = np.arange(frames + 1, dtype=np.int64) * points
    buf = io.BytesIO()
    np.savez(buf, timestamps_us=t.astype(np.int64), joints=j, joint_conf=np.full((frames, 20), 2, np.uint8),
             points=rng.normal(0, 0.5, (points * frames, 3)).astype(np.float32), point_offsets=offs, **extra)
    return buf.getvalue()


@functools.lru_cache(maxsize=256)
def _take_chunk(seq: int, seed: int) -> bytes:
    """A client's chunk ``seq``, made once (the clients' own CPU is not what is measured)."""
    return _chunk(seq, seed=seed)


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _npy_header(shape: tuple, dtype: str) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": dtype, "fortran_order": False, "shape": shape})
    return buf.getvalue()


def _huge_shape_chunk() -> bytes:
    import zipfile

    good = _chunk(0, frames=5, points=10)
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(good)) as src, zipfile.ZipFile(out, "w") as dst:
        for name in src.namelist():
            data = src.read(name) if name != "joint_conf.npy" else _npy_header((10**12,), "|u1") + bytes(64)
            dst.writestr(name, data)
    return out.getvalue()


def _payloads() -> dict[str, bytes]:
    from kinegraph.motion.joints import KINECT_V1_NAMES

    cols = ["Timestamp"] + [f"{j}{a}" for j in KINECT_V1_NAMES for a in "XYZ"] + ["User-ID", "Action"]
    csv = "\n".join([",".join(cols) + ","] + [",".join([str(33.3 * f)] + ["0"] * 60 + ["1", "wave"]) + ","
                                              for f in range(30)]) + "\n"
    bvh = "\n".join(["HIERARCHY", "ROOT Hips", "{", "  OFFSET 0 0 0", "  CHANNELS 1 Xposition"]
                    + [ln for k in range(255) for ln in (f"  JOINT J{k}", "  {", "    OFFSET 0 1 0", "    CHANNELS 0", "  }")]
                    + ["}", "MOTION", "Frames: 200000", "Frame Time: 0.033333"]) + "\n" + "0\n" * 1000
    motion = _npz_bytes(_motion(120, 1, "soak"))
    return {
        "motion": motion, "truncated": motion[: len(motion) // 2], "csv_empty": csv.encode(), "bvh_huge": bvh.encode(),
        "padded_chunk": _chunk(0, frames=5, points=10, pad=np.zeros(4_000_000, np.float32)),
        "huge_shape_chunk": _huge_shape_chunk(),
    }


# ------------------------------------------------------------------------------ the clients
class Tally:
    def __init__(self) -> None:
        self.requests = 0
        self.s5xx: list[str] = []
        self.failures: list[str] = []
        self.malformed = 0
        self.malformed_4xx = 0
        self.lat: dict[str, list[float]] = {}

    def note(self, kind: str, status: int, seconds: float, what: str) -> None:
        self.requests += 1
        self.lat.setdefault(kind, []).append(seconds)
        if status >= 500:
            self.s5xx.append(f"{what}: {status}")


class Client:
    def __init__(self, http, ctx: dict, tally: Tally, rnd: random.Random, cid: int) -> None:
        self.http, self.ctx, self.t, self.rnd, self.id = http, ctx, tally, rnd, cid
        self.captures: list[str] = []
        self.n = 0

    async def req(self, kind: str, method: str, path: str, ok: tuple[int, ...], **kw):
        t0 = time.perf_counter()
        try:
            r = await self.http.request(method, path, **kw)
        except Exception as exc:  # noqa: BLE001 - every failure is counted
            self.t.failures.append(f"{method} {path[:60]}: {type(exc).__name__}")
            return None
        self.t.note(kind, r.status_code, time.perf_counter() - t0, f"{method} {path[:60]}")
        if r.status_code not in ok and r.status_code < 500:
            self.t.failures.append(f"{method} {path[:60]}: {r.status_code} {r.text[:80]}")
        return r

    # -------------------------------------------------------------- well-formed
    async def upload(self) -> None:
        self.n += 1
        r = await self.req("upload", "POST", "/api/v1/motions", (201,),
                           files={"file": (f"c{self.id}-{self.n}.npz", self.ctx["payloads"]["motion"])})
        if r is not None and r.status_code == 201 and self.rnd.random() < 0.5:
            await self.req("upload", "DELETE", f"/api/v1/motions/{r.json()[0]['id']}", (204,))

    async def capture(self) -> None:
        self.n += 1
        r = await self.req("capture", "POST", "/api/v1/captures", (201,),
                           json={"name": f"soak {self.id}-{self.n}", "fps": 30, "joint_set": "kinect_v1",
                                 "client_capture_id": f"soak-{self.id}-{self.n}-{time.monotonic_ns()}"})
        if r is None or r.status_code != 201:
            return
        cid = r.json()["id"]
        self.captures = (self.captures + [cid])[-3:]
        n = self.rnd.randint(1, 3)
        for seq in range(n):
            data = _take_chunk(seq, self.id)
            await self.req("capture", "PUT", f"/api/v1/captures/{cid}/chunks/{seq}", (201,), content=data,
                           headers={"X-Chunk-SHA256": _sha(data)})
            await self.req("preview", "GET", f"/api/v1/captures/{cid}/preview", (200,))
        if self.rnd.random() < 0.8:  # some takes stay open (an agent that went away)
            await self.req("capture", "POST", f"/api/v1/captures/{cid}/finish", (200, 202), json={"last_seq": n - 1})

    async def preview(self) -> None:
        cid = self.rnd.choice(self.captures) if self.captures else self.ctx["capture"]
        await self.req("preview", "GET", f"/api/v1/captures/{cid}/preview", (200,))

    async def package(self) -> None:
        token = self.ctx["token"]
        r = await self.req("package", "GET", f"/api/v1/public/{token}/package/manifest.json", (200,))
        if r is not None and r.status_code == 200:
            blocks = [b["file"] for b in r.json().get("blocks", [])]
            if blocks:
                await self.req("package", "GET", f"/api/v1/public/{token}/package/{self.rnd.choice(blocks)}", (200,))

    async def frames(self) -> None:
        mid = self.ctx["motion"]
        fmt = self.rnd.choice(["json", "npz"])
        await self.req("frames", "GET", f"/api/v1/motions/{mid}/frames", (200,),
                       params={"format": fmt, "start": self.rnd.randint(0, 100)})

    async def build(self) -> None:
        r = await self.req("build", "POST", f"/api/v1/animations/{self.ctx['animation']}/build", (202,))
        if r is None or r.status_code != 202:
            return
        job = r.json()["id"]
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            await asyncio.sleep(0.5)
            s = await self.req("build", "GET", f"/api/v1/jobs/{job}", (200,))
            if s is None or s.json().get("status") in ("succeeded", "failed", "cancelled"):
                return

    async def healthz(self) -> None:
        await self.req("healthz", "GET", "/healthz", (200,))

    # -------------------------------------------------------------- malformed
    async def malformed(self) -> None:
        p = self.ctx["payloads"]
        cid = self.rnd.choice(self.captures) if self.captures else self.ctx["capture"]
        garbage = b"\x00garbage" * 64
        cases = [
            ("PUT", f"/api/v1/captures/{cid}/chunks/0", {"content": garbage, "headers": {"X-Chunk-SHA256": _sha(garbage)}}),
            ("PUT", f"/api/v1/captures/{cid}/chunks/0",
             {"content": p["padded_chunk"], "headers": {"X-Chunk-SHA256": _sha(p["padded_chunk"])}}),
            ("PUT", f"/api/v1/captures/{cid}/chunks/0",
             {"content": p["huge_shape_chunk"], "headers": {"X-Chunk-SHA256": _sha(p["huge_shape_chunk"])}}),
            ("PUT", f"/api/v1/captures/{cid}/chunks/1", {"content": p["motion"], "headers": {"X-Chunk-SHA256": "0" * 64}}),
            ("PUT", f"/api/v1/captures/{cid}/chunks/99999999", {"content": garbage, "headers": {"X-Chunk-SHA256": _sha(garbage)}}),
            ("POST", "/api/v1/motions", {"files": {"file": ("broken.npz", p["truncated"])}}),
            ("POST", "/api/v1/motions", {"files": {"file": ("huge.bvh", p["bvh_huge"])}}),
            ("POST", "/api/v1/motions", {"files": {"file": ("zeros.csv", p["csv_empty"])}}),
            ("GET", "/" + "x" * 300, {}),
            ("GET", "/v/" + "y" * 300, {}),
            ("POST", "/api/v1/captures", {"content": b"{not json", "headers": {"Content-Type": "application/json"}}),
            ("GET", f"/api/v1/motions/{self.ctx['motion']}/frames", {"params": {"start": 10**6}}),
        ]
        method, path, kw = self.rnd.choice(cases)
        self.t.malformed += 1
        r = await self.req("malformed", method, path, tuple(range(400, 500)), **kw)
        if r is not None and 400 <= r.status_code < 500:
            self.t.malformed_4xx += 1

    async def one(self, made: int = 0) -> None:
        """This client's request number ``made``: every ``1 / MALFORMED_SHARE``-th one malformed
        (staggered by client, so a short run holds some whatever the machine's speed), else a
        kind drawn by ``MIX``'s weights."""
        if (made + self.id) % _MALFORMED_EVERY == 0:
            return await self.malformed()
        kind = self.rnd.choices(list(MIX), weights=list(MIX.values()))[0]
        await getattr(self, kind)()

    async def loop(self, stop_at: float, min_requests: int = 0) -> None:
        """Requests until ``stop_at`` and until this client has made ``min_requests`` (a run's size
        that does not depend on how busy the machine is)."""
        made = 0
        while time.monotonic() < stop_at or made < min_requests:
            await self.one(made)
            made += 1


async def _soak(base: str, ctx: dict, clients: int, seconds: float, pid: int, min_requests: int = 0) -> dict:
    import httpx

    limits = httpx.Limits(max_connections=clients + 8, max_keepalive_connections=clients + 8)
    async with httpx.AsyncClient(base_url=base, headers=_h(), timeout=120, limits=limits) as http:
        # the reference: each kind once, alone, on the idle server
        ref = Tally()
        c0 = Client(http, ctx, ref, random.Random(0), 0)
        for kind in MIX:
            await getattr(c0, kind)()
        ref_health = []
        for _ in range(20):
            t0 = time.perf_counter()
            await http.get("/healthz")
            ref_health.append(time.perf_counter() - t0)
            await asyncio.sleep(0.02)
        # the soak
        tally = Tally()
        t_start = time.monotonic()
        stop_at = t_start + seconds
        samples: list[tuple[float, int, int]] = []
        health: list[float] = []

        running = [True]

        async def watch() -> None:
            while running[0]:
                t0 = time.perf_counter()
                try:
                    r = await http.get("/healthz", timeout=30)
                    health.append(time.perf_counter() - t0)
                    if r.status_code >= 500:
                        tally.s5xx.append(f"/healthz: {r.status_code}")
                except Exception as exc:  # noqa: BLE001
                    tally.failures.append(f"/healthz: {type(exc).__name__}")
                tree = _rss(pid) + sum(_rss(c) for c in _children(pid))
                samples.append((time.monotonic() - t_start, _rss(pid), tree))
                await asyncio.sleep(0.5)

        rnd = random.Random(13)
        workers = [Client(http, ctx, tally, random.Random(rnd.random()), k + 1) for k in range(clients)]
        async def work() -> None:
            await asyncio.gather(*[w.loop(stop_at, min_requests) for w in workers])
            running[0] = False

        await asyncio.gather(watch(), work())
        wall = time.monotonic() - t_start
    warm = [s for s in samples if s[0] >= 0.2 * seconds] or samples
    end = samples[-max(1, len(samples) // 20):]
    rss_warm = float(np.median([s[1] for s in warm[:max(1, len(warm) // 10)]]))
    rss_end = float(np.median([s[1] for s in end]))
    all_lat = [x for k, v in tally.lat.items() if k != "malformed" for x in v]
    ref_lat = [x for k, v in ref.lat.items() for x in v]
    return {
        "tally": tally, "ref": ref, "wall": wall,
        "rss_warm": rss_warm, "rss_end": rss_end, "rss_peak": max(s[1] for s in samples),
        "tree_end": float(np.median([s[2] for s in end])),
        "p50_ms": 1000 * float(np.percentile(all_lat, 50)) if all_lat else 0.0,
        "p50_ms_alone": 1000 * float(np.percentile(ref_lat, 50)) if ref_lat else 0.0,
        "healthz_p95_ms": 1000 * float(np.percentile(health, 95)) if health else 0.0,
        "healthz_p95_ms_alone": 1000 * float(np.percentile(ref_health, 95)),
    }


# ------------------------------------------------------------------------------ setup and accounting
def _setup(base: str) -> dict:
    import httpx

    from kinegraph.motion.synth.synthetic import demo_motions

    with httpx.Client(base_url=base, headers=_h(), timeout=300) as c:
        ids = []
        for m in demo_motions()[:2]:
            r = c.post("/api/v1/motions", files={"file": (f"{m.name}.npz", _npz_bytes(m))})
            r.raise_for_status()
            ids.append(r.json()[0]["id"])
        aid = c.post("/api/v1/animations", json={"name": "soak", "motion_ids": ids}).json()["id"]
        job = c.post(f"/api/v1/animations/{aid}/build").json()
        deadline = time.monotonic() + 300
        while c.get(f"/api/v1/jobs/{job['id']}").json()["status"] not in ("succeeded", "failed", "cancelled"):
            if time.monotonic() > deadline:
                raise RuntimeError("the soak's first build did not finish in 5 minutes")
            time.sleep(0.3)
        token = c.post("/api/v1/shares", json={"animation_id": aid}).json()["token"]
        cap = c.post("/api/v1/captures", json={"name": "soak base", "fps": 30}).json()["id"]
        data = _chunk(0)
        c.put(f"/api/v1/captures/{cap}/chunks/0", content=data, headers={"X-Chunk-SHA256": _sha(data)}).raise_for_status()
    return {"animation": aid, "token": token, "motion": ids[0], "capture": cap, "payloads": _payloads()}


def _stuck_jobs(db_path: Path, wait_s: float = 60.0) -> int:
    deadline = time.monotonic() + wait_s
    while True:
        with sqlite3.connect(db_path) as db:
            n = db.execute("SELECT count(*) FROM jobs WHERE status IN ('queued', 'running')").fetchone()[0]
        if n == 0 or time.monotonic() > deadline:
            return int(n)
        time.sleep(1.0)


def _leftovers(data: Path, tmp: Path) -> list[str]:
    """Files no database row refers to: temporaries anywhere in the blob folder, chunk and motion
    files without a row, version folders without a version, anything in the server's TMPDIR."""
    blobs = data / "blobs"
    with sqlite3.connect(data / "kinegraph.db") as db:
        keys = {k for (k,) in db.execute("SELECT blob_key FROM motions")}
        keys |= {k for (k,) in db.execute("SELECT blob_key FROM capture_chunks")}
        versions = {v for (v,) in db.execute("SELECT id FROM graph_versions")}
    out = []
    for dirpath, dirs, files in os.walk(blobs):
        rel_dir = Path(dirpath).relative_to(blobs)
        for name in files + [d for d in dirs if d.startswith((".tmp-", ".old-"))]:
            rel = (rel_dir / name).as_posix()
            top = rel.split("/", 1)[0]
            if name.startswith((".tmp-", ".old-")):
                out.append(rel)
            elif top in ("motions", "captures") and rel not in keys:
                out.append(rel)
            elif top == "versions" and rel.split("/")[1] not in versions:
                out.append(rel)
    for dirpath, _dirs, files in os.walk(tmp):
        out += [f"TMPDIR/{Path(dirpath, n).relative_to(tmp)}" for n in files]
    return out


def measure(seconds: float = 300.0, clients: int = 20, min_requests_each: int = 0) -> dict:
    """Run the soak on loopback and return its figures (the server is always stopped); each client
    goes on past ``seconds`` until it has made ``min_requests_each`` requests."""
    with tempfile.TemporaryDirectory(prefix="kinegraph-soak-") as root:
        data, tmp = Path(root) / "data", Path(root) / "tmp"
        data.mkdir()
        tmp.mkdir()
        port = free_port()
        base = f"http://127.0.0.1:{port}"
        proc = start_server(data, port, ADMIN, env={"TMPDIR": str(tmp), "KINEGRAPH_BODY_READ_TIMEOUT_S": "10"})
        try:
            ctx = _setup(base)
            res = asyncio.run(_soak(base, ctx, clients, seconds, proc.pid, min_requests_each))
            stuck = _stuck_jobs(data / "kinegraph.db")
            left = _leftovers(data, tmp)
            alive = proc.poll() is None
        finally:
            stop_server(proc)
    t: Tally = res["tally"]
    growth = (res["rss_end"] - res["rss_warm"]) / 2**20
    return {
        "seconds": round(res["wall"], 1), "clients": clients, "requests": t.requests,
        "req_per_s": t.requests / res["wall"], "5xx": len(t.s5xx), "malformed": t.malformed,
        "malformed_4xx": t.malformed_4xx, "failures": len(t.failures),
        "rss_warm_MB": res["rss_warm"] / 2**20, "rss_end_MB": res["rss_end"] / 2**20, "rss_growth_MB": growth,
        "rss_bound_MB": RSS_BOUND_MB, "rss_within_bound": growth <= RSS_BOUND_MB,
        "rss_peak_MB": res["rss_peak"] / 2**20, "tree_rss_end_MB": res["tree_end"] / 2**20,
        "stuck_jobs": stuck, "leftover_files": len(left), "server_alive": alive,
        "p50_ms": res["p50_ms"], "p50_ms_alone": res["p50_ms_alone"],
        "p50_ratio": res["p50_ms"] / res["p50_ms_alone"] if res["p50_ms_alone"] else 0.0,
        "healthz_p95_ms": res["healthz_p95_ms"], "healthz_p95_ms_alone": res["healthz_p95_ms_alone"],
        "healthz_p95_ratio": res["healthz_p95_ms"] / res["healthz_p95_ms_alone"] if res["healthz_p95_ms_alone"] else 0.0,
        "first_5xx": "; ".join(t.s5xx[:3]) or "-", "first_failures": "; ".join(t.failures[:3]) or "-",
        "first_leftovers": "; ".join(left[:3]) or "-",
    }


def run(quick: bool, seconds: float | None = None) -> dict:
    """``kinegraph bench soak``: 5 minutes (``--quick``: 20 s; ``--seconds`` sets it), 20 clients."""
    return measure(seconds=seconds if seconds is not None else (20.0 if quick else 300.0), clients=20)
