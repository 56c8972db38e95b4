"""The synthetic actor: clouds on the body, occlusion, sensor artefacts, corruption."""

from __future__ import annotations

import numpy as np
import pytest

from kinegraph.motion import Motion
from kinegraph.motion.synth.actor import RenderParams, render_depth, render_motion
from kinegraph.motion.synth.body import PART_COLORS, PART_NAMES, Body, pose_body, rechain
from kinegraph.motion.synth.corruption import corrupt_skeletons, true_joints_from_meta
from kinegraph.motion.camera import CLEAN, DepthCamera, KinectNoise

# Kinect v1 standing pose (HipCenter at the origin), metres; the sensor looks along +z.
STAND = np.array([
    (0, 0, 0), (0, 0.07, 0), (0, 0.42, 0), (0, 0.59, 0),            # hip c., spine, shoulder c., head
    (-0.17, 0.30, 0), (-0.20, 0.05, 0), (-0.22, -0.18, 0), (-0.23, -0.25, 0),   # left arm
    (0.17, 0.30, 0), (0.20, 0.05, 0), (0.22, -0.18, 0), (0.23, -0.25, 0),       # right arm
    (-0.08, -0.07, 0), (-0.09, -0.55, 0), (-0.09, -0.93, 0), (-0.09, -0.98, -0.08),  # left leg
    (0.08, -0.07, 0), (0.09, -0.55, 0), (0.09, -0.93, 0), (0.09, -0.98, -0.08),      # right leg
], dtype=np.float64)


def pose(z: float = 2.5, hand_in_front: bool = False) -> np.ndarray:
    j = STAND.copy()
    if hand_in_front:  # right forearm raised so that the hand is 35 cm in front of the chest
        j[9] = (0.19, 0.12, -0.15)
        j[10] = (0.05, 0.22, -0.33)
        j[11] = (0.0, 0.24, -0.37)
    return (j + [0, 0, z]).astype(np.float32)


def motion_of(frames: list[np.ndarray], name: str = "stand") -> Motion:
    return Motion.from_joints(np.stack(frames), 30.0, name=name)


def swaying(F: int = 12, z: float = 2.5) -> Motion:
    t = np.arange(F) / 30.0
    frames = [pose(z) + np.float32([0.05 * np.sin(2 * np.pi * ti), 0, 0]) for ti in t]
    return motion_of(frames)


CAM = DepthCamera.kinect_v1("320x240")


def distance_to_body(points: np.ndarray, body: Body, joints: np.ndarray) -> np.ndarray:
    """Distance from each point to the surface of the nearest primitive of the posed body."""
    pr = pose_body(body, rechain(body, joints))
    p = points.astype(np.float64)
    best = np.full(len(p), np.inf)
    for a, b, r in zip(pr.cap_a, pr.cap_b, pr.cap_r):
        ab = b - a
        s = np.clip(((p - a) @ ab) / (ab @ ab), 0, 1)
        d = np.abs(np.linalg.norm(p - (a + s[:, None] * ab), axis=1) - r)
        best = np.minimum(best, d)
    for c, R, s in zip(pr.ell_c, pr.ell_R, pr.ell_s):
        loc = (p - c) @ R.T
        q = np.linalg.norm(loc / s, axis=1)
        # radial distance to the surface: an upper bound of the true distance
        d = np.abs(q - 1) * np.linalg.norm(loc, axis=1) / np.maximum(q, 1e-9)
        best = np.minimum(best, d)
    return best


def test_clean_cloud_lies_exactly_on_the_body():
    m = motion_of([pose()])
    r = render_motion(m, camera=CAM, params=RenderParams(sensor=CLEAN))
    pts = r.cloud(0)
    assert len(pts) > 2000
    d = distance_to_body(pts, Body.from_motion(m), m.joints[0])
    assert d.max() < 2e-3


def test_noisy_cloud_stays_within_a_few_cm_of_the_body():
    m = motion_of([pose()])
    r = render_motion(m, seed=3)  # 640x480, full Kinect v1 artefacts
    pts = r.cloud(0)
    d = distance_to_body(pts, Body.from_motion(m), m.joints[0])
    # axial noise at 2.5 m is about 1 cm and the depth step 1.8 cm: every point within 5 cm
    assert np.median(d) < 0.01 and np.quantile(d, 0.99) < 0.03
    assert d.max() < 0.05
    # the cloud is in the skeleton's camera space: its centroid sits near the torso
    assert np.linalg.norm(pts.mean(axis=0)[:2] - m.joints[0, 1, :2]) < 0.2
    assert abs(np.median(pts[:, 2]) - 2.5) < 0.15


def test_hand_in_front_of_the_torso_hides_the_torso_behind_it():
    torso = PART_NAMES.index("torso")
    occluders = [PART_NAMES.index(n) for n in ("hand_right", "forearm_right")]
    hand = pose(hand_in_front=True)
    m_hand = motion_of([hand])
    body = Body.from_motion(m_hand)
    _, part, _ = render_depth(pose_body(body, rechain(body, hand)), CAM)
    shadow = np.isin(part, occluders)
    assert shadow.sum() > 50
    for m, expect_torso in ((m_hand, False), (motion_of([pose()]), True)):
        r = render_motion(m, camera=CAM, params=RenderParams(sensor=CLEAN))
        uvz = CAM.project(r.cloud(0))
        u, v = np.round(uvz[:, 0]).astype(int), np.round(uvz[:, 1]).astype(int)
        inside = shadow[v, u]
        is_torso = (r.cloud_colors(0) == PART_COLORS[torso]).all(axis=1)
        if expect_torso:   # arms down: the chest is seen where the hand would be
            assert (inside & is_torso).sum() > 0.5 * shadow.sum()
        else:              # hand raised: nothing of the torso is seen behind it
            assert (inside & is_torso).sum() == 0
            assert uvz[inside, 2].max() < 2.5 - 0.15


def test_noise_and_quantisation_grow_with_distance():
    body = Body.from_motion(motion_of([pose()]))
    only_noise = KinectNoise(shadow=False, max_incidence_deg=90.0, edge_dropout=0, random_dropout=0, blob_holes=0)
    from kinegraph.motion.camera import apply_kinect_depth

    spread, steps = {}, {}
    for z in (1.5, 3.5):
        clean, _, cos = render_depth(pose_body(body, rechain(body, pose(z))), CAM)
        noisy = apply_kinect_depth(clean, CAM, only_noise, np.random.default_rng(0), cos_incidence=cos)
        both = (clean > 0) & (noisy > 0)
        err = noisy[both] - clean[both]
        spread[z] = err.std()
        levels = np.unique(noisy[both])
        steps[z] = np.median(np.diff(levels))
    assert spread[3.5] > 3 * spread[1.5]
    assert steps[3.5] > 3 * steps[1.5]
    assert 0.003 < spread[1.5] < 0.012 and 0.012 < spread[3.5] < 0.05


def test_holes_are_present_and_concentrate_on_edges():
    m = motion_of([pose()])
    body = Body.from_motion(m)
    clean, _, _ = render_depth(pose_body(body, rechain(body, m.joints[0])), CAM)
    r = render_motion(m, camera=CAM, seed=1)
    n_clean = int((clean > 0).sum())
    lost = 1 - len(r.cloud(0)) / n_clean
    assert 0.02 < lost < 0.4
    # holes show in the image as pixels the clean body covers but the sensor left empty
    uvz = CAM.project(r.cloud(0))
    seen = np.zeros_like(clean, dtype=bool)
    seen[np.round(uvz[:, 1]).astype(int), np.round(uvz[:, 0]).astype(int)] = True
    missing = (clean > 0) & ~seen
    from scipy.ndimage import binary_erosion
    interior = binary_erosion(clean > 0, iterations=3)
    edge = (clean > 0) & ~interior
    assert missing[edge].mean() > 2 * missing[interior].mean()
    assert missing[interior].mean() > 0.002   # random and clustered holes inside too


def test_out_of_range_person_has_no_points():
    near = render_motion(motion_of([pose(z=0.5)]), camera=CAM)
    assert len(near.cloud(0)) == 0


def test_render_is_deterministic_by_seed_and_keeps_the_skeleton():
    m = swaying(6)
    a = render_motion(m, camera=CAM, seed=7, points_per_frame=800)
    b = render_motion(m, camera=CAM, seed=7, points_per_frame=800)
    c = render_motion(m, camera=CAM, seed=8, points_per_frame=800)
    assert np.array_equal(a.points, b.points) and np.array_equal(a.point_offsets, b.point_offsets)
    assert not np.array_equal(a.points, c.points)
    assert np.array_equal(a.joints, m.joints) and a.intrinsics["width"] == 320
    assert (np.diff(a.point_offsets) == 800).all()
    assert a.colors is not None and a.colors.shape == a.points.shape


def test_voxel_downsampling_spreads_points_evenly():
    m = motion_of([pose()])
    full = render_motion(m, camera=CAM, seed=0)
    vox = render_motion(m, camera=CAM, seed=0, points_per_frame=600, params=RenderParams(downsample="voxel"))
    q = vox.cloud(0)
    assert 300 <= len(q) <= 600
    # every full-cloud point has a voxel sample near it (no region left empty)
    from scipy.spatial import cKDTree
    d, _ = cKDTree(q).query(full.cloud(0))
    assert np.quantile(d, 0.99) < 0.06


def test_render_does_not_mutate_the_input():
    m = swaying(4)
    before = {k: getattr(m, k).copy() for k in ("joints", "joint_conf", "valid", "timestamps_us")}
    meta = dict(m.meta)
    r = render_motion(m, camera=CAM, points_per_frame=300)
    corrupt_skeletons(r, 0.5, seed=1)
    for k, v in before.items():
        assert np.array_equal(getattr(m, k), v)
    assert m.points is None and m.meta == meta


def test_invalid_frames_get_no_points():
    j = np.stack([pose(), np.zeros((20, 3), np.float32), pose()])
    r = render_motion(Motion.from_joints(j, 30.0), camera=CAM, points_per_frame=200)
    assert list(np.diff(r.point_offsets)) == [200, 0, 200]


def test_corrupt_skeletons_share_kinds_and_truth():
    m = render_motion(swaying(40), camera=CAM, points_per_frame=200, seed=2)
    out, corrupted, truth = corrupt_skeletons(m, 0.25, seed=4)
    assert corrupted.sum() == 10
    assert np.array_equal(truth, m.joints)
    diff = np.abs(out.joints - m.joints).max(axis=(1, 2))
    assert (diff[corrupted] > 0.05).all() and (diff[~corrupted] == 0).all()
    # the cloud is the true body's, untouched
    assert np.array_equal(out.points, m.points)
    assert np.array_equal(true_joints_from_meta(out), m.joints)
    kinds = {r["kind"] for r in out.meta["corruption"]["frames"]}
    assert kinds <= {"jitter", "swap", "collapse"} and len(kinds) >= 2


def test_each_corruption_kind_does_what_it_says():
    m = render_motion(swaying(30), camera=CAM, points_per_frame=100)
    sw, c_sw, t = corrupt_skeletons(m, 0.2, seed=0, kinds=("swap",))
    for f in np.flatnonzero(c_sw):
        arms = np.allclose(sw.joints[f, [4, 5, 6, 7]], t[f, [8, 9, 10, 11]])
        legs = np.allclose(sw.joints[f, [12, 13, 14, 15]], t[f, [16, 17, 18, 19]])
        assert arms or legs
    co, c_co, t = corrupt_skeletons(m, 0.2, seed=0, kinds=("collapse",))
    for f in np.flatnonzero(c_co):
        moved = np.flatnonzero(np.abs(co.joints[f] - t[f]).max(axis=1) > 0.02)
        assert len(moved) == 3 and (co.joint_conf[f, moved] == 1).all()
        # the collapsed limb lies close to the torso axis
        assert np.abs(co.joints[f, moved, 0] - t[f, 1, 0]).max() < 0.2
    ji, c_ji, t = corrupt_skeletons(m, 0.2, seed=0, kinds=("jitter",))
    for f in np.flatnonzero(c_ji):
        off = np.linalg.norm(ji.joints[f] - t[f], axis=1)
        assert 0.1 < off.max() < 0.5 and (off > 0.01).sum() == 3


def test_corrupt_renders_the_true_body_when_there_is_no_cloud():
    m = swaying(10)
    out, corrupted, truth = corrupt_skeletons(m, 0.3, seed=5, camera=CAM, points_per_frame=150)
    ref = render_motion(m, camera=CAM, points_per_frame=150, seed=5)
    assert np.array_equal(out.points, ref.points)
    assert corrupted.sum() == 3


def test_corruption_in_runs_of_consecutive_frames():
    m = render_motion(swaying(60), camera=CAM, points_per_frame=50)
    out, corrupted, truth = corrupt_skeletons(m, 0.3, seed=3, run_frames=(3, 6))
    assert corrupted.sum() == 18
    recs = out.meta["corruption"]["frames"]
    runs: dict[int, list[dict]] = {}
    for r in recs:
        runs.setdefault(r["run"], []).append(r)
    lengths = []
    for run in runs.values():
        frames = [r["frame"] for r in run]
        assert frames == list(range(frames[0], frames[0] + len(frames)))   # consecutive
        assert len({(r["kind"], r["detail"]) for r in run}) == 1             # one error held over the run
        lengths.append(len(frames))
    assert max(lengths) <= 6 and sorted(lengths)[1] >= 3   # only the last drawn run may be shorter
    isolated, c1, _ = corrupt_skeletons(m, 0.3, seed=3)
    assert c1.sum() == 18 and len({r["run"] for r in isolated.meta["corruption"]["frames"]}) == 18


@pytest.mark.parametrize("kwargs, match", [
    ({"run_frames": (0, 2)}, "run_frames"),
    ({"run_frames": (4, 2)}, "run_frames"),
    ({"share": 1.5}, "share"),
    ({"kinds": ("explode",)}, "unknown corruption"),
    ({"kinds": ()}, "empty"),
])
def test_corrupt_rejects_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        corrupt_skeletons(swaying(3), **kwargs)


def test_render_rejects_bad_input():
    with pytest.raises(ValueError, match="points_per_frame"):
        render_motion(swaying(2), points_per_frame=0)
    with pytest.raises(ValueError, match="no valid frame"):
        render_motion(Motion.from_joints(np.zeros((2, 20, 3), np.float32), 30.0))
    with pytest.raises(TypeError, match="Motion"):
        render_motion(np.zeros((2, 20, 3)))
    with pytest.raises(ValueError, match="downsample"):
        render_motion(swaying(2), params=RenderParams(downsample="octree"))


def test_ray_casting_agrees_with_open3d_on_the_meshed_body():
    """An independent renderer (Open3D's RaycastingScene on a tessellated body) sees the same."""
    import open3d as o3d

    from kinegraph.bench.actor import _open3d_depth

    m = motion_of([pose(hand_in_front=True)])
    body = Body.from_motion(m)
    prims = pose_body(body, rechain(body, m.joints[0]))
    ours, _, _ = render_depth(prims, CAM)
    rx, ry = CAM.ray_directions()
    dirs = np.stack(np.broadcast_arrays(rx[None, :], ry[:, None], np.ones((CAM.height, 1))), -1).reshape(-1, 3)
    rays = o3d.core.Tensor(np.concatenate([np.zeros_like(dirs), dirs], 1).astype(np.float32))
    ref = _open3d_depth(prims, rays, CAM.height, CAM.width)
    both, either = (ours > 0) & (ref > 0), (ours > 0) | (ref > 0)
    assert both.sum() / either.sum() > 0.98
    # meshes are inscribed polygons: they lie at most a few mm behind the exact surface
    assert np.median(np.abs(ours - ref)[both]) < 0.002
