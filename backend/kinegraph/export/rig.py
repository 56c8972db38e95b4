"""Joint positions to a rig: a fixed-length Kinect v1 hierarchy with per-frame rotations.

Symbols: p_j (F, 3) joint positions (metres), G_j (F, 3, 3) the joint's global rotation, o_c (3,)
the constant rest offset of child c in its parent's frame, so that ``p_c = p_j + G_j o_c``.

The rest pose is a T-pose in the figure's own frame: +x its left, +y up, +z its front (the
glTF convention). Bone lengths are the medians over the take; the offsets of the two joints
with three children (HipCenter: Spine and the hips; ShoulderCenter: Head and the shoulders)
are the medians of the children's vectors in a frame built from the hip line (resp. the
shoulder line) and the spine, so they keep the take's own proportions. Per frame:

- a joint with three children gets the rotation that best maps their rest offsets onto the
  vectors from its (rebuilt) position to the captured children (Kabsch): the twist of the pelvis
  and of the chest comes from the hip and shoulder lines;
- a joint with one child gets its parent's rotation followed by the least rotation that turns
  the bone onto the captured direction (swing only: the twist is inherited from the parent);
- a leaf (Head, hands, feet) keeps its parent's rotation.

Directions are taken from the rebuilt parent to the captured child, so a joint's position error
is its own bone's length deviation from the median, never a sum down the chain. The root keeps
the captured HipCenter as its translation.

Joints a joint set lacks (NiTE has no hip centre, wrists or feet) are placed for the rig only
(hip centre between the hips, a wrist on its hand, a foot on its ankle ...): a zero-length bone
where nothing better is known. They are marked absent and left out of the error figures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinegraph.motion.joints import KINECT_V1_BONES, KINECT_V1_NAMES

J = len(KINECT_V1_NAMES)
#: parent of each Kinect v1 joint (-1 for the root HipCenter)
PARENT = np.full(J, -1, np.int64)
for _p, _c in KINECT_V1_BONES:
    PARENT[_c] = _p
CHILDREN: tuple[tuple[int, ...], ...] = tuple(tuple(int(c) for c in np.flatnonzero(PARENT == j)) for j in range(J))
#: topological order (parents first): the Kinect v1 order already is one
ORDER = tuple(range(J))

_X, _Y, _Z = np.eye(3)
#: rest direction of the bone into each single-child joint's child, in the rest (T-pose) frame
_REST_DIR = {
    1: _Y,                       # Spine -> ShoulderCenter
    4: _X, 5: _X, 6: _X,         # the left arm along the figure's left
    8: -_X, 9: -_X, 10: -_X,     # the right arm
    12: -_Y, 13: -_Y, 14: _Z,    # left hip -> knee -> ankle down, ankle -> foot forward
    16: -_Y, 17: -_Y, 18: _Z,
}
#: a leaf's End Site: the direction of the bone that ends at it, this long (metres)
END_SITE_M = {3: 0.12, 7: 0.06, 11: 0.06, 15: 0.05, 19: 0.05}


@dataclass(frozen=True)
class Rig:
    """A fitted rig.

    Attributes
    ----------
    offsets : ndarray of shape (20, 3)
        Rest offset of each joint from its parent (the root's: zero), metres.
    rotations : ndarray of shape (F, 20, 3, 3)
        Global rotation of each joint per frame (rest pose: identity).
    root : ndarray of shape (F, 3)
        Root (HipCenter) position per frame, metres.
    present : ndarray of shape (20,), bool
        Joints the source had; the others were placed for the rig only.
    lengths : ndarray of shape (20,)
        Bone length into each joint (the root's: 0).
    """

    offsets: np.ndarray
    rotations: np.ndarray
    root: np.ndarray
    present: np.ndarray
    lengths: np.ndarray

    @property
    def n_frames(self) -> int:
        return int(self.root.shape[0])

    def local_rotations(self) -> np.ndarray:
        """(F, 20, 3, 3) rotations relative to the parent: ``L_j = G_parent^T G_j``."""
        G = self.rotations
        L = G.copy()
        for j in ORDER:
            p = PARENT[j]
            if p >= 0:
                L[:, j] = np.swapaxes(G[:, p], 1, 2) @ G[:, j]
        return L

    def positions(self) -> np.ndarray:
        """(F, 20, 3) joint positions by forward kinematics."""
        return forward(self.offsets, self.rotations, self.root)

    def rest_positions(self) -> np.ndarray:
        """(20, 3) joint positions of the rest pose, root at the origin."""
        pos = np.zeros((J, 3))
        for j in ORDER:
            if PARENT[j] >= 0:
                pos[j] = pos[PARENT[j]] + self.offsets[j]
        return pos

    def end_site(self, j: int) -> np.ndarray:
        """Offset of leaf ``j``'s End Site: along its bone (the head: up)."""
        d = self.offsets[j]
        n = float(np.linalg.norm(d))
        u = d / n if n > 1e-6 else (_Y if j == 3 else np.array([0.0, -1.0, 0.0]))
        return u * END_SITE_M.get(j, 0.05)


def forward(offsets: np.ndarray, rotations: np.ndarray, root: np.ndarray) -> np.ndarray:
    """Positions (F, 20, 3) from rest offsets, global rotations and root positions."""
    F = rotations.shape[0]
    pos = np.zeros((F, J, 3))
    pos[:, 0] = root
    for j in ORDER[1:]:
        p = PARENT[j]
        pos[:, j] = pos[:, p] + rotations[:, p] @ offsets[j]
    return pos


def fill_joints(joints: np.ndarray, present: np.ndarray, valid: np.ndarray | None = None) -> np.ndarray:
    """Joints (F, 20, 3) with absent joints placed for the rig and invalid frames held.

    Parameters
    ----------
    joints : ndarray of shape (F, 20, 3)
        Kinect v1 layout; values of absent joints and invalid frames are ignored.
    present : ndarray of shape (20,), bool
    valid : ndarray of shape (F,), bool, optional
        Frames with a skeleton; the others take the nearest valid frame's pose.
    """
    x = np.array(joints, dtype=np.float64)
    F = x.shape[0]
    if F == 0:
        raise ValueError("the clip has no frames; choose a motion or route with frames")
    ok = np.ones(F, bool) if valid is None else np.asarray(valid, bool) & np.isfinite(x[:, present]).all(axis=(1, 2))
    if not ok.any():
        raise ValueError("no frame of the clip has a skeleton; nothing to rig")
    if not ok.all():
        good = np.flatnonzero(ok)
        near = good[np.clip(np.searchsorted(good, np.arange(F)), 0, len(good) - 1)]
        left = good[np.clip(np.searchsorted(good, np.arange(F)) - 1, 0, len(good) - 1)]
        near = np.where(np.abs(left - np.arange(F)) <= np.abs(near - np.arange(F)), left, near)
        x = x[near]
    have = np.asarray(present, bool).copy()

    def mid(a: int, b: int) -> np.ndarray | None:
        return 0.5 * (x[:, a] + x[:, b]) if have[a] and have[b] else None

    rules = (
        (0, lambda: mid(12, 16)), (2, lambda: mid(4, 8)), (1, lambda: mid(0, 2)),
        (6, lambda: x[:, 7] if have[7] else None), (10, lambda: x[:, 11] if have[11] else None),
        (7, lambda: x[:, 6] if have[6] else None), (11, lambda: x[:, 10] if have[10] else None),
        (14, lambda: x[:, 15] if have[15] else None), (18, lambda: x[:, 19] if have[19] else None),
        (15, lambda: x[:, 14] if have[14] else None), (19, lambda: x[:, 18] if have[18] else None),
    )
    for j, rule in rules:
        if not have[j]:
            v = rule()
            if v is not None:
                x[:, j], have[j] = v, True
    for j in ORDER:  # anything still missing sits on its parent (the root on the first joint found)
        if not have[j]:
            if PARENT[j] >= 0 and have[PARENT[j]]:
                x[:, j] = x[:, PARENT[j]]
            else:
                k = int(np.flatnonzero(have)[0]) if have.any() else -1
                if k < 0:
                    raise ValueError("the motion has no joints to rig")
                x[:, j] = x[:, k]
            have[j] = True
    return x


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, 1e-12), n[..., 0]


def _frame(up: np.ndarray, lateral: np.ndarray) -> np.ndarray:
    """(F, 3, 3) rotations whose columns are (left, up, front) from an up and a left vector."""
    u, _ = _unit(up)
    l = lateral - np.sum(lateral * u, axis=-1, keepdims=True) * u
    l, _ = _unit(l)
    f = np.cross(l, u)
    return np.stack([l, u, f], axis=-1)


def _swing(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(F, 3, 3) least rotations taking unit vectors a to b (identity where b is ~zero)."""
    v = np.cross(a, b)
    c = np.sum(a * b, axis=-1)
    s = np.linalg.norm(v, axis=-1)
    F = a.shape[0]
    R = np.broadcast_to(np.eye(3), (F, 3, 3)).copy()
    # Rodrigues: R = I + [v]x + [v]x^2 (1 - c) / s^2
    K = np.zeros((F, 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    ok = s > 1e-9
    R[ok] += K[ok] + (K[ok] @ K[ok]) * ((1 - c[ok]) / s[ok] ** 2)[:, None, None]
    opposite = (~ok) & (c < 0)
    if opposite.any():  # half a turn about any axis perpendicular to a
        ax = np.cross(a[opposite], np.where(np.abs(a[opposite, :1]) < 0.9, _X, _Y))
        ax, _ = _unit(ax)
        R[opposite] = 2 * ax[:, :, None] * ax[:, None, :] - np.eye(3)
    return R


def _kabsch(rest: np.ndarray, cur: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(F, 3, 3) rotations R minimising sum_k w_k |R rest_k - cur_fk|^2; rest (K, 3), cur (F, K, 3)."""
    H = np.einsum("k,ki,fkj->fij", w, rest, cur)  # sum w rest cur^T
    U, _, Vt = np.linalg.svd(H)
    V = np.swapaxes(Vt, 1, 2)
    d = np.sign(np.linalg.det(V @ np.swapaxes(U, 1, 2)))
    D = np.broadcast_to(np.eye(3), H.shape).copy()
    D[:, 2, 2] = np.where(d == 0, 1.0, d)
    return V @ D @ np.swapaxes(U, 1, 2)


def rest_offsets(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rest offsets (20, 3) and bone lengths (20,) of filled joints ``x`` (F, 20, 3): median
    lengths, T-pose limbs, the pelvis' and chest's children as the median in their own frame."""
    bone = x - x[:, np.maximum(PARENT, 0)]
    lengths = np.median(np.linalg.norm(bone, axis=-1), axis=0)
    lengths[0] = 0.0
    offsets = np.zeros((J, 3))
    for j, d in _REST_DIR.items():
        (c,) = CHILDREN[j]
        offsets[c] = d * lengths[c]
    for j, Rf in _three_child_frames(x).items():
        for c in CHILDREN[j]:
            loc = np.einsum("fji,fj->fi", Rf, bone[:, c])  # R^T v
            med = np.median(loc, axis=0)
            n = np.linalg.norm(med)
            offsets[c] = med / n * lengths[c] if n > 1e-9 else 0.0
    return offsets, lengths


def _three_child_frames(x: np.ndarray) -> dict[int, np.ndarray]:
    """Frames of the pelvis (spine up, hip line left) and chest (spine up, shoulder line left)."""
    return {0: _frame(x[:, 1] - x[:, 0], x[:, 12] - x[:, 16]), 2: _frame(x[:, 2] - x[:, 1], x[:, 4] - x[:, 8])}


def fit_rig(joints: np.ndarray, present: np.ndarray, valid: np.ndarray | None = None,
            offsets: np.ndarray | None = None) -> Rig:
    """Fit a fixed-length rig to Kinect v1 joint positions.

    Parameters
    ----------
    joints : ndarray of shape (F, 20, 3)
        Positions in metres (any right-handed, y-up frame); not changed.
    present : ndarray of shape (20,), bool
        Joints the source has.
    valid : ndarray of shape (F,), bool, optional
    offsets : ndarray of shape (20, 3), optional
        Rest offsets to use (one skeleton shared by several clips, ``rest_offsets``); default:
        this clip's own.

    Returns
    -------
    Rig
    """
    present = np.asarray(present, bool)
    if present.shape != (J,):
        raise ValueError(f"present must have 20 entries (Kinect v1 layout), got {present.shape}")
    x = fill_joints(joints, present, valid)
    F = x.shape[0]
    if offsets is None:
        offsets, lengths = rest_offsets(x)
    else:
        offsets = np.asarray(offsets, np.float64)
        lengths = np.linalg.norm(offsets, axis=-1)
    frames = _three_child_frames(x)
    G = np.zeros((F, J, 3, 3))
    pos = np.zeros((F, J, 3))
    pos[:, 0] = x[:, 0]
    for j in ORDER:
        p = PARENT[j]
        Gp = G[:, p] if p >= 0 else np.broadcast_to(np.eye(3), (F, 3, 3))
        kids = CHILDREN[j]
        if len(kids) > 1:
            rest = np.stack([offsets[c] for c in kids])
            cur = np.stack([x[:, c] - pos[:, j] for c in kids], axis=1)
            w = np.array([1.0 if np.linalg.norm(offsets[c]) > 1e-9 else 0.0 for c in kids])
            G[:, j] = _kabsch(rest, cur, w) if w.sum() >= 2 else frames.get(j, Gp)
        elif len(kids) == 1 and lengths[kids[0]] > 1e-9:
            c = kids[0]
            a = Gp @ (offsets[c] / lengths[c])
            b, nb = _unit(x[:, c] - pos[:, j])
            S = _swing(a, b)
            S[nb < 1e-9] = np.eye(3)
            G[:, j] = S @ Gp
        else:
            G[:, j] = Gp
        for c in kids:
            pos[:, c] = pos[:, j] + G[:, j] @ offsets[c]
    return Rig(offsets=offsets, rotations=G, root=x[:, 0].copy(), present=present.copy(), lengths=lengths)


def position_distances(rig: Rig, joints: np.ndarray, valid: np.ndarray | None = None) -> np.ndarray:
    """Distances (metres) between the rig's joints and the captured ones, over present joints of
    valid frames, flattened."""
    pos = rig.positions()
    x = np.asarray(joints, np.float64)
    ok = np.ones(len(x), bool) if valid is None else np.asarray(valid, bool)
    return np.linalg.norm(pos[ok][:, rig.present] - x[ok][:, rig.present], axis=-1).ravel()


def error_summary(d: np.ndarray) -> dict:
    """``median``, ``p95``, ``max`` (metres) and ``count`` of distances."""
    if d.size == 0:
        return {"median": None, "p95": None, "max": None, "count": 0}
    return {"median": float(np.median(d)), "p95": float(np.percentile(d, 95)), "max": float(d.max()), "count": int(d.size)}


def position_error(rig: Rig, joints: np.ndarray, valid: np.ndarray | None = None) -> dict:
    """``error_summary`` of ``position_distances``."""
    return error_summary(position_distances(rig, joints, valid))


def euler_zxy(L: np.ndarray) -> np.ndarray:
    """Degrees (..., 3) as (z, x, y) with ``L = Rz(z) Rx(x) Ry(y)`` (BVH ``Zrotation Xrotation Yrotation``)."""
    sx = np.clip(L[..., 2, 1], -1.0, 1.0)
    x = np.arcsin(sx)
    z = np.arctan2(-L[..., 0, 1], L[..., 1, 1])
    y = np.arctan2(-L[..., 2, 0], L[..., 2, 2])
    gimbal = np.abs(sx) > 1 - 1e-9  # x = +-90 deg: z and y turn about one axis; put it all in z
    if np.any(gimbal):
        z = np.where(gimbal, np.arctan2(L[..., 1, 0], L[..., 0, 0]), z)
        y = np.where(gimbal, 0.0, y)
    return np.degrees(np.stack([z, x, y], axis=-1))


def quaternions(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) as (x, y, z, w) of rotation matrices (..., 3, 3), w >= 0 where
    possible and consecutive frames (axis -2 of the result) on one hemisphere."""
    m = R
    t = m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]
    q = np.empty(R.shape[:-2] + (4,))
    cands = np.stack([
        np.stack([m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1], 1 + t], -1),
        np.stack([1 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2], m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0], m[..., 2, 1] - m[..., 1, 2]], -1),
        np.stack([m[..., 0, 1] + m[..., 1, 0], 1 + m[..., 1, 1] - m[..., 0, 0] - m[..., 2, 2], m[..., 1, 2] + m[..., 2, 1], m[..., 0, 2] - m[..., 2, 0]], -1),
        np.stack([m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1], 1 + m[..., 2, 2] - m[..., 0, 0] - m[..., 1, 1], m[..., 1, 0] - m[..., 0, 1]], -1),
    ], axis=-2)
    diag = np.stack([t, m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]], -1)
    pick = np.argmax(diag, axis=-1)
    q = np.take_along_axis(cands, pick[..., None, None], axis=-2)[..., 0, :]
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(q[..., 3:4] < 0, -q, q)
    if q.ndim >= 2 and q.shape[0] > 1:  # frames first: keep neighbours on one hemisphere (no spins)
        for f in range(1, q.shape[0]):
            flip = np.sum(q[f] * q[f - 1], axis=-1) < 0
            q[f] = np.where(flip[..., None], -q[f], q[f])
    return q
