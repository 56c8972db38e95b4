"""``kinegraph export GRAPH_DIR --format FMT --out PATH``: a built graph into another tool's format.

    kinegraph export build/ --format bvh --out p06.bvh --motion m1
    kinegraph export build/ --format glb --out graph.glb            # + graph.statemachine.json
    kinegraph export build/ --format mp4 --out tour.mp4 --route m1,m2,m3
    kinegraph export build/ --format ply --out frames.zip --route m2 --recordings a.npz b.npz

Formats, coordinates and the state-machine JSON: backend/docs/exports.md.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from kinegraph.commands import CLIError

HELP = "export a built graph (GRAPH_DIR of `kinegraph build`) as BVH, glTF/GLB, PLY frames, MP4, GIF or WebP"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from kinegraph.export import FORMATS

    p.add_argument("graph_dir", metavar="GRAPH_DIR", help="a folder written by `kinegraph build --out`")
    p.add_argument("--format", required=True, choices=list(FORMATS), help="; ".join(f"{k}: {v}" for k, v in FORMATS.items()))
    p.add_argument("--out", required=True, metavar="PATH", help="file to write (ply: a folder, or a .zip)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--motion", metavar="ID", help="one motion as stored (e.g. m1)")
    g.add_argument("--route", metavar="ID,ID,...",
                   help="a tour through these motions as the player plays it (one id: a pass of its spliced loop); "
                        "default: a tour through every motion")
    p.add_argument("--recordings", nargs="+", metavar="FILE", default=[],
                   help="the recordings the graph was built from, in the same order, to export their captured "
                        "clouds (ply, and the videos' cloud view); the graph folder holds only the spliced clouds")
    p.add_argument("--size", default=None, metavar="WxH", help="video frame size (default 640x480)")
    p.add_argument("--fps", type=float, default=None, help="video frame rate (default: the graph's)")
    p.add_argument("--draw", choices=("auto", "cloud", "body"), default="auto",
                   help="video: draw the point cloud or the skinned body (auto: the cloud where every frame has one)")


def attach_recordings(result, files: list[str]):
    """The result with its motions' captured clouds re-attached from the recordings it was built from."""
    from kinegraph.export.clip import with_captured_clouds
    from kinegraph.motion.io import load_motions

    motions = []
    for f in files:
        if not Path(f).exists():
            raise CLIError(f"{f}: no such file")
        motions += load_motions(f)
    if len(motions) != len(result.motions):
        raise CLIError(f"--recordings hold {len(motions)} motions but the graph has {len(result.motions)}; "
                       "give the files of the build, in the same order")
    result, notes = with_captured_clouds(result, motions)
    for n in notes:
        print(f"  note: {n}")
    return result


def video_options(args: argparse.Namespace) -> dict:
    opts: dict = {"draw": args.draw}
    if args.size:
        w, x, h = args.size.lower().partition("x")
        if not x or not w.isdigit() or not h.isdigit():
            raise CLIError(f"--size {args.size!r}: expected WxH, e.g. 640x480")
        opts["size"] = (int(w), int(h))
    if args.fps is not None:
        opts["fps"] = args.fps
    return opts


def run(args: argparse.Namespace) -> int:
    from kinegraph.export import export_result
    from kinegraph.motion.io.result_store import GRAPH_FILE
    from kinegraph.motion.result import GraphResult

    d = Path(args.graph_dir)
    if not (d / GRAPH_FILE).is_file():
        raise CLIError(f"{d}: no graph.json here; give a folder written by `kinegraph build --out`")
    result = GraphResult.load(d)
    if args.recordings:
        result = attach_recordings(result, args.recordings)
    route = None
    if args.route is not None:
        route = [r.strip() for r in args.route.split(",") if r.strip()]
        if not route:
            raise CLIError("--route is empty; give motion ids, e.g. --route m1,m2")
    t0 = time.perf_counter()
    opts = video_options(args) if args.format in ("mp4", "gif", "webp") else None
    rep = export_result(result, args.format, args.out, motion=args.motion, route=route, options=opts)
    dt = time.perf_counter() - t0
    print(f"wrote {', '.join(rep['files'])}: {rep.get('frames', 0)} frames ({rep.get('clip', '')}) in {dt:.1f} s")
    err = rep.get("position_error_m")
    if err and err.get("median") is not None:
        print(f"  skeleton position error against the joints it came from: median {100 * err['median']:.2f} cm, "
              f"p95 {100 * err['p95']:.2f} cm, max {100 * err['max']:.2f} cm over {err['count']} joint positions")
    for k in ("clips", "points", "duration_s"):
        if k in rep:
            v = rep[k]
            print(f"  {k}: {len(v) if isinstance(v, list) else v}")
    return 0
