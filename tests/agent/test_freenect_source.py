"""Kinect v1 through Debian's libfreenect, end to end through its fakenect replay library.

The test writes a dump in fakenect's format (the synthetic actor seen by the depth camera, and
by the colour camera a baseline away), fakenect replays it through the real ``libfreenect.so``
API, and the source must give back depth registered to the colour camera in millimetres that
matches the colour camera's own view of the scene, the colour images, the accelerometer, and
every frame of the dump.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fakenect_dumps import mm_to_raw, synthetic_take, write_dump
from kinegraph_capture.sources import SourceError, open_source
from kinegraph_capture.sources.freenect import FreenectCalibration, check_dump, library_path, raw_to_mm_table

HERE = Path(__file__).parent


def _fakenect_or_skip() -> None:
    try:
        library_path(fake=True)
    except SourceError as exc:
        if os.environ.get("CI") == "true":
            pytest.fail(str(exc))
        pytest.skip(str(exc))


def test_disparity_table_inverts_the_dump_writer_within_a_disparity_step():
    cal = FreenectCalibration()
    table = raw_to_mm_table(cal)
    mm = np.array([[600, 1000, 2500, 4000, 0]], np.uint16)
    back = table[mm_to_raw(mm, cal)].astype(float)
    # one disparity step is about 2.85e-6 z^2 mm at z mm: 18 mm at 2.5 m, 46 mm at 4 m
    assert np.all(np.abs(back[0, :4] - mm[0, :4]) <= 2.85e-6 * mm[0, :4].astype(float) ** 2 / 2 + 1)
    assert back[0, 4] == 0 and table[2047] == 0
    assert np.all(np.diff(table[table > 0].astype(int)) >= 0)    # farther with the disparity


def test_a_bad_dump_is_refused_before_fakenect_sees_it(tmp_path):
    with pytest.raises(SourceError, match="INDEX.txt is missing"):
        check_dump(tmp_path)
    (tmp_path / "INDEX.txt").write_text("d-1.0-5.pgm\n")
    with pytest.raises(SourceError, match="does not exist"):
        check_dump(tmp_path)
    (tmp_path / "d-1.0-5.pgm").write_bytes(b"P5 640 480 65535\n" + b"\0" * 100)
    with pytest.raises(SourceError, match="bytes after the header"):
        check_dump(tmp_path)
    (tmp_path / "INDEX.txt").write_text("x.pgm\n")
    with pytest.raises(SourceError, match="TYPE-SECONDS-TIMESTAMP"):
        check_dump(tmp_path)
    with pytest.raises(SourceError, match="dump folder"):
        open_source("fakenect:")
    with pytest.raises(SourceError, match="integer"):
        open_source("freenect:abc")


def test_fakenect_replay_gives_registered_millimetres_colour_and_tilt(tmp_path):
    _fakenect_or_skip()
    cal = FreenectCalibration()
    take = synthetic_take(12, cal)
    dump = write_dump(tmp_path / "dump", list(zip(take["ir_mm"], take["rgb"])), cal,
                      accel_counts=(0, 819, -40), tilt_raw=-10)
    out = tmp_path / "frames.npz"
    r = subprocess.run([sys.executable, str(HERE / "fakenect_dumps.py"), str(dump), str(out)],
                       capture_output=True, text=True, timeout=120, cwd=HERE)
    assert r.returncode == 0, r.stdout + r.stderr
    z = np.load(out)
    info = json.loads(str(z["info"]))
    assert info["kind"] == "fakenect" and info["sensor"] == "kinect_v1" and info["n_frames"] == 12
    assert info["intrinsics"]["fx"] == cal.rgb_f and info["intrinsics"]["width"] == 640
    assert "registered by agent" in info["extra"]["mode"]                 # fakenect offers 11-bit only
    assert info["tilt"]["tilt_deg"] == -5.0                               # raw angle / 2
    assert info["tilt"]["accel_mps2"] == pytest.approx([0.0, 9.807, -0.479], abs=1e-3)
    assert z["index"].tolist() == list(range(12))                         # every frame, in order
    assert np.array_equal(z["color"], take["rgb"])
    got, truth = z["depth"].astype(float), take["truth_mm"].astype(float)
    person = take["person"]                                               # the actor's pixels
    both = person & (got > 0)
    err = np.abs(got[both] - truth[both])
    # registration leaves occlusion shadows (as on a Kinect) at the silhouette's edge only
    assert both.sum() >= 0.93 * person.sum()
    assert np.median(err) <= 12 and np.percentile(err, 95) <= 40, (np.median(err), np.percentile(err, 95))
    # the silhouettes line up: few actor pixels see the wall or the floor instead; unregistered (the
    # depth camera's own grid) many more do, so the registration is what lines them up
    off = np.mean(np.abs(got - truth)[both] > 150)
    unreg = take["ir_mm"].astype(float)
    off_unreg = np.mean(np.abs(unreg - truth)[person & (unreg > 0)] > 150)
    print(f"registered: median {np.median(err):.0f} mm, p95 {np.percentile(err, 95):.0f} mm, "
          f"{off:.2%} off the actor; unregistered {off_unreg:.2%} off")
    assert off <= 0.02 and off_unreg >= 5 * off + 0.05
