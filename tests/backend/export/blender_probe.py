"""Run inside Blender (``blender -b --factory-startup --python blender_probe.py -- KIND FILE OUT``):
import a BVH or a GLB with Blender's own importers and write what Blender sees as JSON to OUT.

Blender 3.4's BVH importer opens files with mode 'rU', which Python 3.11 refuses; ``open`` is
wrapped to drop the 'U' (it has meant nothing since Python 3). Its glTF importer uses ``np.bool``,
which Debian's numpy 1.24 no longer has (numpy 2 has it again); the alias is put back.
"""

import builtins
import json
import sys

import bpy
import numpy

if not hasattr(numpy, "bool"):
    numpy.bool = numpy.bool_

_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    if isinstance(mode, str) and "U" in mode:
        mode = mode.replace("U", "") or "r"
    return _open(file, mode, *args, **kwargs)


builtins.open = _open_without_u

kind, path, out = sys.argv[sys.argv.index("--") + 1:][:3]
for ob in list(bpy.data.objects):
    bpy.data.objects.remove(ob, do_unlink=True)
if kind == "bvh":
    bpy.ops.import_anim.bvh(filepath=path, update_scene_fps=True, update_scene_duration=True)
else:
    bpy.ops.import_scene.gltf(filepath=path)
arms = [o for o in bpy.data.objects if o.type == "ARMATURE"]
meshes = [o for o in bpy.data.objects if o.type == "MESH"]
info = {
    "armatures": len(arms),
    "bones": [b.name for b in arms[0].data.bones] if arms else [],
    "actions": sorted(a.name for a in bpy.data.actions),
    "action_frames": {a.name: [float(a.frame_range[0]), float(a.frame_range[1])] for a in bpy.data.actions},
    "scene_frames": [bpy.context.scene.frame_start, bpy.context.scene.frame_end],
    "fps": bpy.context.scene.render.fps / bpy.context.scene.render.fps_base,
    "meshes": [{"name": m.name, "vertices": len(m.data.vertices), "groups": len(m.vertex_groups),
                "skinned": any(md.type == "ARMATURE" for md in m.modifiers)} for m in meshes],
}
if arms and kind == "bvh":  # pose positions of two bones at two frames: the motion really moves them
    arm = arms[0]
    pos = {}
    for f in (info["scene_frames"][0], (info["scene_frames"][0] + info["scene_frames"][1]) // 2):
        bpy.context.scene.frame_set(f)
        pos[str(f)] = {b: list(arm.matrix_world @ arm.pose.bones[b].head) for b in ("HandLeft", "HipCenter")}
    info["pose_heads"] = pos
with _open(out, "w") as fh:
    json.dump(info, fh)
