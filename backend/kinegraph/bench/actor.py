"""Synthetic actor speed: ms per 640x480 frame, numba ray casting against Open3D's RaycastingScene.

Both render the same posed bodies of a synthetic exercise.  The reference builds the body as
triangle meshes (capsules as a cylinder and two spheres, ellipsoids as scaled spheres) and
casts every pixel's ray with ``open3d.t.geometry.RaycastingScene`` (the scene is rebuilt per
frame, since the body moves).  Figures: ms per frame of each, the speed-up, how closely the two
depth images agree, and the full ``render_frame`` cost (sensor model, cloud, 20,000-point
downsampling) that generating paper-4's 3,600 frames pays.
"""

from __future__ import annotations

import time

import numpy as np

DESCRIPTION = "actor: ms per 640x480 frame, numba ray casting vs Open3D RaycastingScene"


def _meshes(prims):
    import open3d as o3d

    meshes = []
    for a, b, r in zip(prims.cap_a, prims.cap_b, prims.cap_r):
        axis = b - a
        length = float(np.linalg.norm(axis))
        cyl = o3d.geometry.TriangleMesh.create_cylinder(radius=float(r), height=max(length, 1e-4), resolution=24, split=1)
        z = np.array([0.0, 0.0, 1.0])
        d = axis / length if length > 1e-9 else z
        v = np.cross(z, d)
        s, c = np.linalg.norm(v), float(np.dot(z, d))
        if s < 1e-9:
            R = np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
        else:
            k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
            R = np.eye(3) + k + k @ k * ((1 - c) / s**2)
        cyl.rotate(R, center=(0, 0, 0))
        cyl.translate((a + b) / 2)
        meshes.append(cyl)
        for end in (a, b):
            sph = o3d.geometry.TriangleMesh.create_sphere(radius=float(r), resolution=12)
            sph.translate(end)
            meshes.append(sph)
    for cen, R, sa in zip(prims.ell_c, prims.ell_R, prims.ell_s):
        sph = o3d.geometry.TriangleMesh.create_sphere(radius=1.0, resolution=20)
        verts = np.asarray(sph.vertices) * sa @ R + cen
        sph.vertices = o3d.utility.Vector3dVector(verts)
        meshes.append(sph)
    return meshes


def _open3d_depth(prims, rays, H, W):
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    for m in _meshes(prims):
        scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(m))
    ans = scene.cast_rays(rays)
    t = ans["t_hit"].numpy().reshape(H, W)
    return np.where(np.isfinite(t), t, 0.0)  # rays have unit z: t is the depth


def run(quick: bool) -> dict:
    try:
        import open3d as o3d
    except ImportError as exc:  # the reference is a development tool, not in the server image
        raise SystemExit("the actor benchmark measures against Open3D's ray caster: pip install -r backend/requirements-dev.txt "
                         f"(open3d-cpu; on Debian also apt-get install libusb-1.0-0) ({exc})") from None

    from kinegraph.motion.synth.actor import RenderParams, render_depth, render_frame
    from kinegraph.motion.synth.body import Body, pose_body, rechain
    from kinegraph.motion.camera import DepthCamera
    from kinegraph.motion.synth.synthetic import synthetic_motion

    cam = DepthCamera.kinect_v1("640x480")
    n = 10 if quick else 60
    m = synthetic_motion("arm raise", frames=n + 90, reps=1, period_s=max(n / 30, 0.5), seed=0)
    body = Body.from_motion(m)
    frames = [f for f in range(m.n_frames) if m.valid[f]][45 : 45 + n]
    prims = [pose_body(body, rechain(body, m.joints[f])) for f in frames]
    rx, ry = cam.ray_directions()
    dirs = np.stack(np.broadcast_arrays(rx[None, :], ry[:, None], np.ones((cam.height, 1))), -1).reshape(-1, 3)
    rays = o3d.core.Tensor(np.concatenate([np.zeros_like(dirs), dirs], 1).astype(np.float32))

    render_depth(prims[0], cam)  # compile
    t0 = time.perf_counter()
    ours = [render_depth(p, cam)[0] for p in prims]
    t_numba = (time.perf_counter() - t0) / n

    t0 = time.perf_counter()
    ref = [_open3d_depth(p, rays, cam.height, cam.width) for p in prims]
    t_o3d = (time.perf_counter() - t0) / n

    both = np.concatenate([((a > 0) & (b > 0)).ravel() for a, b in zip(ours, ref)])
    either = np.concatenate([((a > 0) | (b > 0)).ravel() for a, b in zip(ours, ref)])
    diff = np.concatenate([np.abs(a - b)[(a > 0) & (b > 0)] for a, b in zip(ours, ref)])

    params = RenderParams()
    render_frame(body, m.joints[frames[0]], cam, np.random.default_rng(0), params=params, points_per_frame=20_000)
    t0 = time.perf_counter()
    counts = []
    for i, f in enumerate(frames):
        pts, _ = render_frame(body, m.joints[f], cam, np.random.default_rng(i), params=params, points_per_frame=20_000)
        counts.append(len(pts))
    t_full = (time.perf_counter() - t0) / n
    return {
        "frames": n,
        "numba_raycast_ms": t_numba * 1e3,
        "open3d_raycast_ms": t_o3d * 1e3,
        "speedup": t_o3d / t_numba,
        "silhouette_iou": float(both.sum() / max(either.sum(), 1)),
        "depth_diff_median_mm": float(np.median(diff) * 1e3),
        "render_frame_ms": t_full * 1e3,
        "points_per_frame": int(np.median(counts)),
        "paper4_render_s": t_full * 3600,
    }
