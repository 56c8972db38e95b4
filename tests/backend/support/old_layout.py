"""Stored results of the earlier layout, made in code: what ``GraphResult.save`` wrote before
issue 11 (graph.json beside splices.npz, skeletons.npz and, with clouds, spliced_clouds.npz) and
the server's version folders of then (graph.json at the top, the result under result/). The
writer is the old ``GraphResult.save`` body, so tests can check that such folders still load."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from kinegraph.motion.io.graph_json import graph_document


def old_document(result) -> dict:
    """graph.json as the old ``to_json`` wrote it (its arrays in splices.npz and spliced_clouds.npz)."""
    doc = graph_document(result, "splices.npz")
    if doc.get("clouds", {}).get("file"):
        doc["clouds"]["file"] = "spliced_clouds.npz"
    return doc


def save_old_layout(result, d: Path) -> Path:
    """Write ``result`` into ``d`` as the old ``GraphResult.save`` did; returns graph.json's path."""
    d.mkdir(parents=True, exist_ok=True)
    sps = result.splices()
    J = result.motions[0].n_joints if result.motions else 20
    offsets = np.concatenate(([0], np.cumsum([2 * int(s.n) for s in sps]))).astype(np.int64)
    joints = np.concatenate([s.joints for s in sps]) if sps else np.zeros((0, J, 3), np.float32)
    repl = np.concatenate([s.replaced for s in sps]) if sps else np.zeros((0, 2), np.int64)
    np.savez_compressed(d / "splices.npz", joints=joints.astype(np.float32).reshape(-1, J, 3), motion=repl[:, 0].astype(np.int64),
                        frame=repl[:, 1].astype(np.int64), offsets=offsets)
    arrays = {"joint_masks": result.joint_masks}
    for i, m in enumerate(result.motions):
        arrays[f"joints_{i}"] = m.joints
        arrays[f"valid_{i}"] = m.valid
        arrays[f"conf_{i}"] = m.joint_conf
        arrays[f"timestamps_{i}"] = m.timestamps_us
        arrays[f"candidate_{i}"] = result.candidates[i]
    np.savez_compressed(d / "skeletons.npz", **arrays)
    clouds = {}
    for k, c in enumerate(result.spliced_clouds):
        if c is not None:
            clouds[f"points_{k}"], clouds[f"offsets_{k}"] = c.points, c.offsets
            if c.colors is not None:
                clouds[f"colors_{k}"] = c.colors
    if clouds:
        np.savez_compressed(d / "spliced_clouds.npz", **clouds)
    (d / "graph.json").write_text(json.dumps(old_document(result), indent=1, allow_nan=False))
    return d / "graph.json"


def save_old_version(result, version_dir: Path) -> None:
    """A server version folder of then: graph.json (compact) at the top and the result under result/."""
    save_old_layout(result, version_dir / "result")
    (version_dir / "graph.json").write_text(json.dumps(old_document(result), allow_nan=False, separators=(",", ":")))
