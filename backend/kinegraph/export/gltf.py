"""glTF 2.0 binary (GLB) of a graph: a skinned Kinect v1 skeleton, a body mesh skinned to it, one
animation clip per motion, loop and transition, and a state-machine sidecar JSON.

Written with pygltflib (the glTF data model, serialised by the library). Coordinates: metres,
+y up, right-handed, the figure facing +z (glTF's front): the capture's camera space turned half a
turn about the vertical (x -> -x, z -> -z), so a figure that faced the camera faces a viewer's
default camera. One skeleton serves every clip: its bone lengths are the medians over all the
graph's motions (``rig.rest_offsets``), its rest pose a T-pose.

Clips (animation names; each animates every joint's rotation and the root's translation):

- ``motion_<id>``: the motion as stored;
- ``loop_<id>``: one pass of its loop as the player shows it, seamless when repeated;
- ``transition_<k>_<from>_to_<to>``: transition k's spliced frames in the source's coordinates;
- ``route_<ids>``: with a route, the tour as the player plays it.

The sidecar (``<name>.statemachine.json``, also in the GLB's ``asset.extras``) describes the
graph as a state machine (backend/docs/exports.md).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Sequence

import numpy as np

from kinegraph.export.clip import Clip, clip_joints, loop_clip, motion_clip, route_clip, transition_clip
from kinegraph.export.rig import (CHILDREN, PARENT, Rig, error_summary, fill_joints, fit_rig, position_distances,
                                  quaternions, rest_offsets)
from kinegraph.motion.joints import KINECT_V1_NAMES

STATE_MACHINE_FORMAT = "kinegraph.statemachine/1"
#: camera space -> glTF space: half a turn about y
TURN = np.diag([-1.0, 1.0, -1.0])
#: body radius (metres) of the bone into each joint, Kinect v1 order (index = child joint)
BONE_RADIUS = np.array([0, 0.13, 0.14, 0.05, 0.06, 0.05, 0.04, 0.035, 0.06, 0.05, 0.04, 0.035,
                        0.08, 0.075, 0.055, 0.04, 0.08, 0.075, 0.055, 0.04])
HEAD_RADIUS = 0.1


# ---------------------------------------------------------------------------- the body mesh
def _ellipsoid(a: np.ndarray, b: np.ndarray, r: float, rings: int = 8, seg: int = 12) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices, normals and triangles of an ellipsoid from a to b (its long axis) of radius r."""
    c = 0.5 * (a + b)
    axis = b - a
    L = float(np.linalg.norm(axis))
    u = axis / L if L > 1e-9 else np.array([0.0, 1.0, 0.0])
    ref = np.array([1.0, 0, 0]) if abs(u[0]) < 0.9 else np.array([0, 1.0, 0])
    v = np.cross(u, ref)
    v /= np.linalg.norm(v)
    w = np.cross(u, v)
    half = max(0.5 * L + 0.5 * r, r)
    th = np.linspace(0, np.pi, rings + 1)
    ph = np.linspace(0, 2 * np.pi, seg, endpoint=False)
    T, P = np.meshgrid(th, ph, indexing="ij")
    unit = np.stack([np.cos(T), np.sin(T) * np.cos(P), np.sin(T) * np.sin(P)], -1).reshape(-1, 3)
    basis = np.stack([u, v, w])  # rows
    pos = c + (unit * [half, r, r]) @ basis
    nrm = (unit / [half, r, r]) @ basis
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
    tris = []
    for i in range(rings):
        for j in range(seg):
            p0, p1 = i * seg + j, i * seg + (j + 1) % seg
            q0, q1 = p0 + seg, p1 + seg
            tris += [(p0, q0, p1), (p1, q0, q1)]
    tris = np.asarray(tris, np.int64)
    # degenerate triangles at the poles are harmless but useless: drop them
    area = np.linalg.norm(np.cross(pos[tris[:, 1]] - pos[tris[:, 0]], pos[tris[:, 2]] - pos[tris[:, 0]]), axis=1)
    return pos, nrm, tris[area > 1e-12]


def body_mesh(rest: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A simple body around the rest skeleton: an ellipsoid per bone (bound to the bone's parent
    joint) and a head. Returns positions (V, 3), normals (V, 3), triangles (T, 3), joint (V,)."""
    parts = []
    for c in range(1, len(rest)):
        if np.linalg.norm(offsets[c]) < 1e-6 or BONE_RADIUS[c] <= 0:
            continue
        parts.append((_ellipsoid(rest[PARENT[c]], rest[c], float(BONE_RADIUS[c])), int(PARENT[c])))
    head = rest[3]
    parts.append((_ellipsoid(head + [0, -0.02, 0], head + [0, 0.16, 0], HEAD_RADIUS), 3))
    P, N, T, Jv = [], [], [], []
    base = 0
    for (p, n, t), j in parts:
        P.append(p), N.append(n), T.append(t + base), Jv.append(np.full(len(p), j))
        base += len(p)
    return np.concatenate(P), np.concatenate(N), np.concatenate(T), np.concatenate(Jv)


# ---------------------------------------------------------------------------- buffers
class _Bin:
    """The GLB's binary chunk: buffer views and accessors appended as arrays are added."""

    def __init__(self, gltf) -> None:
        self.g = gltf
        self.parts: list[bytes] = []
        self.size = 0

    def add(self, arr: np.ndarray, ctype: int, atype: str, target: int | None = None, minmax: bool = False) -> int:
        import pygltflib as gl

        data = np.ascontiguousarray(arr).tobytes()
        pad = (-self.size) % 4
        if pad:
            self.parts.append(b"\0" * pad)
            self.size += pad
        self.g.bufferViews.append(gl.BufferView(buffer=0, byteOffset=self.size, byteLength=len(data), target=target))
        self.parts.append(data)
        self.size += len(data)
        width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}[atype]
        count = arr.size // width
        acc = gl.Accessor(bufferView=len(self.g.bufferViews) - 1, componentType=ctype, count=int(count), type=atype)
        if minmax:
            flat = np.asarray(arr, np.float64).reshape(count, width)
            acc.min = [float(v) for v in flat.min(axis=0)]
            acc.max = [float(v) for v in flat.max(axis=0)]
        self.g.accessors.append(acc)
        return len(self.g.accessors) - 1

    def blob(self) -> bytes:
        pad = (-self.size) % 4
        return b"".join(self.parts) + b"\0" * pad


def _mat4_colmajor(M: np.ndarray) -> np.ndarray:
    return np.asarray(M, np.float32).transpose(0, 2, 1).reshape(-1, 16) if M.ndim == 3 else np.asarray(M, np.float32).T.reshape(16)


# ---------------------------------------------------------------------------- clips
def graph_clips(result, motion: str | None = None, route: Sequence[str] | None = None) -> list[Clip]:
    """The clips a GLB holds: every motion, loop and transition; a motion's own two; or a route."""
    if route is not None:
        return [route_clip(result, list(route))]
    ids = [motion] if motion is not None else list(result.ids)
    clips: list[Clip] = []
    for mid in ids:
        clips.append(motion_clip(result, mid))
        lc = loop_clip(result, mid)
        if lc is not None:
            clips.append(lc)
    if motion is None:
        for k, sp in enumerate(result.transition_splices):
            if int(sp.n) > 0:
                clips.append(transition_clip(result, k))
    return clips


def state_machine(result, clips: list[Clip], glb_name: str) -> dict:
    """The graph as a state machine over the clips present (docs/exports.md "State machine")."""
    fps = float(result.params.fps)
    names = {c.name for c in clips}
    states, transitions = [], []
    loop_first: dict[int, int] = {}
    for i, mid in enumerate(result.ids):
        lp = result.loops[i]
        sp = result.loop_splices[i]
        n = int(sp.n) if sp is not None else 0
        if f"motion_{mid}" in names:
            states.append({"name": f"motion_{mid}", "motion": mid, "clip": f"motion_{mid}", "loop": False,
                           "duration_s": result.motions[i].n_frames / fps, "first_frame": 0})
        if lp is not None and f"loop_{mid}" in names:
            loop_first[i] = lp.start + n
            states.append({"name": f"loop_{mid}", "motion": mid, "clip": f"loop_{mid}", "loop": True,
                           "duration_s": lp.length / fps, "first_frame": lp.start + n,
                           "alignment_matrix": _align_json(getattr(lp, "alignment", None))})
            if f"motion_{mid}" in names:
                transitions.append({"kind": "enter-loop", "from": f"motion_{mid}", "to": f"loop_{mid}", "clip": None,
                                    "exit_time_s": (lp.start + n) / fps, "entry_offset_s": 0.0, "duration_s": 0.0,
                                    "alignment_matrix": None})
    state_names = {s["name"] for s in states}
    for k, t in enumerate(result.transitions):
        sp = result.transition_splices[k]
        n = int(sp.n)
        a, b = t.source, t.target
        entry, land_next = t.from_frame - n + 1, t.to_frame + n
        la, lb = result.loops[a], result.loops[b]
        if a in loop_first and loop_first[a] <= entry - 1 <= la.end - n:
            src, exit_s = f"loop_{result.ids[a]}", (entry - loop_first[a]) / fps
        else:
            src, exit_s = f"motion_{result.ids[a]}", entry / fps
        if b in loop_first and loop_first[b] <= land_next <= lb.end - n:
            dst, off = f"loop_{result.ids[b]}", (land_next - loop_first[b]) / fps
        else:
            dst, off = f"motion_{result.ids[b]}", land_next / fps
        if src not in state_names or dst not in state_names:
            continue
        clip = transition_clip(result, k).name if n > 0 else None
        transitions.append({"kind": "transition", "index": k, "from": src, "to": dst,
                            "clip": clip if clip in names else None, "exit_time_s": exit_s, "entry_offset_s": off,
                            "duration_s": 2 * n / fps, "cost": float(t.cost), "synthesized": bool(t.synthesized),
                            "alignment_matrix": _align_json(t.alignment)})
    start_m, start_f = result.playback_model().start
    initial = f"loop_{result.ids[start_m]}" if f"loop_{result.ids[start_m]}" in state_names else \
        (f"motion_{result.ids[start_m]}" if f"motion_{result.ids[start_m]}" in state_names else None)
    return {"format": STATE_MACHINE_FORMAT, "glb": glb_name, "fps": fps,
            "coordinates": {"unit": "m", "up": "+y", "front": "+z", "handedness": "right",
                            "from_capture": "x -> -x, z -> -z (half a turn about y)"},
            "initial": initial, "states": states, "transitions": transitions,
            "clips": [{"name": c.name, "frames": len(c), "duration_s": len(c) / fps} for c in clips]}


def _align_json(al) -> list[float] | None:
    """A floor alignment (target -> source, capture coordinates) as a row-major 4x4 in glTF space."""
    if al is None:
        return None
    M = np.asarray(al.matrix, np.float64)
    T4 = np.eye(4)
    T4[:3, :3] = TURN
    return [round(float(v), 9) for v in (T4 @ M @ T4).ravel()]


# ---------------------------------------------------------------------------- writing
def write_glb(result, out: Path, *, motion: str | None = None, route: Sequence[str] | None = None,
              progress=None) -> dict:
    """Write the GLB and its sidecar; returns the export report."""
    import pygltflib as gl

    prog = progress or (lambda s, f: None)
    out = Path(out)
    fps = float(result.params.fps)
    clips = graph_clips(result, motion, route)
    present = np.logical_and.reduce(result.joint_masks) if len(result.joint_masks) else np.ones(20, bool)
    used = sorted({m for c in clips for m, _, _, _ in c.frames})
    present = np.logical_and.reduce([result.joint_masks[m] for m in used]) if used else present
    # one skeleton for every clip: rest offsets from all frames of the motions shown
    allj = np.concatenate([fill_joints(result.motions[m].joints, present, result.motions[m].valid) for m in used])
    offsets, _ = rest_offsets(allj)
    root_rest = TURN @ np.median(allj[:, 0], axis=0)

    g = gl.GLTF2(asset=gl.Asset(generator="kinegraph export", version="2.0"), scene=0)
    g.buffers, g.bufferViews, g.accessors, g.nodes, g.meshes, g.skins, g.animations = [], [], [], [], [], [], []
    g.materials = [gl.Material(name="body", doubleSided=False, pbrMetallicRoughness=gl.PbrMetallicRoughness(
        baseColorFactor=[0.55, 0.7, 0.9, 1.0], metallicFactor=0.0, roughnessFactor=0.8))]
    b = _Bin(g)
    # joint nodes 0..19 (node index = Kinect v1 index); the root carries the rest position
    for j in range(20):
        t = root_rest if j == 0 else offsets[j]
        g.nodes.append(gl.Node(name=KINECT_V1_NAMES[j], translation=[float(v) for v in t],
                               children=list(CHILDREN[j]) or None))
    rest = offsets.copy()
    for j in range(1, 20):
        rest[j] = rest[PARENT[j]] + offsets[j]
    rest_world = rest + root_rest  # joints' rest positions in glTF space (rest rotations: identity)
    P, N, T, Jv = body_mesh(rest_world, offsets)
    ibm = np.broadcast_to(np.eye(4), (20, 4, 4)).copy()
    ibm[:, :3, 3] = -rest_world
    pos_acc = b.add(P.astype(np.float32), gl.FLOAT, "VEC3", gl.ARRAY_BUFFER, minmax=True)
    nrm_acc = b.add(N.astype(np.float32), gl.FLOAT, "VEC3", gl.ARRAY_BUFFER)
    jnt = np.zeros((len(P), 4), np.uint8)
    jnt[:, 0] = Jv
    wgt = np.zeros((len(P), 4), np.float32)
    wgt[:, 0] = 1.0
    j_acc = b.add(jnt, gl.UNSIGNED_BYTE, "VEC4", gl.ARRAY_BUFFER)
    w_acc = b.add(wgt, gl.FLOAT, "VEC4", gl.ARRAY_BUFFER)
    idx_type, idx = (gl.UNSIGNED_SHORT, T.astype(np.uint16)) if len(P) < 65535 else (gl.UNSIGNED_INT, T.astype(np.uint32))
    i_acc = b.add(idx.ravel(), idx_type, "SCALAR", gl.ELEMENT_ARRAY_BUFFER)
    ibm_acc = b.add(_mat4_colmajor(ibm), gl.FLOAT, "MAT4")
    g.meshes.append(gl.Mesh(name="body", primitives=[gl.Primitive(
        attributes=gl.Attributes(POSITION=pos_acc, NORMAL=nrm_acc, JOINTS_0=j_acc, WEIGHTS_0=w_acc),
        indices=i_acc, material=0)]))
    g.skins.append(gl.Skin(name="kinect_v1", joints=list(range(20)), skeleton=0, inverseBindMatrices=ibm_acc))
    g.nodes.append(gl.Node(name="body", mesh=0, skin=0))
    g.scenes = [gl.Scene(name="kinegraph", nodes=[0, 20])]
    report_err = []
    for ci, clip in enumerate(clips):
        prog("rigging clips", 0.1 + 0.8 * ci / max(len(clips), 1))
        joints, ok = clip_joints(result, clip)
        rig = fit_rig(joints, present, ok, offsets=offsets)
        report_err.append(position_distances(rig, joints, ok))
        G = rig.rotations.copy()
        G[:, 0] = TURN @ G[:, 0]  # the root's rotation into glTF space; the others are relative
        rig_t = Rig(offsets, G, rig.root @ TURN.T, rig.present, rig.lengths)
        L = rig_t.local_rotations()
        q = quaternions(L).astype(np.float32)  # (F, 20, 4)
        times = (np.arange(len(clip)) / fps).astype(np.float32)
        t_acc = b.add(times, gl.FLOAT, "SCALAR", minmax=True)
        samplers, channels = [], []
        for j in range(20):
            a = b.add(np.ascontiguousarray(q[:, j]), gl.FLOAT, "VEC4")
            samplers.append(gl.AnimationSampler(input=t_acc, output=a, interpolation="LINEAR"))
            channels.append(gl.AnimationChannel(sampler=len(samplers) - 1, target=gl.AnimationChannelTarget(node=j, path="rotation")))
        a = b.add(rig_t.root.astype(np.float32), gl.FLOAT, "VEC3")
        samplers.append(gl.AnimationSampler(input=t_acc, output=a, interpolation="LINEAR"))
        channels.append(gl.AnimationChannel(sampler=len(samplers) - 1, target=gl.AnimationChannelTarget(node=0, path="translation")))
        g.animations.append(gl.Animation(name=clip.name, samplers=samplers, channels=channels))
    sm = state_machine(result, clips, out.name)
    g.asset.extras = {"kinegraph_state_machine": sm}
    blob = b.blob()
    g.buffers.append(gl.Buffer(byteLength=len(blob)))
    g.set_binary_blob(blob)
    prog("writing", 0.95)
    side = out.with_name(out.stem + ".statemachine.json")
    tmp, stmp = out.with_name(f".{out.name}.tmp"), side.with_name(f".{side.name}.tmp")
    try:
        tmp.write_bytes(b"".join(g.save_to_bytes()))
        stmp.write_text(json.dumps(sm, indent=1))
        os.replace(tmp, out)
        os.replace(stmp, side)
    finally:
        tmp.unlink(missing_ok=True)
        stmp.unlink(missing_ok=True)
    return {"format": "glb", "clip": "graph" if route is None else clips[0].name, "frames": sum(len(c) for c in clips),
            "fps": fps, "joints": 20, "clips": [c.name for c in clips], "files": [str(out), str(side)],
            "vertices": int(len(P)), "position_error_m": error_summary(np.concatenate(report_err))}
