"""``kinegraph render``: give skeleton motions Kinect-like clouds, or write a generated workload.

    kinegraph render take.csv -o take.npz --points 20000 --corrupt 0.1
    kinegraph render --workload paper-4 -o paper4/          # four .npz files

Clouds come from the synthetic actor (``kinegraph.motion.synth.actor``); see backend/docs/actor.md.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from kinegraph.commands import CLIError

HELP = "render Kinect-like point clouds for skeleton motions (or write the paper-4 / demo workload) as .npz"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("inputs", nargs="*", metavar="MOTION", help="motion files (any format kinegraph reads)")
    p.add_argument("-o", "--out", required=True, metavar="PATH",
                   help="output .npz for one motion, else a folder (created) for one .npz per motion")
    p.add_argument("--workload", choices=("paper-4", "demo"), help="write a generated workload instead of reading MOTIONs")
    p.add_argument("--points", type=int, default=None, metavar="N", help="at most N points per frame (default: all visible)")
    p.add_argument("--corrupt", type=float, default=0.0, metavar="SHARE",
                   help="corrupt this share of sensor skeletons, the cloud showing the true body (default 0)")
    p.add_argument("--mode", default="640x480", choices=("640x480", "320x240"), help="Kinect v1 depth mode")
    p.add_argument("--seed", type=int, default=0, help="seed of noise, holes, downsampling and corruption")
    p.add_argument("--frames", type=int, default=900, help="frames per motion of --workload paper-4")
    p.add_argument("--read", action="append", default=[], metavar="NAME=VALUE",
                   help="a reader option for every MOTION, as for `kinegraph build` (e.g. unit_scale=cm, up=z, body=all)")


def _outputs(out: Path, names: list[str]) -> list[Path]:
    if len(names) == 1 and out.suffix == ".npz":
        return [out]
    if out.suffix == ".npz":
        raise CLIError(f"{len(names)} motions cannot go into one file {out}; give a folder for -o")
    out.mkdir(parents=True, exist_ok=True)
    seen: dict[str, int] = {}
    paths = []
    for n in names:
        stem = "".join(c if c.isalnum() or c in "-_" else "_" for c in n) or "motion"
        seen[stem] = seen.get(stem, 0) + 1
        paths.append(out / (f"{stem}.npz" if seen[stem] == 1 else f"{stem}-{seen[stem]}.npz"))
    return paths


def run(args: argparse.Namespace) -> int:
    from kinegraph.motion.synth.actor import render_motion, stage_before_camera
    from kinegraph.motion.synth.corruption import corrupt_skeletons
    from kinegraph.motion.camera import DepthCamera
    from kinegraph.motion.io import load_motions, save_npz

    if args.points is not None and args.points < 1:
        raise CLIError(f"--points must be at least 1, got {args.points}")
    if not 0.0 <= args.corrupt <= 1.0:
        raise CLIError(f"--corrupt must be a share in [0, 1], got {args.corrupt}")
    t0 = time.perf_counter()
    if args.workload:
        if args.inputs:
            raise CLIError("give either MOTION files or --workload, not both")
        from kinegraph.motion.synth import workloads

        if args.workload == "paper-4":
            motions = workloads.paper4(seed=args.seed, points_per_frame=args.points or 20_000, frames=args.frames)
        else:
            motions = workloads.demo_motions_with_clouds(seed=args.seed, points_per_frame=args.points or 5_000)
    else:
        if not args.inputs:
            raise CLIError("no MOTION files given (or use --workload paper-4|demo)")
        cam = DepthCamera.kinect_v1(args.mode)
        motions = []
        from kinegraph.commands.build import reader_options

        opts = reader_options(args.read)
        for path in args.inputs:
            try:
                read = load_motions(path, **opts)
            except TypeError as exc:  # an option this file's format does not take
                raise CLIError(f"{path}: {exc} (--read applies to every MOTION)") from None
            for m in read:
                if m.sensor == "mocap":  # world space (floor at y = 0, around z = 0): put it where a Kinect sees it
                    m = stage_before_camera(m)
                m = render_motion(m.to_kinect_v1(), camera=cam, points_per_frame=args.points, seed=args.seed)
                if args.corrupt > 0:
                    m, _, _ = corrupt_skeletons(m, args.corrupt, seed=args.seed)
                motions.append(m)
    paths = _outputs(Path(args.out), [m.name for m in motions])
    for m, p in zip(motions, paths):
        save_npz(m, p)
        frames = max(m.n_frames, 1)
        print(f"{p}: {m.n_frames} frames, {len(m.points)} points ({len(m.points) / frames:.0f} per frame), "
              f"{len(m.meta.get('corruption', {}).get('frames', []))} corrupted skeletons")
    print(f"rendered {sum(m.n_frames for m in motions)} frames in {time.perf_counter() - t0:.1f} s")
    return 0
