"""Benchmarks run by ``kinegraph bench [NAME ...]``.

Each benchmark module defines ``DESCRIPTION`` and ``run(quick: bool) -> dict`` returning its
figures; the runner prints one line ``NAME: key=value ...`` per benchmark. A benchmark measures a
reference beside itself in the same run (these machines are noisy), so ratios are meaningful.
"""

#: benchmark name -> module path
BENCHMARKS: dict[str, str] = {
    "distmotion": "kinegraph.bench.distmotion",
    "hour": "kinegraph.bench.hour",
    "paper-4": "kinegraph.bench.paper4",
    "session-20": "kinegraph.bench.session20",
    "actor": "kinegraph.bench.actor",
    "capture": "kinegraph.bench.capture",
    "load": "kinegraph.bench.load",
    "finish": "kinegraph.bench.finish",
    "soak": "kinegraph.bench.soak",
    "export": "kinegraph.bench.export",
}
