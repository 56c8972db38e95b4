"""`kinegraph build --read NAME=VALUE`: reader options from the command line (issue 18)."""

from __future__ import annotations

import json
import re
from pathlib import Path

from kinegraph.cli import main

DATA = Path(__file__).parent / "data"


def test_build_says_how_each_file_was_read_and_takes_reader_options(tmp_path, capsys):
    files = [str(DATA / "video2bvh_cxk_zup_mm.bvh"), str(DATA / "bvhpython_mocapbank.bvh")]
    rc = main(["build", *files, "--out", str(tmp_path / "a"), "--fps", "30"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "read video2bvh_cxk_zup_mm: unit mm (skeleton); z up (skeleton)" in out
    assert "read bvhpython_mocapbank: unit cm (skeleton); y up (skeleton)" in out
    rc = main(["build", files[0], "--out", str(tmp_path / "b"), "--read", "unit_scale=0.001", "--read", "up=z"])
    out = capsys.readouterr().out
    assert rc == 0 and "unit given (option unit_scale); z up (option up)" in out
    assert len(json.loads((tmp_path / "b" / "graph.json").read_text())["motions"]) == 1


def test_bad_reader_options_are_clear_errors(tmp_path, capsys):
    f = str(DATA / "biovision_example.bvh")
    for args, message in (
        (["--read", "unit_scale"], "--read 'unit_scale': expected NAME=VALUE, e.g. --read unit_scale=cm"),
        (["--read", "unit_scale=parsec"], "unit_scale: 'parsec' is neither a unit"),
        (["--read", "body=all"], "biovision_example.bvh: format 'bvh' has no option body; its options: unit_scale, up"),
    ):
        rc = main(["build", f, "--out", str(tmp_path / "x"), *args])
        err = capsys.readouterr().err
        assert rc == 2 and re.search(re.escape(message), err), err
        assert not (tmp_path / "x").exists()


def test_render_takes_reader_options_too(tmp_path, capsys):
    f = str(DATA / "bvhpython_mixamo_freebvh.bvh")  # the actor needs all 20 Kinect v1 joints: Mixamo has them
    rc = main(["render", f, "-o", str(tmp_path / "r.npz"), "--points", "300", "--read", "unit_scale=cm", "--read", "up=y"])
    assert rc == 0, capsys.readouterr().err
    from kinegraph.motion.io import load_motion

    m = load_motion(tmp_path / "r.npz")
    assert m.n_frames == 20 and m.points is not None
    rc = main(["render", f, "-o", str(tmp_path / "s.npz"), "--read", "body=1"])
    assert rc == 2 and "format 'bvh' has no option body" in capsys.readouterr().err
