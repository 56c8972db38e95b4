"""MP4 (H.264), animated GIF and animated WebP of a clip, rendered headless, and a poster PNG.

The renderer is numpy: it draws either the clip's point clouds (captured colours where there are
any, else shaded by depth) or the body (points sampled on the GLB's body mesh, skinned by the
fitted rig each frame and lit by their normals), as 2 x 2-pixel splats with a z-buffer, seen from
the capture's camera side (orthographic, x to the right, y up), framed once for the whole clip so
the figure's movement over the floor shows. Frames go to Debian's ``ffmpeg`` through a pipe as
raw RGB: libx264 (yuv420p, +faststart) for MP4, a palette pass for GIF, libwebp for WebP (both
looping). The poster is
the clip's middle frame.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

from kinegraph.export.clip import Clip, clip_joints, clip_present, frame_cloud, has_clouds
from kinegraph.export.rig import PARENT, fit_rig, rest_offsets

BACKGROUND = np.array([22, 24, 30], np.uint8)
BODY_RGB = np.array([150, 185, 230], np.float32)
#: body points sampled on the mesh surface
BODY_POINTS = 30_000
DEFAULT_SIZE = {"mp4": (640, 480), "gif": (320, 240), "webp": (480, 360)}


def _ffmpeg() -> str:
    path = shutil.which("ffmpeg")
    if path is None:
        raise ValueError("video exports need ffmpeg, which is not installed on this server (Debian package 'ffmpeg'); "
                         "choose bvh, glb or ply, or install it")
    return path


def _body_samples(offsets: np.ndarray, n: int, rng: np.random.Generator):
    """Points (n, 3), normals (n, 3) and joints (n,) on the body mesh in the rest pose (root at 0)."""
    from kinegraph.export.gltf import body_mesh

    rest = np.zeros((20, 3))
    for j in range(1, 20):
        rest[j] = rest[PARENT[j]] + offsets[j]
    P, N, T, Jv = body_mesh(rest, offsets)
    a, b, c = P[T[:, 0]], P[T[:, 1]], P[T[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    tri = rng.choice(len(T), size=n, p=area / area.sum())
    r1, r2 = np.sqrt(rng.random(n))[:, None], rng.random(n)[:, None]
    w = np.concatenate([1 - r1, r1 * (1 - r2), r1 * r2], axis=1)
    pts = (w[:, :, None] * P[T[tri]]).sum(1)
    nrm = (w[:, :, None] * N[T[tri]]).sum(1)
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
    return pts - rest[Jv[T[tri, 0]]], nrm, Jv[T[tri, 0]]


class _Frames:
    """Per shown frame: points (P, 3), and colours (P, 3) uint8."""

    def __init__(self, result, clip: Clip, draw: str) -> None:
        self.result, self.clip = result, clip
        self.draw = draw
        if draw == "body":
            joints, ok = clip_joints(result, clip)
            present = clip_present(result, clip)
            offsets, _ = rest_offsets(np.asarray(joints)[ok] if ok.any() else joints)
            self.rig = fit_rig(joints, present, ok, offsets=offsets)
            self.pos = self.rig.positions()
            self.local, self.normal, self.joint = _body_samples(offsets, BODY_POINTS, np.random.default_rng(0))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        if self.draw == "body":
            lo, hi = self.pos.reshape(-1, 3).min(0) - 0.2, self.pos.reshape(-1, 3).max(0) + 0.2
            return lo, hi
        los, his = [], []
        step = max(1, len(self.clip) // 60)
        for r in range(0, len(self.clip), step):
            p, _ = frame_cloud(self.result, self.clip, r)
            if len(p):
                q = np.percentile(p, [1, 99], axis=0)
                los.append(q[0]), his.append(q[1])
        if not los:
            raise ValueError("the clouds of these frames are empty; draw the body instead (draw=body)")
        return np.min(los, 0) - 0.05, np.max(his, 0) + 0.05

    def get(self, r: int) -> tuple[np.ndarray, np.ndarray]:
        if self.draw == "body":
            G = self.rig.rotations[r][self.joint]  # (n, 3, 3)
            pts = self.pos[r][self.joint] + np.einsum("nij,nj->ni", G, self.local)
            nrm = np.einsum("nij,nj->ni", G, self.normal)
            light = np.array([0.3, 0.6, -0.75])  # from above, towards the viewer's side (-z)
            shade = 0.35 + 0.65 * np.clip(nrm @ (light / np.linalg.norm(light)), 0, 1)
            return pts, (BODY_RGB * shade[:, None]).astype(np.uint8)
        pts, col = frame_cloud(self.result, self.clip, r)
        pts = np.asarray(pts, np.float64)
        if col is None:
            z = pts[:, 2] if len(pts) else np.zeros(0)
            t = (z - z.min()) / max(float(np.ptp(z)), 1e-6) if len(z) else z
            col = np.stack([220 - 120 * t, 200 - 80 * t, 160 + 60 * t], 1).clip(0, 255).astype(np.uint8)
        return pts, col


def render(points: np.ndarray, colors: np.ndarray, size: tuple[int, int], lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """An (H, W, 3) uint8 image of points (orthographic from -z, x right, y up) with a z-buffer."""
    W, H = size
    img = np.empty((H, W, 3), np.uint8)
    img[:] = BACKGROUND
    if len(points) == 0:
        return img
    span = np.maximum(hi - lo, 1e-6)
    s = 0.94 * min(W / span[0], H / span[1])
    c = 0.5 * (lo + hi)
    u = np.floor((points[:, 0] - c[0]) * s + W / 2).astype(np.int64)
    v = np.floor(-(points[:, 1] - c[1]) * s + H / 2).astype(np.int64)
    z = points[:, 2]
    uu = np.concatenate([u, u + 1, u, u + 1])
    vv = np.concatenate([v, v, v + 1, v + 1])
    zz = np.tile(z, 4)
    cc = np.tile(np.asarray(colors), (4, 1))
    keep = (uu >= 0) & (uu < W) & (vv >= 0) & (vv < H)
    idx, zz, cc = vv[keep] * W + uu[keep], zz[keep], cc[keep]
    zbuf = np.full(W * H, np.inf)
    np.minimum.at(zbuf, idx, zz)  # the nearest depth per pixel (the camera looks along +z)
    near = zz <= zbuf[idx]
    img.reshape(-1, 3)[idx[near]] = cc[near]  # ties are points at one depth: either colour is right
    return img


def write_video(result, clip: Clip, out: Path, fmt: str, *, progress=None, size=None, fps: float | None = None,
                draw: str = "auto") -> dict:
    """Render the clip to ``out`` (.mp4 or .gif) and its poster ``<stem>.poster.png`` beside it."""
    from PIL import Image

    prog = progress or (lambda s, f: None)
    if fmt not in DEFAULT_SIZE:
        raise ValueError(f"video format must be one of {', '.join(DEFAULT_SIZE)}, got {fmt!r}")
    W, H = (int(v) for v in (size or DEFAULT_SIZE[fmt]))
    if not (64 <= W <= 1920 and 64 <= H <= 1080):
        raise ValueError(f"video size {W}x{H} is outside 64x64 .. 1920x1080")
    if fmt == "mp4" and (W % 2 or H % 2):
        raise ValueError(f"an H.264 video needs an even width and height, got {W}x{H}")
    src_fps = float(result.params.fps)
    out_fps = src_fps if fps is None else float(fps)
    if not 0 < out_fps <= 60:
        raise ValueError(f"video fps must be in (0, 60], got {out_fps}")
    if draw not in ("auto", "cloud", "body"):
        raise ValueError(f"draw must be auto, cloud or body, got {draw!r}")
    clouds = has_clouds(result, clip)
    if draw == "cloud" and not clouds:
        raise ValueError("these frames have no point clouds to draw; use draw=body")
    mode = ("cloud" if clouds else "body") if draw == "auto" else draw
    ffmpeg = _ffmpeg()
    frames = _Frames(result, clip, mode)
    lo, hi = frames.bounds()
    n_out = max(1, int(np.floor(len(clip) / src_fps * out_fps + 1e-9)))
    pick = np.minimum(np.round(np.arange(n_out) * src_fps / out_fps).astype(np.int64), len(clip) - 1)
    out = Path(out)
    poster = out.with_name(out.stem + ".poster.png")
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp{out.suffix}")
    ptmp = poster.with_name(f".{poster.name}.tmp")
    cmd = [ffmpeg, "-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
           "-s", f"{W}x{H}", "-r", f"{out_fps:g}", "-i", "-"]
    if fmt == "mp4":
        cmd += ["-c:v", "libx264", "-preset", "veryfast", "-crf", "23", "-pix_fmt", "yuv420p", "-movflags", "+faststart",
                "-r", f"{out_fps:g}", "-f", "mp4", str(tmp)]
    elif fmt == "webp":
        cmd += ["-c:v", "libwebp_anim", "-lossless", "0", "-q:v", "75", "-loop", "0", "-f", "webp", str(tmp)]
    else:
        cmd += ["-vf", "split[a][b];[a]palettegen=max_colors=128[p];[b][p]paletteuse=dither=bayer", "-loop", "0",
                "-f", "gif", str(tmp)]
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
    mid = n_out // 2
    try:
        for i, r in enumerate(pick):
            pts, col = frames.get(int(r))
            img = render(pts, col, (W, H), lo, hi)
            if i == mid:
                Image.fromarray(img).save(ptmp, format="PNG")
            proc.stdin.write(img.tobytes())
            if i % 8 == 0:
                prog("rendering", 0.05 + 0.9 * i / n_out)
        proc.stdin.close()
        err = proc.stderr.read().decode(errors="replace")
        if proc.wait() != 0:
            raise ValueError(f"ffmpeg could not encode the video: {err.strip()[-500:]}")
        os.replace(tmp, out)
        os.replace(ptmp, poster)
    except BaseException:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        raise
    finally:
        for p in (tmp, ptmp):
            p.unlink(missing_ok=True)
        if proc.stdin and not proc.stdin.closed:
            proc.stdin.close()
        if proc.stderr:
            proc.stderr.close()
    return {"format": fmt, "clip": clip.name, "frames": n_out, "fps": out_fps, "size": [W, H], "draw": mode,
            "duration_s": n_out / out_fps, "files": [str(out), str(poster)]}
