"""``kinegraph demo [--data DIR]``: build the graph of the synthetic demo motions."""

from __future__ import annotations

import argparse
from pathlib import Path

from kinegraph.commands.build import format_summary, make_params
from kinegraph.motion.params import PRESETS

HELP = "build the motion graph of the built-in synthetic demo motions into DIR"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", default="data", metavar="DIR", help="folder to write into (default: data); the graph goes to DIR/demo-graph")
    p.add_argument("--preset", default="default", choices=sorted(PRESETS), help="parameter preset (default: default)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="override a parameter (repeatable)")
    p.add_argument("--seed", type=int, default=0, help="seed of the synthetic demo motions")


def build_demo(data_dir: str | Path, *, preset: str = "default", overrides: list[str] | None = None, seed: int = 0):
    """Build and save the demo graph into ``data_dir/demo-graph``; returns the GraphResult."""
    from kinegraph.motion.pipeline import build_graph
    from kinegraph.motion.synth.synthetic import demo_motions

    params = make_params(preset, overrides or [], None)
    result = build_graph(demo_motions(seed), params)
    result.save(Path(data_dir) / "demo-graph")
    return result


def run(args: argparse.Namespace) -> int:
    result = build_demo(args.data, preset=args.preset, overrides=args.param, seed=args.seed)
    print(format_summary(result))
    print(f"wrote {Path(args.data) / 'demo-graph' / 'graph.json'}")
    return 0
