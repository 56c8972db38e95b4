"""Build the session-20 workload (issue 16) and write its viewer package, for the viewer benchmark.

Usage: python make_session20.py OUT_DIR [--quick]

The build (about ten minutes on 2 cores) is the streamed build of ``kinegraph bench session-20``;
its package is kept under the workload cache (``$KINEGRAPH_CACHE``, keyed by the workload's cache
folder and the encoder's source) and copied from there on later runs. Prints one JSON line:
motion ids, package bytes, build and encoding seconds (0 when copied).
"""

from __future__ import annotations

import argparse
import hashlib
import inspect
import json
import shutil
import time
from pathlib import Path


def main() -> None:
    import kinegraph.motion.io.viewer_package as vp
    from kinegraph.motion.params import preset
    from kinegraph.motion.pipeline import build_graph
    from kinegraph.motion.io.workload_cache import default_cache_dir
    from kinegraph.motion.synth.workloads import session20

    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--quick", action="store_true", help="6 motions x 300 frames x 5,000 points")
    args = ap.parse_args()
    motions = session20(frames=300, motions=6, points_per_frame=5000) if args.quick else session20()
    key = hashlib.sha256(json.dumps({"quick": args.quick, "encoder": inspect.getsource(vp),
                                     "motions": [(m.name, m.n_frames, len(m.points)) for m in motions],
                                     "preset": repr(preset("default"))}, sort_keys=True).encode()).hexdigest()[:16]
    cached = default_cache_dir() / f"session20-package-{key}"
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    build_s = encode_s = 0.0
    if not (cached / "done.json").is_file():
        t0 = time.perf_counter()
        result = build_graph(motions, preset("default"))
        build_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        files = vp.encode_package(result, names=[m.name for m in result.motions])
        encode_s = time.perf_counter() - t0
        tmp = cached.with_name(cached.name + ".part")
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
        for name, data in files.items():
            (tmp / name).write_bytes(data)
        (tmp / "done.json").write_text(json.dumps({"build_s": build_s, "encode_s": encode_s}))
        shutil.rmtree(cached, ignore_errors=True)
        tmp.rename(cached)
    size = 0
    for f in cached.iterdir():
        if f.name != "done.json":
            shutil.copyfile(f, out / f.name)
            size += f.stat().st_size
    man = json.loads((out / "manifest.json").read_text())
    print(json.dumps({
        "workload": "session-20 (quick)" if args.quick else "session-20",
        "motions": [m["id"] for m in man["motions"]],
        "package_bytes": size,
        "blocks": len(man["blocks"]),
        "build_s": round(build_s, 1),
        "encode_s": round(encode_s, 1),
    }))


if __name__ == "__main__":
    main()
