"""``kinegraph bench [NAME ...]``: run benchmarks and print one figure line each."""

from __future__ import annotations

import argparse
import importlib
import inspect

from kinegraph.bench import BENCHMARKS
from kinegraph.commands import CLIError

HELP = "run benchmarks; each prints one line 'NAME: key=value ...'"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("names", nargs="*", metavar="NAME", help=f"benchmarks to run (default: all): {', '.join(BENCHMARKS)}")
    p.add_argument("--quick", action="store_true", help="smaller workloads, for a smoke test")
    p.add_argument("--seconds", type=float, help="duration of time-bounded benchmarks (soak: default 300, --quick 20)")


def format_line(name: str, figures: dict) -> str:
    parts = []
    for k, v in figures.items():
        if isinstance(v, float):
            v = f"{v:.4g}"
        parts.append(f"{k}={v}")
    return f"{name}: " + " ".join(parts)


def run(args: argparse.Namespace) -> int:
    names = args.names or list(BENCHMARKS)
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        raise CLIError(f"unknown benchmark(s) {unknown}; known: {', '.join(BENCHMARKS)}")
    for name in names:
        mod = importlib.import_module(BENCHMARKS[name])
        kw = {}
        if getattr(args, "seconds", None) is not None and "seconds" in inspect.signature(mod.run).parameters:
            kw["seconds"] = args.seconds
        figures = mod.run(quick=args.quick, **kw)
        print(format_line(name, figures), flush=True)
    return 0
