"""The clouds of spliced frames, deformed to follow their spliced skeletons (Embedded Deformation).

For every frame a splice replaces, the captured cloud goes from its own skeleton to the spliced
one (``deform_frame_cloud``: the skeleton's joints and points along its bones are the handles of
``deform.embedded_deform``); ``deform_splices`` does it for every splice of a graph, two captured
frames at a time, each captured frame's deformation graph set up once for all the splices that
replace it (``deform_frame_cloud_to``), and returns one ``SplicedClouds`` per splice.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from kinegraph.motion.cancel import check
from kinegraph.motion.clouds.deform import DeformFrame, DeformReport, skeleton_handles
from kinegraph.motion.clouds.streamed import release
from kinegraph.motion.joints import KINECT_V1_BONES
from kinegraph.motion.params import DeformParams

#: captured frames deformed between two releases of the mapped clouds' pages (about 300 kB a
#: 20,000-point frame with colours: 64 frames hold about 20 MB)
RELEASE_EVERY = 64

__all__ = ["SplicedClouds", "deform_frame_cloud", "deform_frame_cloud_to", "deform_splices"]


@dataclass(frozen=True, eq=False)
class SplicedClouds:
    """The deformed clouds of one splice's 2n frames, in shown order.

    Attributes
    ----------
    points : ndarray of shape (P, 3), float32
        Clouds of the 2n spliced frames concatenated, in the coordinates of the motion whose
        frame each replaces (like ``Splice.joints``).
    offsets : ndarray of shape (2n + 1,), int64
        Spliced frame k's points are ``points[offsets[k]:offsets[k + 1]]``.
    colors : ndarray of shape (P, 3), uint8, or None
        The captured colours, carried along point for point.
    reports : tuple of DeformReport or None, length 2n
        One per frame; None where the frame's cloud was too small to deform (copied as is).
    """

    points: np.ndarray
    offsets: np.ndarray
    colors: np.ndarray | None
    reports: tuple

    def cloud(self, k: int) -> np.ndarray:
        """Points of spliced frame ``k`` (a view: do not write to it)."""
        return self.points[self.offsets[k] : self.offsets[k + 1]]

    @property
    def clouds(self) -> list[np.ndarray]:
        return [self.cloud(k) for k in range(len(self.offsets) - 1)]


def deform_frame_cloud(cloud: np.ndarray, joints_src: np.ndarray, joints_dst: np.ndarray, params: DeformParams = DeformParams(),
                       *, mask: np.ndarray | None = None, bones: np.ndarray | None = None) -> tuple[np.ndarray, DeformReport | None]:
    """Deform one frame's cloud from its skeleton ``joints_src`` (J, 3) to ``joints_dst`` (J, 3).

    Handles are the joints (where ``mask``) and ``params.bone_samples`` points along each bone.
    A cloud of fewer than 3 points, or a skeleton without usable joints, is returned as a copy
    with report None.
    """
    return deform_frame_cloud_to(cloud, joints_src, [joints_dst], params, mask=mask, bones=bones)[0]


def deform_frame_cloud_to(cloud: np.ndarray, joints_src: np.ndarray, targets, params: DeformParams = DeformParams(),
                          *, mask: np.ndarray | None = None, bones: np.ndarray | None = None) -> list[tuple[np.ndarray, DeformReport | None]]:
    """``deform_frame_cloud`` of one cloud towards each skeleton of ``targets`` (each (J, 3)), its
    deformation graph set up once (``deform.DeformFrame``); one (cloud, report) per target."""
    cloud = np.asarray(cloud)
    mask = np.ones(len(joints_src), dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    if len(cloud) < 3 or not mask.any():
        return [(np.array(cloud, dtype=np.float32, copy=True), None) for _ in targets]
    handles = [skeleton_handles(joints_src, t, bones=bones, per_bone=params.bone_samples, mask=mask) for t in targets]
    bo = np.asarray(KINECT_V1_BONES if bones is None else bones, dtype=np.int64).reshape(-1, 2)
    bo = bo[mask[bo[:, 0]] & mask[bo[:, 1]]] if len(bo) else bo
    frame = DeformFrame(cloud, handles[0][0], params, skeleton=(np.asarray(joints_src), bo))
    return [frame.deform(hd) for _, hd in handles]


def deform_splices(motions, splices, params: DeformParams = DeformParams(), *, progress=None, cancel=None) -> list[SplicedClouds | None]:
    """Deform, for every spliced frame, the cloud of the captured frame it replaces.

    Each cloud goes from that captured frame's skeleton (pass repaired motions) to the spliced
    skeleton (``Splice.joints``), so the shown body follows the smoothed skeleton.

    Parameters
    ----------
    motions : sequence of Motion
        Indexed by the splices' ``replaced[:, 0]``.
    splices : sequence of Splice
        Their ``replaced`` (2n, 2) and ``joints`` (2n, J, 3) are read.
    params : DeformParams
    progress : callable(done, total), optional
    cancel : callable() -> bool, optional
        Checked between frames; when it returns True, ``Cancelled`` is raised.

    Returns
    -------
    list of SplicedClouds or None
        Aligned with ``splices``; None for a splice any of whose frames belongs to a motion
        without a cloud, or with n = 0, and for every splice when ``params.enabled`` is False.
    """
    if not params.enabled:
        return [None for _ in splices]
    total = sum(len(s.replaced) for s in splices)
    # jobs are captured frames, in order of first use: one that several splices replace is set up
    # once (``DeformFrame``) and deformed towards each of its targets; two jobs at a time on two
    # cores (the numba kernels, the k-d trees and the solves run without the GIL for the most part)
    groups: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for si, s in enumerate(splices):
        rep = np.asarray(s.replaced)
        if len(rep) == 0 or not all(motions[int(mi)].has_cloud for mi, _ in rep):
            continue
        for k, (mi, f) in enumerate(rep):
            groups.setdefault((int(mi), int(f)), []).append((si, k))
    jobs = list(groups.items())

    def one(job):
        (mi, f), members = job
        check(cancel, "deformation")
        m = motions[mi]
        bones = np.asarray(KINECT_V1_BONES, np.int64) if m.joint_set == "kinect_v1" else np.zeros((0, 2), np.int64)
        mask = (m.joint_conf[f] > 0) & bool(m.valid[f])
        targets = [np.asarray(splices[si].joints[k]) for si, k in members]
        return deform_frame_cloud_to(m.cloud(f), m.joints[f], targets, params, mask=mask, bones=bones)

    results: dict[tuple[int, int], tuple] = {}
    done = total - sum(len(members) for _, members in jobs)
    workers = max(1, min(2, os.cpu_count() or 1, len(jobs)))
    touched: set[int] = set()
    with ThreadPoolExecutor(max_workers=workers) as pool:
        for n_done, ((mf, members), res) in enumerate(zip(jobs, pool.map(one, jobs)), 1):  # in order: deterministic
            for key, r in zip(members, res):
                results[key] = r
            done += len(members)
            if progress is not None:
                progress(done, total)
            # mapped clouds (streamed.py): the pages of the frames read so far go back every
            # RELEASE_EVERY frames, not at the end of the stage (a frame the other thread is
            # reading is paged in again from the page cache)
            touched.add(mf[0])
            if n_done % RELEASE_EVERY == 0:
                for mi in touched:
                    release(motions[mi])
                touched.clear()
    out: list[SplicedClouds | None] = []
    for si, s in enumerate(splices):
        rep = np.asarray(s.replaced)
        if (si, 0) not in results:
            out.append(None)
            continue
        clouds, colors, reports = [], [], []
        for k, (mi, f) in enumerate(rep):
            pts, r = results[(si, k)]
            clouds.append(pts)
            c = motions[int(mi)].cloud_colors(int(f))
            colors.append(None if c is None else np.array(c, copy=True))
            reports.append(r)
        offsets = np.concatenate([[0], np.cumsum([len(c) for c in clouds])]).astype(np.int64)
        pts = np.concatenate(clouds).astype(np.float32) if clouds else np.zeros((0, 3), np.float32)
        col = np.concatenate(colors) if colors and all(c is not None for c in colors) else None
        out.append(SplicedClouds(pts, offsets, col, tuple(reports)))
    return out
