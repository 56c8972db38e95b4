"""BVH files from several exporters: positions against an independent forward kinematics,
units and up axes inferred, joint names matched through namespaces and vocabularies.

Real files: ``data/`` (sources and licences in data/README.md) and ../shared/datasets/bvh.
Each quirk of issue 18 is a small case made by editing one of them (names, joints dropped).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kinegraph.motion.io import ReaderError, load_motion, load_motions_bytes
from kgtest import DATASETS

DATA = Path(__file__).parent / "data"
# file -> (unit, up axis) a person would say the file is in
LOCAL = {
    "biovision_example.bvh": ("inch", "y"),
    "bvhpython_mixamo_freebvh.bvh": ("cm", "y"),
    "bvhpython_mocapbank.bvh": ("cm", "y"),
    "video2bvh_cxk_zup_mm.bvh": ("mm", "z"),
}
SHARED = {
    "cmu/131_01.bvh": ("cmu", "y"),
    "cmu/131_03.bvh": ("cmu", "y"),
    "bandai_namco/dataset-1_walk_normal_001.bvh": ("cm", "y"),
    "bandai_namco/dataset-1_walk_active_001.bvh": ("cm", "y"),
}
METRES = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254, "cmu": 0.0254 / 0.45}


def all_files():
    out = [pytest.param(DATA / f, *v, id=f) for f, v in LOCAL.items()]
    out += [pytest.param(DATASETS / "bvh" / f, *v, id=f) for f, v in SHARED.items()]
    return out


def path_of(p: Path) -> Path:
    if not p.exists():
        from kgtest import dataset_path

        return dataset_path(*p.relative_to(DATASETS).parts)
    return p


# --------------------------------------------------------------- an independent forward kinematics


def reference_positions(text: str) -> tuple[list[str], np.ndarray]:
    """Joint names and world positions (F, J, 3) in file units, with scipy rotations.

    A separate reading of the format: a regex tokenizer over the hierarchy, each joint's
    rotation ``Rotation.from_euler`` of its rotation channels in the listed order (upper-case
    axes = intrinsic, as BVH means), its translation the position channels where it has them.
    """
    head, motion = re.split(r"^\s*MOTION\s*$", text, maxsplit=1, flags=re.M)
    names, parents, offsets, channels = [], [], [], []
    stack: list[int] = []
    end_site = 0
    for ln in head.splitlines():
        w = ln.split()
        if not w:
            continue
        if w[0] in ("ROOT", "JOINT"):
            names.append(" ".join(w[1:]))
            parents.append(stack[-1] if stack else -1)
            offsets.append(np.zeros(3))
            channels.append([])
        elif w[0] == "End":
            end_site = 1
        elif w[0] == "{":
            stack.append(-1 if end_site == 1 else len(names) - 1)
            end_site = 2 if end_site == 1 else 0
        elif w[0] == "}":
            stack.pop()
        elif w[0] == "OFFSET" and stack and stack[-1] >= 0:
            offsets[stack[-1]] = np.array([float(x) for x in w[1:4]])
        elif w[0] == "CHANNELS":
            channels[stack[-1]] = w[2:]
    body = [ln for ln in motion.splitlines() if ln.strip()]
    frames = np.array([[float(x) for x in ln.split()] for ln in body[2:]])
    F, J = len(frames), len(names)
    pos = np.zeros((F, J, 3))
    for f in range(F):
        col, rots = 0, []
        for j in range(J):
            t = offsets[j].copy()
            axes, angles = "", []
            for ch in channels[j]:
                v = frames[f, col]
                col += 1
                if ch.endswith("position"):
                    t["XYZ".index(ch[0])] = v
                else:
                    axes += ch[0]
                    angles.append(v)
            local = Rotation.from_euler(axes, angles, degrees=True) if axes else Rotation.identity()
            p = parents[j]
            if p < 0:
                rots.append(local)
                pos[f, j] = t
            else:
                rots.append(rots[p] * local)
                pos[f, j] = pos[f, p] + rots[p].apply(t)
    return names, pos


UP_TO_Y = {"y": Rotation.identity(), "z": Rotation.from_euler("x", -90, degrees=True)}


@pytest.mark.parametrize("path,unit,up", all_files())
def test_positions_agree_with_scipy_forward_kinematics_to_1e_5_m(path, unit, up):
    path = path_of(path)
    m = load_motion(path)
    names, ref = reference_positions(path.read_text())
    assert list(m.joint_names) == names
    expect = UP_TO_Y[up].apply((ref * METRES[unit]).reshape(-1, 3)).reshape(ref.shape)
    err = float(np.abs(m.joints - expect).max())
    print(f"\n{path.name}: {m.n_frames} frames x {m.n_joints} joints, worst difference {err:.2e} m")
    assert err < 1e-5


@pytest.mark.parametrize("path,unit,up", all_files())
def test_unit_and_up_axis_inferred_and_figure_adult_upright(path, unit, up):
    m = load_motion(path_of(path))
    assert (m.meta["unit"], m.meta["up_axis"]) == (unit, up)
    ui, vi = m.meta["unit_inference"], m.meta["up_inference"]
    assert ui["by"] == "skeleton" and not ui["ambiguous"] and len(ui["measures"]) >= 4
    assert vi["by"] == "skeleton" and vi["dominance"] >= 0.8
    v1 = m.to_kinect_v1().joints
    top = 3 if m.joint_set_obj.to_v1[3] >= 0 else 2  # head, or the neck where there is no head
    assert np.median(v1[:, top, 1] - v1[:, 0, 1]) > 0.25  # y up: head (neck) above the hips
    legs = [k for k in (14, 18) if m.joint_set_obj.to_v1[k] >= 0]
    assert np.median(v1[:, 0, 1] - v1[:, legs, 1].mean(axis=1)) > 0.5  # hips above the ankles
    tall = float(np.median(np.ptp(m.joints[..., 1], axis=1)))
    print(f"\n{Path(path).name}: {unit}, {up} up, {tall:.2f} m tall, margin {ui['margin']}, dominance {vi['dominance']}")
    assert 1.2 <= tall <= 2.1 and m.meta["height_m"] == pytest.approx(tall, abs=1e-3)


# --------------------------------------------------------------- issue 18's quirks, one case each


def bio() -> str:
    return (DATA / "biovision_example.bvh").read_text()


def mixamo() -> str:
    return (DATA / "bvhpython_mixamo_freebvh.bvh").read_text()


def drop_joint(text: str, name: str) -> str:
    """Remove a leaf joint (with its End Site) and its channels from every frame."""
    lines = text.splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.split()[:2] == ["JOINT", name])
    depth, k = 0, i + 1
    while True:
        depth += lines[k].count("{") - lines[k].count("}")
        k += 1
        if depth == 0:
            break
    before = "\n".join(lines[:i])
    col = sum(int(ln.split()[1]) for ln in before.splitlines() if ln.strip().startswith("CHANNELS"))
    n = int(next(ln for ln in lines[i:k] if ln.strip().startswith("CHANNELS")).split()[1])
    out = lines[:i] + lines[k:]
    start = next(j for j, ln in enumerate(out) if ln.strip().startswith("Frame Time")) + 1
    for j in range(start, len(out)):
        v = out[j].split()
        if v:
            out[j] = " ".join(v[:col] + v[col + n:])
    return "\n".join(out) + "\n"


def test_biovision_low_leg_knees_read_in_inches():
    m = load_motions_bytes(bio().encode(), "Example1.bvh")[0]
    picks = m.meta["joint_match"]
    assert "KneeLeft=LeftLowLeg" in picks and "KneeRight=RightLowLeg" in picks and "ElbowLeft=LeftLowArm" in picks
    assert m.meta["unit"] == "inch"


@pytest.mark.parametrize("missing", ["Head", "Neck"])
def test_a_skeleton_without_head_or_neck_still_gets_its_unit(missing):
    text = drop_joint(mixamo(), "mixamorig:HeadTop_End")
    text = drop_joint(text, "mixamorig:LeftEye")
    text = drop_joint(text, "mixamorig:RightEye")
    text = drop_joint(text, "mixamorig:Head")
    if missing == "Neck":  # a neck without a head is a leaf; drop it too, then keep a Head elsewhere
        text = drop_joint(text, "mixamorig:Neck").replace("mixamorig:Spine2", "mixamorig:Head")
    full = load_motions_bytes(mixamo().encode(), "full.bvh")[0]
    m = load_motions_bytes(text.encode(), "cut.bvh")[0]
    assert m.meta["unit"] == "cm" and m.meta["up_axis"] == "y"
    for name in ("mixamorig:Hips", "mixamorig:LeftFoot", "mixamorig:RightHand"):
        a, b = full.joint_names.index(name), m.joint_names.index(name)
        np.testing.assert_allclose(m.joints[:, b], full.joints[:, a], atol=1e-6)


def test_z_up_millimetres_without_head_lies_upright():
    text = (DATA / "video2bvh_cxk_zup_mm.bvh").read_text()
    assert " Head" not in text
    m = load_motions_bytes(text.encode(), "cxk.bvh")[0]
    assert (m.meta["unit"], m.meta["up_axis"]) == ("mm", "z")
    v1 = m.to_kinect_v1().joints
    ext = np.ptp(v1.reshape(-1, 3), axis=0)
    assert ext[1] > 1.2 and ext[1] > 2 * ext[2]  # tall along y, thin along z (it lay along z before)
    given = load_motions_bytes(text.encode(), "cxk.bvh", unit_scale="mm", up="z")[0]
    np.testing.assert_array_equal(given.joints, m.joints)
    assert given.meta["unit_inference"] == {"by": "option unit_scale"} and given.meta["up_inference"] == {"by": "option up"}


@pytest.mark.parametrize("prefix", ["Beta:", "mixamorig1:", "Character1_", "mixamorig", "rig|Armature|Beta:", ""])
def test_namespaces_and_rig_prefixes(prefix):
    text = mixamo().replace("mixamorig:", prefix)
    m = load_motions_bytes(text.encode(), "ns.bvh")[0]
    ref = load_motions_bytes(mixamo().encode(), "mixamo.bvh")[0]
    np.testing.assert_array_equal(m.to_kinect_v1().joints, ref.to_kinect_v1().joints)
    assert m.meta["joint_match"].endswith("missing: none")


def test_case_does_not_matter():
    text = re.sub(r"((?:ROOT|JOINT) )(\S+)", lambda g: g.group(1) + g.group(2).upper(), mixamo())
    m = load_motions_bytes(text.encode(), "upper.bvh")[0]
    assert "MIXAMORIG:LEFTUPLEG" in m.joint_names and m.meta["joint_match"].endswith("missing: none")


BIPED = {"Hips": "Bip01 Pelvis", "Chest": "Bip01 Spine", "Neck": "Bip01 Neck", "Head": "Bip01 Head",
         "LeftCollar": "Bip01 L Clavicle", "LeftUpArm": "Bip01 L UpperArm", "LeftLowArm": "Bip01 L Forearm",
         "LeftHand": "Bip01 L Hand", "RightCollar": "Bip01 R Clavicle", "RightUpArm": "Bip01 R UpperArm",
         "RightLowArm": "Bip01 R Forearm", "RightHand": "Bip01 R Hand", "LeftUpLeg": "Bip01 L Thigh",
         "LeftLowLeg": "Bip01 L Calf", "LeftFoot": "Bip01 L Foot", "RightUpLeg": "Bip01 R Thigh",
         "RightLowLeg": "Bip01 R Calf", "RightFoot": "Bip01 R Foot"}
XSENS = {"Hips": "Pelvis", "Chest": "T8", "LeftCollar": "LeftShoulder", "LeftUpArm": "LeftUpperArm",
         "LeftLowArm": "LeftForeArm", "RightCollar": "RightShoulder", "RightUpArm": "RightUpperArm",
         "RightLowArm": "RightForeArm", "LeftUpLeg": "LeftUpperLeg", "LeftLowLeg": "LeftLowerLeg",
         "RightUpLeg": "RightUpperLeg", "RightLowLeg": "RightLowerLeg"}
OPTITRACK = {"Hips": "Hip", "Chest": "Ab", "LeftCollar": "LShoulder", "LeftUpArm": "LUArm", "LeftLowArm": "LFArm",
             "LeftHand": "LHand", "RightCollar": "RShoulder", "RightUpArm": "RUArm", "RightLowArm": "RFArm",
             "RightHand": "RHand", "LeftUpLeg": "LThigh", "LeftLowLeg": "LShin", "LeftFoot": "LFoot",
             "RightUpLeg": "RThigh", "RightLowLeg": "RShin", "RightFoot": "RFoot"}
ROKOKO = {"LeftCollar": "LeftShoulder", "LeftUpArm": "LeftArm", "LeftLowArm": "LeftForeArm", "RightCollar": "RightShoulder",
          "RightUpArm": "RightArm", "RightLowArm": "RightForeArm", "LeftUpLeg": "LeftThigh", "LeftLowLeg": "LeftShin",
          "RightUpLeg": "RightThigh", "RightLowLeg": "RightShin", "Chest": "Spine1"}
BLENDER = {"Hips": "hips", "Chest": "spine", "Neck": "neck", "Head": "head", "LeftCollar": "shoulder.L",
           "LeftUpArm": "upper_arm.L", "LeftLowArm": "forearm.L", "LeftHand": "hand.L", "RightCollar": "shoulder.R",
           "RightUpArm": "upper_arm.R", "RightLowArm": "forearm.R", "RightHand": "hand.R", "LeftUpLeg": "thigh.L",
           "LeftLowLeg": "shin.L", "LeftFoot": "foot.L", "RightUpLeg": "thigh.R", "RightLowLeg": "shin.R", "RightFoot": "foot.R"}


UNREAL = {"Hips": "pelvis", "Chest": "spine_01", "Neck": "neck_01", "Head": "head", "LeftCollar": "clavicle_l",
          "LeftUpArm": "upperarm_l", "LeftLowArm": "lowerarm_l", "LeftHand": "hand_l", "RightCollar": "clavicle_r",
          "RightUpArm": "upperarm_r", "RightLowArm": "lowerarm_r", "RightHand": "hand_r", "LeftUpLeg": "thigh_l",
          "LeftLowLeg": "calf_l", "LeftFoot": "foot_l", "RightUpLeg": "thigh_r", "RightLowLeg": "calf_r", "RightFoot": "foot_r"}
DAZ = {"Hips": "hip", "Chest": "abdomenLower", "Neck": "neckLower", "Head": "head", "LeftCollar": "lCollar",
       "LeftUpArm": "lShldrBend", "LeftLowArm": "lForearmBend", "LeftHand": "lHand", "RightCollar": "rCollar",
       "RightUpArm": "rShldrBend", "RightLowArm": "rForearmBend", "RightHand": "rHand", "LeftUpLeg": "lThighBend",
       "LeftLowLeg": "lShin", "LeftFoot": "lFoot", "RightUpLeg": "rThighBend", "RightLowLeg": "rShin", "RightFoot": "rFoot"}


@pytest.mark.parametrize("vocabulary", [BIPED, XSENS, OPTITRACK, ROKOKO, BLENDER, UNREAL, DAZ],
                         ids=["biped", "xsens", "optitrack", "rokoko", "blender", "unreal", "daz"])
def test_exporter_vocabularies_map_to_the_same_kinect_joints(vocabulary):
    text = bio()
    for old, new in vocabulary.items():
        text = re.sub(rf"((?:ROOT|JOINT) ){old}\s*$", rf"\g<1>{new}", text, flags=re.M)
    ref = load_motions_bytes(bio().encode(), "bio.bvh")[0]
    m = load_motions_bytes(text.encode(), "renamed.bvh")[0]
    assert set(vocabulary.values()) <= set(m.joint_names)
    np.testing.assert_array_equal(m.joint_set_obj.to_v1, ref.joint_set_obj.to_v1)
    np.testing.assert_allclose(m.to_kinect_v1().joints, ref.to_kinect_v1().joints, atol=1e-7)


def test_too_few_joints_recognised_lists_what_was():
    text = bio()
    for old in ("LeftUpArm", "LeftLowArm", "RightUpArm", "RightLowArm", "LeftUpLeg", "LeftLowLeg", "RightUpLeg"):
        text = re.sub(rf"(JOINT ){old}\s*$", rf"\g<1>bone_{old[::-1]}", text, flags=re.M)
    with pytest.raises(ReaderError, match=r"only 9 of the 20 Kinect v1 joints are recognised \(at least 10 .*"
                                          r"recognised HipCenter=Hips, Spine=Chest, .*KneeRight=RightLowLeg.*; missing: .*ShoulderLeft"):
        load_motions_bytes(text.encode(), "odd.bvh")


def test_nothing_measurable_is_refused_naming_the_option_and_where():
    text = re.sub(r"OFFSET\s+[-\d.]+\s+[-\d.]+\s+[-\d.]+", "OFFSET 0 0 0", bio())
    head, frames = text.split("Frame Time: 0.033333\n")
    zero = " ".join(["0"] * 57)
    text = head + "Frame Time: 0.033333\n" + zero + "\n" + zero + "\n"
    with pytest.raises(ReaderError, match=r"cannot tell the length unit.*set unit_scale \(command line: --read unit_scale=cm; "
                                          r"API: POST /motions\?unit_scale=cm; editor: the upload options\)"):
        load_motions_bytes(text.encode(), "flat.bvh")
    m = load_motions_bytes(text.encode(), "flat.bvh", unit_scale="cm")[0]  # the fix the message names works
    assert m.meta["unit_scale"] == 0.01


@pytest.mark.parametrize("opts,message", [
    ({"unit_scale": "furlong"}, "unit_scale: 'furlong' is neither a unit"),
    ({"unit_scale": "-1"}, "unit_scale: must be a positive number"),
    ({"unit_scale": 0}, "unit_scale: must be a positive number"),
    ({"up": "w"}, "up: 'w' is not an axis; use one of auto, y, z, x, -y, -z, -x"),
])
def test_bad_option_values_name_the_option(opts, message):
    with pytest.raises(ValueError, match=message):
        load_motions_bytes(bio().encode(), "x.bvh", **opts)


def test_rest_pose_and_animation_disagreeing_is_unclear_and_taken_as_y_up():
    """The rest pose stands along y; the whole take lies along z (root turned 90° about x, every
    other joint at rest): the votes tie, the file is taken as BVH's y up and says so; ``up``
    turns it."""
    lines = bio().splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("Frame Time")) + 1
    for i in (k, k + 1):
        lines[i] = " ".join(["0.0", "10.0", "0.0", "0.0", "90.0", "0.0"] + ["0.0"] * 51)  # lying on the back
    text = ("\n".join(lines) + "\n").encode()
    m = load_motions_bytes(text, "lying.bvh")[0]
    assert m.meta["up_axis"] == "y" and "unclear" in m.meta["up_inference"]["by"]
    v1 = m.to_kinect_v1().joints
    assert v1[0, 3, 2] - v1[0, 0, 2] > 0.4  # the head lies along z
    turned = load_motions_bytes(text, "lying.bvh", up="z")[0].to_kinect_v1().joints
    assert turned[0, 3, 1] - turned[0, 0, 1] > 0.4
