"""PLY sequences read back by Open3D, and MP4/GIF videos probed by ffprobe, of a graph with clouds."""

from __future__ import annotations

import json
import subprocess
import zipfile

import numpy as np
import pytest
from PIL import Image

from kinegraph.export import export_result
from kinegraph.export.clip import route_clip, with_captured_clouds
from kinegraph.motion.pipeline import GraphResult


@pytest.fixture(scope="module")
def result(cloud_graph):
    d, stored = cloud_graph
    res, notes = with_captured_clouds(GraphResult.load(d), stored)
    assert notes == []
    return res


def test_ply_route_read_back_by_open3d(result, cloud_graph, tmp_path):
    import open3d as o3d

    _, stored = cloud_graph
    rep = export_result(result, "ply", tmp_path / "route.zip", route=["m1", "m2"])
    clip = route_clip(result, ["m1", "m2"])
    assert rep["frames"] == len(clip)
    with zipfile.ZipFile(tmp_path / "route.zip") as z:
        index = json.loads(z.read("frames.json"))["frames"]
        z.extractall(tmp_path / "x")
    spliced = [e for e in index if e["splice"] is not None]
    assert spliced, "the route passes a junction: its deformed clouds are exported too"
    sc = result.spliced_clouds
    for e in index:
        pc = o3d.io.read_point_cloud(str(tmp_path / "x" / e["file"]))
        pts, col = np.asarray(pc.points), np.asarray(pc.colors)
        if e["splice"] is None:
            m = stored[result.index(e["motion"])]
            want = m.cloud(e["frame"])
            want_col = m.cloud_colors(e["frame"])
        else:
            c = sc[e["splice"]]
            want, want_col = c.cloud(e["k"]), c.colors[c.offsets[e["k"]]: c.offsets[e["k"] + 1]]
        assert len(pts) == e["points"] == len(want), e
        assert np.allclose(np.round(col * 255), want_col, atol=0.5)
        if e["motion"] == "m1" and e["splice"] is None:  # m1 is the start: no floor transform yet
            assert np.allclose(pts, want, atol=1e-6)


def test_ply_folder_of_a_motion(result, tmp_path):
    rep = export_result(result, "ply", tmp_path / "m2", motion="m2")
    files = sorted(p.name for p in (tmp_path / "m2").iterdir())
    assert len(files) == rep["frames"] + 1 == result.motions[1].n_frames + 1 and "frames.json" in files
    head = (tmp_path / "m2" / "frame_000010.ply").read_bytes()[:300]
    assert head.startswith(b"ply\nformat binary_little_endian 1.0\n") and b"property uchar red" in head
    export_result(result, "ply", tmp_path / "m2", motion="m2")  # an earlier export is replaced
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("keep me")
    with pytest.raises(ValueError, match="not an earlier PLY export"):
        export_result(result, "ply", tmp_path / "other", motion="m2")
    assert [p.name for p in (tmp_path / "other").iterdir()] == ["notes.txt"]


def _probe(ffprobe, path):
    out = subprocess.run([ffprobe, "-v", "error", "-show_entries", "stream=codec_name,width,height,r_frame_rate,nb_frames:format=duration,format_name",
                          "-of", "json", str(path)], capture_output=True, text=True, check=True).stdout
    return json.loads(out)


def _not_blank(path):
    a = np.asarray(Image.open(path).convert("RGB")).astype(int)
    bg = np.abs(a - a[0, 0]).sum(-1) > 30
    return a.shape, float(bg.mean())


def test_mp4_of_a_route_as_asked(result, tmp_path, ffprobe):
    rep = export_result(result, "mp4", tmp_path / "tour.mp4", route=["m1", "m2"], options={"size": (320, 240), "fps": 15})
    info = _probe(ffprobe, tmp_path / "tour.mp4")
    (st,) = info["streams"]
    clip_s = len(route_clip(result, ["m1", "m2"])) / result.params.fps
    print(f"\nMP4: {st}, {info['format']['duration']} s for a {clip_s:.2f} s route ({rep['draw']})")
    assert st["codec_name"] == "h264" and (st["width"], st["height"]) == (320, 240) and st["r_frame_rate"] == "15/1"
    assert int(st["nb_frames"]) == rep["frames"]
    assert float(info["format"]["duration"]) == pytest.approx(clip_s, abs=2 / 15)
    assert rep["draw"] == "cloud"
    shape, share = _not_blank(tmp_path / "tour.poster.png")
    assert shape == (240, 320, 3) and share > 0.005  # 300 points a frame: a sparse figure, not a blank picture


def test_gif_of_a_motion_draws_the_body(result, tmp_path, ffprobe):
    rep = export_result(result, "gif", tmp_path / "m2.gif", motion="m2", options={"draw": "body"})
    info = _probe(ffprobe, tmp_path / "m2.gif")
    (st,) = info["streams"]
    assert info["format"]["format_name"] == "gif" and (st["width"], st["height"]) == (320, 240)
    assert float(info["format"]["duration"]) == pytest.approx(result.motions[1].n_frames / result.params.fps, abs=0.15)
    shape, share = _not_blank(tmp_path / "m2.poster.png")
    assert share > 0.02
    frames = [np.asarray(f.convert("RGB")) for f in _gif_frames(tmp_path / "m2.gif", (0, rep["frames"] // 2))]
    assert (np.abs(frames[0].astype(int) - frames[1]).sum(-1) > 30).mean() > 0.002  # the body moves


def _gif_frames(path, which):
    im = Image.open(path)
    for k in which:
        im.seek(k)
        yield im.copy()


def test_bad_video_options_write_nothing(result, tmp_path):
    with pytest.raises(ValueError, match="even width and height"):
        export_result(result, "mp4", tmp_path / "a.mp4", motion="m1", options={"size": (321, 240)})
    with pytest.raises(ValueError, match="fps must be in"):
        export_result(result, "gif", tmp_path / "a.gif", motion="m1", options={"fps": 0})
    assert list(tmp_path.iterdir()) == []


def test_webp_of_a_loop_is_animated(result, tmp_path, ffprobe):
    rep = export_result(result, "webp", tmp_path / "loop.webp", route=["m1"], options={"draw": "body", "fps": 10})
    data = (tmp_path / "loop.webp").read_bytes()
    assert data[:4] == b"RIFF" and data[8:12] == b"WEBP" and b"ANIM" in data[:200]
    im = Image.open(tmp_path / "loop.webp")
    assert im.size == (480, 360) and getattr(im, "n_frames", 1) == rep["frames"] > 1
    assert _not_blank(tmp_path / "loop.poster.png")[1] > 0.02
