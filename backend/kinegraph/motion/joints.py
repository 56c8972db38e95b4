"""Joint sets and their mapping onto the Kinect v1 set (the paper's 20 joints).

Every motion is compared in the Kinect v1 layout. A joint set that lacks a Kinect v1 joint
maps it to -1: that joint is left out of distances, never invented.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

import numpy as np

KINECT_V1_NAMES = (
    "HipCenter", "Spine", "ShoulderCenter", "Head",
    "ShoulderLeft", "ElbowLeft", "WristLeft", "HandLeft",
    "ShoulderRight", "ElbowRight", "WristRight", "HandRight",
    "HipLeft", "KneeLeft", "AnkleLeft", "FootLeft",
    "HipRight", "KneeRight", "AnkleRight", "FootRight",
)

#: Kinect v1 bones as (parent, child) index pairs, used for bone lengths and drawing.
KINECT_V1_BONES = (
    (0, 1), (1, 2), (2, 3),
    (2, 4), (4, 5), (5, 6), (6, 7),
    (2, 8), (8, 9), (9, 10), (10, 11),
    (0, 12), (12, 13), (13, 14), (14, 15),
    (0, 16), (16, 17), (17, 18), (18, 19),
)


@dataclass(frozen=True)
class JointSet:
    """A named list of joints and how each Kinect v1 joint is found in it.

    Attributes
    ----------
    name : str
        Identifier stored with a motion (``"kinect_v1"``, ``"nite"``, ``"kinect_v2"``, ``"bvh"``...).
    names : tuple of str, length J
        Joint names in storage order.
    to_v1 : tuple of int, length 20
        For each Kinect v1 joint, the index of the joint in this set, or -1 when absent.
    """

    name: str
    names: tuple[str, ...]
    to_v1: tuple[int, ...]

    def __post_init__(self) -> None:
        if len(self.to_v1) != len(KINECT_V1_NAMES):
            raise ValueError(f"joint set {self.name!r}: to_v1 must have 20 entries, got {len(self.to_v1)}")
        bad = [i for i in self.to_v1 if i < -1 or i >= len(self.names)]
        if bad:
            raise ValueError(f"joint set {self.name!r}: to_v1 indices {bad} outside 0..{len(self.names) - 1}")

    @property
    def n_joints(self) -> int:
        return len(self.names)

    @classmethod
    def from_aliases(cls, name: str, names: tuple[str, ...], aliases: dict[str, tuple[str, ...]]) -> "JointSet":
        """Build a set whose Kinect v1 mapping is found by name.

        ``aliases`` maps each Kinect v1 name to candidate names in this set, first match wins
        (case-insensitive).
        """
        lower = {n.lower(): i for i, n in enumerate(names)}
        to_v1 = []
        for v1 in KINECT_V1_NAMES:
            idx = -1
            for cand in (v1, *aliases.get(v1, ())):
                if cand.lower() in lower:
                    idx = lower[cand.lower()]
                    break
            to_v1.append(idx)
        return cls(name=name, names=tuple(names), to_v1=tuple(to_v1))


KINECT_V1 = JointSet("kinect_v1", KINECT_V1_NAMES, tuple(range(20)))

NITE_NAMES = (
    "Head", "Neck", "LeftShoulder", "RightShoulder", "LeftElbow", "RightElbow",
    "LeftHand", "RightHand", "Torso", "LeftHip", "RightHip", "LeftKnee", "RightKnee",
    "LeftFoot", "RightFoot",
)
# NiTE's "hand" sits at the wrist/palm and its "foot" at the ankle; it has no hip centre,
# wrists-as-hands or toes: those Kinect v1 joints are absent (-1).
NITE = JointSet.from_aliases(
    "nite",
    NITE_NAMES,
    {
        "Spine": ("Torso",),
        "ShoulderCenter": ("Neck",),
        "ShoulderLeft": ("LeftShoulder",), "ElbowLeft": ("LeftElbow",), "HandLeft": ("LeftHand",),
        "ShoulderRight": ("RightShoulder",), "ElbowRight": ("RightElbow",), "HandRight": ("RightHand",),
        "HipLeft": ("LeftHip",), "KneeLeft": ("LeftKnee",), "AnkleLeft": ("LeftFoot",),
        "HipRight": ("RightHip",), "KneeRight": ("RightKnee",), "AnkleRight": ("RightFoot",),
    },
)

KINECT_V2_NAMES = (
    "SpineBase", "SpineMid", "Neck", "Head",
    "ShoulderLeft", "ElbowLeft", "WristLeft", "HandLeft",
    "ShoulderRight", "ElbowRight", "WristRight", "HandRight",
    "HipLeft", "KneeLeft", "AnkleLeft", "FootLeft",
    "HipRight", "KneeRight", "AnkleRight", "FootRight",
    "SpineShoulder", "HandTipLeft", "ThumbLeft", "HandTipRight", "ThumbRight",
)
KINECT_V2 = JointSet.from_aliases(
    "kinect_v2",
    KINECT_V2_NAMES,
    {"HipCenter": ("SpineBase",), "Spine": ("SpineMid",), "ShoulderCenter": ("SpineShoulder",)},
)

#: Azure Kinect Body Tracking SDK (k4abt) joints, in its K4ABT_JOINT_* order.
AZURE_KINECT_NAMES = (
    "Pelvis", "SpineNavel", "SpineChest", "Neck",
    "ClavicleLeft", "ShoulderLeft", "ElbowLeft", "WristLeft", "HandLeft", "HandTipLeft", "ThumbLeft",
    "ClavicleRight", "ShoulderRight", "ElbowRight", "WristRight", "HandRight", "HandTipRight", "ThumbRight",
    "HipLeft", "KneeLeft", "AnkleLeft", "FootLeft", "HipRight", "KneeRight", "AnkleRight", "FootRight",
    "Head", "Nose", "EyeLeft", "EarLeft", "EyeRight", "EarRight",
)
# k4abt's NECK sits at the base of the neck between the shoulders, where Kinect v1 puts
# ShoulderCenter; SPINE_NAVEL is the mid-spine (Kinect v1 Spine).
AZURE_KINECT = JointSet.from_aliases(
    "azure_kinect",
    AZURE_KINECT_NAMES,
    {"HipCenter": ("Pelvis",), "Spine": ("SpineNavel",), "ShoulderCenter": ("Neck",)},
)

JOINT_SETS: dict[str, JointSet] = {s.name: s for s in (KINECT_V1, NITE, KINECT_V2, AZURE_KINECT)}


def get_joint_set(name: str, names: tuple[str, ...] | None = None) -> JointSet:
    """Return the joint set called ``name``.

    For skeletons whose joints are named by the file (``"bvh"``), pass their ``names``; the
    Kinect v1 mapping is then found from common BVH naming conventions.
    """
    if name in JOINT_SETS:
        js = JOINT_SETS[name]
        if names is not None and tuple(names) != js.names:
            raise ValueError(f"joint set {name!r} has joints {js.names}, the motion names {tuple(names)}")
        return js
    if name == "bvh":
        if not names:
            raise ValueError("joint set 'bvh' needs the joint names of the file")
        return JointSet("bvh", tuple(names), match_v1(tuple(names)))
    raise ValueError(f"unknown joint set {name!r}; known: {sorted(JOINT_SETS) + ['bvh']}")


#: Candidate BVH joint names (CMU, Bandai-Namco, Mixamo conventions) per Kinect v1 joint.
#: First match wins, so the later CMU (bvh11) names ``LeftShoulder``/``LeftElbow``/``LeftWrist``/
#: ``LFingers`` apply only to skeletons without the Mixamo-style ``LeftArm``/``LeftForeArm``/``LeftHand``.
BVH_ALIASES: dict[str, tuple[str, ...]] = {
    "HipCenter": ("Hips", "Hip", "pelvis", "mixamorig:Hips", "Root"),
    "Spine": ("Spine1", "Spine", "Chest", "LowerBack", "mixamorig:Spine1"),
    "ShoulderCenter": ("Neck", "Neck1", "mixamorig:Neck"),
    "Head": ("Head", "mixamorig:Head"),
    "ShoulderLeft": ("LeftArm", "UpperArm_L", "LeftUpArm", "mixamorig:LeftArm", "LeftShoulder"),
    "ElbowLeft": ("LeftForeArm", "LowerArm_L", "LeftLowArm", "mixamorig:LeftForeArm", "LeftElbow"),
    "WristLeft": ("LeftHand", "Hand_L", "mixamorig:LeftHand", "LeftWrist"),
    "HandLeft": ("LeftHandIndex1", "LeftFingerBase", "LeftHandEnd", "mixamorig:LeftHandIndex1", "LFingers"),
    "ShoulderRight": ("RightArm", "UpperArm_R", "RightUpArm", "mixamorig:RightArm", "RightShoulder"),
    "ElbowRight": ("RightForeArm", "LowerArm_R", "RightLowArm", "mixamorig:RightForeArm", "RightElbow"),
    "WristRight": ("RightHand", "Hand_R", "mixamorig:RightHand", "RightWrist"),
    "HandRight": ("RightHandIndex1", "RightFingerBase", "RightHandEnd", "mixamorig:RightHandIndex1", "RFingers"),
    "HipLeft": ("LeftUpLeg", "UpperLeg_L", "LeftHip", "mixamorig:LeftUpLeg"),
    "KneeLeft": ("LeftLeg", "LowerLeg_L", "LeftKnee", "mixamorig:LeftLeg"),
    "AnkleLeft": ("LeftFoot", "Foot_L", "LeftAnkle", "mixamorig:LeftFoot"),
    "FootLeft": ("LeftToeBase", "Toes_L", "LeftToe", "mixamorig:LeftToeBase"),
    "HipRight": ("RightUpLeg", "UpperLeg_R", "RightHip", "mixamorig:RightUpLeg"),
    "KneeRight": ("RightLeg", "LowerLeg_R", "RightKnee", "mixamorig:RightLeg"),
    "AnkleRight": ("RightFoot", "Foot_R", "RightAnkle", "mixamorig:RightFoot"),
    "FootRight": ("RightToeBase", "Toes_R", "RightToe", "mixamorig:RightToeBase"),
}


#: Exporter vocabularies per Kinect v1 joint, as *canonical* names (see ``canonical_name``: no
#: namespace or rig prefix, lower case, no separators, side as a ``left``/``right`` prefix), most
#: specific first.  Consulted before ``BVH_ALIASES`` (see ``match_v1``), never reusing a joint.
#: Sources: Biovision (LeftUpArm/LeftLowArm/LeftUpLeg/LeftLowLeg), Mixamo and Rokoko (LeftArm,
#: LeftForeArm, LeftUpLeg, LeftLeg, LeftToeBase; Rokoko also LeftThigh/LeftShin), 3ds Max Biped
#: ("Bip01 L UpperArm", "Bip01 L Forearm", "Bip01 L Thigh", "Bip01 L Calf", "Bip01 L Toe0"),
#: MotionBuilder HumanIK (Character1_LeftUpLeg ...), Xsens MVN (Pelvis, L5, T8, RightUpperArm,
#: RightUpperLeg, RightLowerLeg; older: RightHip, RightKnee, RightAnkle, RightToe), Perception
#: Neuron (Hips, Spine1..3, LeftArm ...), OptiTrack Motive (Hip, Ab, Chest, LUArm, LFArm, LThigh,
#: LShin, LToe), CMU/MocapBank (LeftHip, LeftKnee, LeftAnkle, LeftShoulder, LeftElbow, LeftWrist),
#: Unreal's mannequin (pelvis, spine_01, neck_01, upperarm_l, lowerarm_l, thigh_l, calf_l, ball_l),
#: Daz Genesis (hip, abdomenLower, neckLower, lShldrBend, lForearmBend, lThighBend, lShin, lToe).
#: Order matters where vocabularies collide: Mixamo's ``LeftShoulder`` is the clavicle and
#: ``LeftArm`` the shoulder joint, so ``arm``/``upperarm`` come before ``shoulder``; a wrist
#: joint, when there is one, is the wrist and ``hand`` then the hand.
V1_VOCABULARY: dict[str, tuple[str, ...]] = {
    "HipCenter": ("hips", "hip", "pelvis", "root"),
    "Spine": ("spine1", "spine", "spine01", "ab", "abdomen", "abdomenlower", "t12", "l3", "l5", "chest", "torso", "spine2",
              "spine02", "t8", "lowerback"),
    "ShoulderCenter": ("neck", "neck1", "neck01", "neckbase", "lowerneck", "necklower"),
    "Head": ("head",),
    "ShoulderLeft": ("leftarm", "leftuparm", "leftupperarm", "leftuarm", "lefthumerus", "leftshldrbend", "leftshoulder"),
    "ElbowLeft": ("leftforearm", "leftlowarm", "leftlowerarm", "leftfarm", "leftforearmbend", "leftelbow"),
    "WristLeft": ("leftwrist", "lefthand"),
    "HandLeft": ("lefthand", "lefthandindex1", "lefthandmiddle1", "leftfingerbase", "leftfingers", "leftfinger2",
                 "leftfinger1", "lefthandend", "leftpalm"),
    "ShoulderRight": ("rightarm", "rightuparm", "rightupperarm", "rightuarm", "righthumerus", "rightshldrbend", "rightshoulder"),
    "ElbowRight": ("rightforearm", "rightlowarm", "rightlowerarm", "rightfarm", "rightforearmbend", "rightelbow"),
    "WristRight": ("rightwrist", "righthand"),
    "HandRight": ("righthand", "righthandindex1", "righthandmiddle1", "rightfingerbase", "rightfingers", "rightfinger2",
                  "rightfinger1", "righthandend", "rightpalm"),
    "HipLeft": ("leftupleg", "leftupperleg", "leftthigh", "leftthighbend", "leftfemur", "lefthip"),
    "KneeLeft": ("leftleg", "leftlowleg", "leftlowerleg", "leftshin", "leftcalf", "leftknee"),
    "AnkleLeft": ("leftankle", "leftfoot"),
    "FootLeft": ("leftfoot", "lefttoebase", "lefttoe", "lefttoe0", "lefttoes", "leftball"),
    "HipRight": ("rightupleg", "rightupperleg", "rightthigh", "rightthighbend", "rightfemur", "righthip"),
    "KneeRight": ("rightleg", "rightlowleg", "rightlowerleg", "rightshin", "rightcalf", "rightknee"),
    "AnkleRight": ("rightankle", "rightfoot"),
    "FootRight": ("rightfoot", "righttoebase", "righttoe", "righttoe0", "righttoes", "rightball"),
}

_SEP = " _-.:|"


def strip_namespace(name: str) -> str:
    """``"Beta:Hips"`` -> ``"Hips"``; ``"rig|grp|mixamorig1:Hips"`` -> ``"Hips"`` (Maya namespaces, DAG paths)."""
    tail = re.split(r"[:|]", name.strip())[-1].strip()
    return tail or name.strip()


def common_rig_prefix(names: tuple[str, ...]) -> str:
    """The prefix every joint name shares, cut at a word boundary, when it is a rig's prefix.

    ``Character1_Hips, Character1_Spine ...`` -> ``"Character1_"``; ``mixamorigHips,
    mixamorigSpine ...`` -> ``"mixamorig"``; ``Bip01, Bip01 Pelvis ...`` -> ``"Bip01"``.
    A shared first letter (``Hips, Head``) is no prefix: the cut must fall before a separator or
    before an upper-case letter that follows a lower-case letter or digit, in every name.
    """
    bare = [strip_namespace(n) for n in names]
    if len(bare) < 2:
        return ""
    p = len(os.path.commonprefix(bare))
    while p >= 2:
        pre = bare[0][:p]
        if all(_boundary(n, p) for n in bare) and any(len(n) > p for n in bare):
            return pre
        p -= 1
    return ""


def _boundary(name: str, p: int) -> bool:
    if p >= len(name):
        return True  # the root may be the prefix itself ("Bip01")
    if name[p - 1] in _SEP or name[p] in _SEP:
        return True
    return name[p].isupper() and (name[p - 1].islower() or name[p - 1].isdigit())


def canonical_name(name: str, prefix: str = "") -> str:
    """A joint name as the vocabulary spells it: ``"Bip01 L Thigh"`` -> ``"leftthigh"``.

    Namespace and rig ``prefix`` removed, the side (``Left``/``Right``, ``L``/``R`` before or
    after the name, with a separator or in camel case: ``LThigh``, ``Thigh_L``, ``thigh.l``)
    moved to the front as ``left``/``right``, then lower case without separators.
    """
    n = strip_namespace(name)
    if prefix and n.startswith(prefix) and len(n) > len(prefix):
        n = n[len(prefix):]
    n = n.strip(_SEP)
    side = ""
    m = (re.match(r"^(left|right)(?=[^a-z]|$)(.*)$", n, re.I) or re.match(r"^(left|right)(.*)$", n, re.I)
         or re.match(r"^([lr])[ _\-.](.*)$", n, re.I) or re.match(r"^([LRlr])([A-Z].*)$", n))
    if m:
        side, rest = m.group(1), m.group(2)
    else:
        m = re.match(r"^(.*?)[ _\-.]?(left|right)$", n, re.I) or re.match(r"^(.*?)[ _\-.]([lr])$", n, re.I)
        if m and m.group(1):
            rest, side = m.group(1), m.group(2)
        else:
            rest = n
    side = {"l": "left", "r": "right"}.get(side.lower(), side.lower())
    return side + re.sub(r"[ _\-.:|]", "", rest).lower()


def match_v1(names: tuple[str, ...]) -> tuple[int, ...]:
    """Index of each Kinect v1 joint in ``names`` (-1 where absent), found by name.

    First ``V1_VOCABULARY`` on canonical names (namespaces, rig prefixes, side conventions and
    case removed), then, for the joints still missing, the Kinect v1 name itself and the exact
    (case-insensitive) ``BVH_ALIASES``.  The vocabulary comes first because its order settles
    names that mean different joints in different rigs (``LeftShoulder`` is Mixamo's and Xsens'
    clavicle but CMU's shoulder).  No joint serves two Kinect v1 joints.  Wrists are matched
    before hands and ankles before feet, so that a rig with both gives each its own.
    """
    to_v1 = [-1] * len(KINECT_V1_NAMES)
    used: set[int] = set()
    prefix = common_rig_prefix(names)
    canon: dict[str, int] = {}
    for i, n in enumerate(names):
        canon.setdefault(canonical_name(n, prefix), i)
    order = sorted(range(len(KINECT_V1_NAMES)), key=lambda k: KINECT_V1_NAMES[k].startswith(("Hand", "Foot")))
    for k in order:
        for cand in V1_VOCABULARY[KINECT_V1_NAMES[k]]:
            i = canon.get(cand)
            if i is not None and i not in used:
                to_v1[k] = i
                used.add(i)
                break
    lower: dict[str, int] = {}
    for i, n in enumerate(names):
        lower.setdefault(n.lower(), i)
    for k in order:
        if to_v1[k] >= 0:
            continue
        v1 = KINECT_V1_NAMES[k]
        for cand in (v1, *BVH_ALIASES.get(v1, ())):
            i = lower.get(cand.lower())
            if i is not None and i not in used:
                to_v1[k] = i
                used.add(i)
                break
    return tuple(to_v1)


def describe_match(names: tuple[str, ...], to_v1: tuple[int, ...]) -> str:
    """``"HipCenter=Hips, Spine=Spine1, ...; missing: Head, ..."`` for messages and ``meta``."""
    found = [f"{v1}={names[i]}" for v1, i in zip(KINECT_V1_NAMES, to_v1) if i >= 0]
    missing = [v1 for v1, i in zip(KINECT_V1_NAMES, to_v1) if i < 0]
    return f"{', '.join(found) or 'none'}; missing: {', '.join(missing) or 'none'}"


def v1_index(joint_set: JointSet) -> tuple[np.ndarray, np.ndarray]:
    """Gather indices and presence mask that map a set onto the Kinect v1 layout.

    Returns
    -------
    index : ndarray of shape (20,), int64
        Index into the set's joints for each Kinect v1 joint (0 where absent).
    present : ndarray of shape (20,), bool
        Whether the Kinect v1 joint exists in the set.
    """
    to = np.asarray(joint_set.to_v1, dtype=np.int64)
    present = to >= 0
    return np.where(present, to, 0), present
