"""Joint sets the server knows, by name, and MediaPipe's landmarks mapped onto Kinect v1.

The agent does not import the backend: these names repeat the server's joint sets
(``kinect_v1``, ``nite``, ``kinect_v2``) so that chunks carry joints in the order the server
expects for the ``joint_set`` named when the capture is opened.
"""

from __future__ import annotations

import numpy as np

KINECT_V1_NAMES = (
    "HipCenter", "Spine", "ShoulderCenter", "Head",
    "ShoulderLeft", "ElbowLeft", "WristLeft", "HandLeft",
    "ShoulderRight", "ElbowRight", "WristRight", "HandRight",
    "HipLeft", "KneeLeft", "AnkleLeft", "FootLeft",
    "HipRight", "KneeRight", "AnkleRight", "FootRight",
)

#: NiTE2 joint order (``nite::JointType`` 0..14).
NITE_NAMES = (
    "Head", "Neck", "LeftShoulder", "RightShoulder", "LeftElbow", "RightElbow",
    "LeftHand", "RightHand", "Torso", "LeftHip", "RightHip", "LeftKnee", "RightKnee",
    "LeftFoot", "RightFoot",
)

KINECT_V2_NAMES = (
    "SpineBase", "SpineMid", "Neck", "Head",
    "ShoulderLeft", "ElbowLeft", "WristLeft", "HandLeft",
    "ShoulderRight", "ElbowRight", "WristRight", "HandRight",
    "HipLeft", "KneeLeft", "AnkleLeft", "FootLeft",
    "HipRight", "KneeRight", "AnkleRight", "FootRight",
    "SpineShoulder", "HandTipLeft", "ThumbLeft", "HandTipRight", "ThumbRight",
)

JOINT_SETS: dict[str, tuple[str, ...]] = {
    "kinect_v1": KINECT_V1_NAMES,
    "nite": NITE_NAMES,
    "kinect_v2": KINECT_V2_NAMES,
}

#: MediaPipe Pose landmark indices (33) used for each Kinect v1 joint: the joint is the mean
#: of the listed landmarks; an empty tuple means MediaPipe has no corresponding joint (absent,
#: joint_conf 0). Landmarks: 7/8 ears, 11/12 shoulders, 13/14 elbows, 15/16 wrists,
#: 17/18 pinky knuckles, 19/20 index knuckles, 23/24 hips, 25/26 knees, 27/28 ankles,
#: 31/32 foot index (toes). MediaPipe's "left" is the person's left, as Kinect's.
MEDIAPIPE_TO_V1: tuple[tuple[int, ...], ...] = (
    (23, 24),   # HipCenter: midpoint of the hips
    (),         # Spine: no landmark on the spine
    (11, 12),   # ShoulderCenter: midpoint of the shoulders
    (7, 8),     # Head: midpoint of the ears (the head's centre, not the face surface)
    (11,), (13,), (15,), (17, 19),   # left shoulder, elbow, wrist, hand (knuckles' centre)
    (12,), (14,), (16,), (18, 20),   # right shoulder, elbow, wrist, hand
    (23,), (25,), (27,), (31,),      # left hip, knee, ankle, foot
    (24,), (26,), (28,), (32,),      # right hip, knee, ankle, foot
)

N_MEDIAPIPE_LANDMARKS = 33

#: Kinect v1 bones (parent, child), from the hips outwards, with the longest each can plausibly be
#: in metres (generous: a tall adult's bone and the spread of MediaPipe's joint centres). The
#: Spine is absent with MediaPipe, so ShoulderCenter hangs from HipCenter directly.
V1_BONES_MAX_M: tuple[tuple[int, int, float], ...] = (
    (0, 2, 0.80),    # HipCenter -> ShoulderCenter (the trunk)
    (2, 3, 0.45),    # ShoulderCenter -> Head
    (2, 4, 0.32), (4, 5, 0.45), (5, 6, 0.42), (6, 7, 0.22),     # left arm
    (2, 8, 0.32), (8, 9, 0.45), (9, 10, 0.42), (10, 11, 0.22),  # right arm
    (0, 12, 0.25), (12, 13, 0.65), (13, 14, 0.62), (14, 15, 0.32),   # left leg
    (0, 16, 0.25), (16, 17, 0.65), (17, 18, 0.62), (18, 19, 0.32),   # right leg
)


def joint_names(joint_set: str) -> tuple[str, ...]:
    """Joint names of a server joint set, in storage order."""
    try:
        return JOINT_SETS[joint_set]
    except KeyError:
        raise ValueError(f"unknown joint set {joint_set!r}; the server knows {sorted(JOINT_SETS)}") from None


def mediapipe_to_v1(landmarks_px: np.ndarray, visibility: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Combine MediaPipe landmarks into Kinect v1 joints (still in pixels).

    Parameters
    ----------
    landmarks_px : ndarray of shape (33, 2)
        Landmark pixel coordinates (u, v).
    visibility : ndarray of shape (33,)
        MediaPipe visibility in [0, 1].

    Returns
    -------
    uv : ndarray of shape (20, 2), float64
        Pixel position of each Kinect v1 joint (0 where absent).
    vis : ndarray of shape (20,), float64
        Least visibility of the landmarks a joint is made of (0 where absent).
    """
    lm = np.asarray(landmarks_px, dtype=np.float64)
    visib = np.asarray(visibility, dtype=np.float64)
    if lm.shape != (N_MEDIAPIPE_LANDMARKS, 2) or visib.shape != (N_MEDIAPIPE_LANDMARKS,):
        raise ValueError(f"expected 33 MediaPipe landmarks (33, 2) and (33,), got {lm.shape} and {visib.shape}")
    uv = np.zeros((len(KINECT_V1_NAMES), 2))
    vis = np.zeros(len(KINECT_V1_NAMES))
    for j, src in enumerate(MEDIAPIPE_TO_V1):
        if src:
            uv[j] = lm[list(src)].mean(axis=0)
            vis[j] = visib[list(src)].min()
    return uv, vis
