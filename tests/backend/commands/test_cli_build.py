"""`kinegraph build` and `kinegraph demo` on files, with their summaries and errors."""

import json

from kinegraph.cli import main
from kinegraph.motion.io import save_npz
from kinegraph.motion.synth.synthetic import synthetic_motion


def _files(tmp_path):
    paths = []
    for i, kind in enumerate(("arm raise", "squat")):
        p = tmp_path / f"take{i}.npz"
        save_npz(synthetic_motion(kind, fps=30, seed=i), p)
        paths.append(str(p))
    return paths


def test_build_writes_graph_and_prints_summary(tmp_path, capsys):
    files = _files(tmp_path)
    out = tmp_path / "out"
    rc = main(["build", *files, "--out", str(out), "--param", "transitions.max_per_pair=2"])
    assert rc == 0
    g = json.loads((out / "graph.json").read_text())
    assert g["format"] == "kinegraph.graph/2" and len(g["motions"]) == 2
    assert g["params"]["transitions"]["max_per_pair"] == 2
    assert {p.name for p in out.iterdir()} == {"graph.json", "graph.npz"}  # the document and its one arrays file
    text = capsys.readouterr().out
    assert "loop" in text and "seam jerk" in text and "reachability" in text and "m1" in text


def test_build_paper_preset_and_fps(tmp_path):
    files = _files(tmp_path)
    rc = main(["build", files[0], "--out", str(tmp_path / "p"), "--preset", "paper", "--fps", "15"])
    assert rc == 0
    g = json.loads((tmp_path / "p" / "graph.json").read_text())
    assert g["fps"] == 15.0 and g["params"]["loops"]["require_local_minimum"] is False


def test_build_errors_are_clear(tmp_path, capsys):
    files = _files(tmp_path)
    assert main(["build", str(tmp_path / "missing.csv"), "--out", str(tmp_path / "o")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["build", files[0], "--out", str(tmp_path / "o"), "--param", "loops.bogus=1"]) == 2
    assert "unknown parameter 'loops.bogus'" in capsys.readouterr().err
    assert main(["build", files[0], "--out", str(tmp_path / "o"), "--param", "window"]) == 2
    assert "NAME=VALUE" in capsys.readouterr().err
    bad = tmp_path / "bad.csv"
    bad.write_text("this is not a recording\n")
    assert main(["build", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o" / "graph.json").exists()


def test_demo_builds_the_synthetic_demo(tmp_path, capsys):
    assert main(["demo", "--data", str(tmp_path)]) == 0
    g = json.loads((tmp_path / "demo-graph" / "graph.json").read_text())
    assert [m["name"] for m in g["motions"]] == ["arm raise", "squat", "side bend", "march in place"]
    assert all(m["loop"] is not None for m in g["motions"])
    assert "motion graph" in capsys.readouterr().out


def test_summary_of_a_single_cloud_motion_prints_no_nan(tmp_path, capsys):
    from kgtest import dataset_path

    folder = dataset_path("depth_and_skeleton", "msr_action3d_a01_s01_e01")
    assert main(["build", str(folder), "--out", str(tmp_path / "o")]) == 0
    text = capsys.readouterr().out
    assert "cloud repair:" in text and "shape gap" in text  # the cloud figures are printed ...
    assert "nan" not in text.lower()  # ... and figures without any junction read "-", not "nan"
    assert "reachability: - (one motion" in text and "100 % of ordered motion pairs" not in text


def test_an_out_path_that_is_a_file_is_a_clear_error(tmp_path, capsys):
    files = _files(tmp_path)
    taken = tmp_path / "taken"
    taken.write_text("x")
    for out in (taken, taken / "sub"):
        assert main(["build", files[0], "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("kinegraph build: error: ") and str(out) in err and "Traceback" not in err


def test_output_piped_into_a_reader_that_stops_is_not_a_traceback(tmp_path):
    import subprocess
    import sys

    files = _files(tmp_path)
    p = subprocess.Popen([sys.executable, "-c", "import sys; from kinegraph.cli import main; sys.exit(main())",
                          "build", *files, "--out", str(tmp_path / "o")], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()  # like `kinegraph build ... | head -0`: the reader is gone before the summary is printed
    err = p.stderr.read().decode()
    assert p.wait(timeout=60) == 0 and "Traceback" not in err, err
    assert (tmp_path / "o" / "graph.json").exists()


def test_build_help_says_frame_counted_parameters_scale_with_fps(capsys):
    import pytest

    with pytest.raises(SystemExit):
        main(["build", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "window and splice.n count frames" in text and "--fps 120 --param window=20" in text
