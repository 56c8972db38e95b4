"""The viewer package: round trip, size of paper-4-like data, progressive order, playable frames."""

from __future__ import annotations

import json

import numpy as np
import pytest

from kinegraph.motion import Motion
from kinegraph.motion.io.viewer_package import (
    FORMAT,
    MANIFEST,
    PackageParams,
    SpliceFrames,
    decode_package,
    encode_graph,
    encode_package,
)
from kinegraph.motion.io.viewer_package.codec import (
    color_runs_decode,
    color_runs_encode,
    dequantise,
    morton_order,
    palette_colors,
    quantise_frame,
    varint_decode,
    varint_encode,
)
from kinegraph.motion.io.viewer_package.encoder import graph_latency, shown_frames

FPS = 30.0


def actor(F: int, points: int, phase: float = 0.0, seed: int = 0, colors: bool = True, cloud_frames=None) -> Motion:
    """A swinging-arm figure: 20 joints and a cloud of ``points`` per frame around them."""
    rng = np.random.default_rng(seed)
    t = np.arange(F) / FPS
    base = np.array([[0, 1.0, 2.5]], np.float32) + rng.normal(0, 0.2, (20, 3)).astype(np.float32) * [0.3, 1.0, 0.1]
    joints = np.repeat(base[None], F, axis=0)
    joints[:, 7, 1] += 0.4 * np.sin(2 * np.pi * t / 3.0 + phase)
    joints[:, 11, 0] += 0.3 * np.cos(2 * np.pi * t / 3.0 + phase)
    counts = np.array([points if (cloud_frames is None or f in cloud_frames) else 0 for f in range(F)], np.int64)
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    owner = np.repeat(np.arange(F), counts)
    joint_of = rng.integers(0, 20, offsets[-1])
    pts = joints[owner, joint_of] + rng.normal(0, 0.05, (offsets[-1], 3)).astype(np.float32)
    cols = rng.integers(0, 256, (offsets[-1], 3)).astype(np.uint8) if colors else None
    return Motion.from_joints(joints.astype(np.float32), FPS, name=f"take{seed}", points=pts.astype(np.float32), point_offsets=offsets, colors=cols)


def two_motion_graph(F: int = 120) -> dict:
    return {
        "format": "kinegraph.graph/1",
        "fps": FPS,
        "motions": [
            {"id": "m1", "name": "arm raise", "frames": F, "loop": {"start": 20, "end": 109, "cost": 0.1}},
            {"id": "m2", "name": "twist", "frames": F, "loop": {"start": 30, "end": 99, "cost": 0.2}},
        ],
        "transitions": [
            {"from": "m1", "to": "m2", "from_frame": 50, "to_frame": 10, "cost": 0.3},  # lands before m2's loop
            {"from": "m1", "to": "m2", "from_frame": 95, "to_frame": 60, "cost": 0.3},
            {"from": "m2", "to": "m1", "from_frame": 70, "to_frame": 40, "cost": 0.3},
        ],
        "params": {},
    }


def splices_for(graph: dict, motions: list[Motion], n: int = 2, with_cloud: bool = True, loops: bool = True) -> list[SpliceFrames]:
    """Spliced frames of every transition (and loop): a blend of the replaced frames, shifted 1 cm."""
    ids = [m["id"] for m in graph["motions"]]
    edges = [("transition", i, ids.index(t["from"]), t["from_frame"], ids.index(t["to"]), t["to_frame"]) for i, t in enumerate(graph["transitions"])]
    if loops:
        edges += [("loop", i, i, m["loop"]["end"], i, m["loop"]["start"]) for i, m in enumerate(graph["motions"]) if m.get("loop")]
    out = []
    for edge, index, a, p, b, q1 in edges:
        replaced = np.array([[a, f] for f in range(p - n + 1, p + 1)] + [[b, f] for f in range(q1, q1 + n)], np.int64)
        joints = np.stack([motions[m].joints[f] for m, f in replaced]) + np.float32(0.01)
        if not with_cloud:
            out.append(SpliceFrames(edge, index, replaced, joints))
            continue
        clouds = [motions[m].cloud(f) for m, f in replaced]
        cols = np.concatenate([motions[m].cloud_colors(f) for m, f in replaced]) if all(motions[m].colors is not None for m, _ in replaced) else None
        off = np.concatenate([[0], np.cumsum([len(c) for c in clouds])]).astype(np.int64)
        out.append(SpliceFrames(edge, index, replaced, joints, np.concatenate(clouds) + np.float32(0.02), off, cols))
    return out


@pytest.fixture(scope="module")
def small():
    graph = two_motion_graph()
    motions = [actor(120, 300, 0.0, 1), actor(120, 250, 1.0, 2)]
    splices = splices_for(graph, motions)
    return graph, motions, splices


@pytest.mark.parametrize("bits", [8, 16])
def test_round_trip_within_half_a_quantisation_step(small, bits):
    graph, motions, splices = small
    files = encode_graph(motions, graph, splices, params=PackageParams(position_bits=bits))
    pkg = decode_package(files)
    man = pkg["manifest"]
    assert man["format"] == FORMAT and man["quantisation"]["position_bits"] == bits
    by_id = dict(zip(["m1", "m2"], motions))
    checked = 0
    for info, blk in zip(man["blocks"], pkg["blocks"]):
        h = info["holds"]
        for k in range(info["frames"]):
            a, z = blk["offsets"][k], blk["offsets"][k + 1]
            if h["kind"] == "motion":
                mo, f = by_id[h["motion"]], h["first"] + k
                want, want_c, want_j = mo.cloud(f), mo.cloud_colors(f), mo.joints[f]
            else:
                sp = splices[h["splice"]]
                want = sp.points[sp.point_offsets[k] : sp.point_offsets[k + 1]]
                want_c = sp.colors[sp.point_offsets[k] : sp.point_offsets[k + 1]]
                want_j = sp.joints[k]
            # 8-bit frames are stored in Morton order of their quantised points
            order = morton_order(quantise_frame(want, 8)[0]) if bits == 8 else np.arange(len(want))
            assert man["quantisation"]["coding"] == ("morton-varint" if bits == 8 else "raw")
            want, want_c = want[order], want_c[order]
            step = blk["boxes"][k, 1] / ((1 << bits) - 1)
            err = np.abs(blk["positions"][a:z] - want)
            assert (err <= step / 2 + 1e-6).all()
            # colours: through the block's palette, within the error the encoder reports
            assert (np.abs(blk["colors"][a:z].astype(int) - want_c) <= info["color_error"]).all()
            np.testing.assert_array_equal(blk["joints"][k], want_j)
            checked += 1
    assert checked == sum(len(v) for v in shown_frames(graph, splices).values()) + 2 * 2 * len(splices)
    assert man["quantisation"]["color_max_error"] == max(b["color_error"] for b in man["blocks"] if "color_error" in b)
    assert man["quantisation"]["max_error_m"] <= max(b[1].max() for b in (blk["boxes"][0] for blk in pkg["blocks"])) / ((1 << bits) - 1)


def test_varint_round_trip():
    v = np.array([0, 1, 127, 128, 16383, 16384, 2**21 - 1, 2**21, 2**24 - 1], np.uint32)
    data = varint_encode(v)
    assert len(data) == 1 + 1 + 1 + 2 + 2 + 3 + 3 + 4 + 4
    np.testing.assert_array_equal(varint_decode(data, len(v)), v)


def test_only_playable_frames_are_stored(small):
    graph, motions, splices = small
    man = json.loads(encode_graph(motions, graph, splices)[MANIFEST])
    stored = {m["id"]: set() for m in man["motions"]}
    for b in man["blocks"]:
        if b["holds"]["kind"] == "motion":
            stored[b["holds"]["motion"]].update(range(b["holds"]["first"], b["holds"]["first"] + b["holds"]["count"]))
    # each motion's range lo..hi of the playback model (docs/graph-json.md "Shown range")
    for m in man["motions"]:
        assert stored[m["id"]] == set(range(m["range"][0], m["range"][1] + 1))
    # m1: its loop (transitions into m1 land inside it, the one out of it leaves inside it)
    assert stored["m1"] == set(range(20, 110))
    # m2: from the landing at 10 (a motion's lowest landing: a cut of rule 4 may show it) to its
    # loop end (nothing leaves m2 after its loop)
    assert stored["m2"] == set(range(10, 100))
    assert 0 not in stored["m1"] and 119 not in stored["m2"]


def test_splice_without_cloud_keeps_the_frames_under_it(small):
    graph, motions, _ = small
    splices = splices_for(graph, motions, with_cloud=False)
    man = json.loads(encode_graph(motions, graph, splices)[MANIFEST])
    shown_m2 = {f for a, b in (r for m in man["motions"] if m["id"] == "m2" for r in m["shown"]) for f in range(a, b + 1)}
    assert {10, 11} <= shown_m2  # B[to..to+n-1] shown under the spliced skeleton
    sp_blocks = [b for b in man["blocks"] if b["holds"]["kind"] == "splice"]
    assert len(sp_blocks) == 5 and all(b["points"] == 0 and b["frames"] == 4 for b in sp_blocks)
    # what each spliced frame replaces, and where the player goes after it
    sp = man["splices"][man["transitions"][0]["splice"]]
    assert sp["replaced"] == [["m1", 49], ["m1", 50], ["m2", 10], ["m2", 11]] and sp["exit"] == ["m2", 12]
    loop = man["splices"][man["motions"][0]["loop"]["splice"]]
    assert loop["edge"] == "loop" and loop["replaced"][1] == ["m1", 109] and loop["exit"] == ["m1", 22]


def test_progressive_order_first_loop_first_and_splice_before_its_target(small):
    graph, motions, splices = small
    man = json.loads(encode_graph(motions, graph, splices, params=PackageParams(frames_per_block=16))[MANIFEST])
    holds = [b["holds"] for b in man["blocks"]]
    first_other = next(i for i, h in enumerate(holds) if not (h["kind"] == "motion" and h["motion"] == "m1" and h["role"] == "loop"))
    first_loop = [h for h in holds[:first_other]]
    assert sum(h["count"] for h in first_loop) == 90  # the whole loop of m1 comes first
    assert holds[0]["count"] == 8  # a small first block: the first frame shows early
    assert max(h["count"] for h in holds) <= 16
    m2_loop = min(i for i, h in enumerate(holds) if h.get("motion") == "m2")
    spl = man["splices"]
    into_m2 = [i for i, h in enumerate(holds) if h["kind"] == "splice" and spl[h["splice"]]["edge"] == "transition" and graph["transitions"][spl[h["splice"]]["index"]]["to"] == "m2"]
    assert into_m2 and max(into_m2) < m2_loop


def test_names_from_the_editor_and_manifest_sizes(small):
    graph, motions, splices = small
    files = encode_graph(motions, graph, splices, names={"m1": "腕回し", "m2": "twist"})
    man = json.loads(files[MANIFEST])
    assert [m["name"] for m in man["motions"]] == ["腕回し", "twist"]
    assert all(len(files[b["file"]]) == b["bytes"] for b in man["blocks"])
    assert man["total_bytes"] == sum(len(v) for k, v in files.items() if k != MANIFEST)


def test_encoder_does_not_change_its_inputs(small):
    graph, motions, splices = small
    g0 = json.dumps(graph)
    copies = [(m.joints.copy(), m.points.copy(), m.colors.copy()) for m in motions]
    sp0 = [(s.joints.copy(), s.points.copy()) for s in splices]
    encode_graph(motions, graph, splices)
    assert json.dumps(graph) == g0
    for m, (j, p, c) in zip(motions, copies):
        np.testing.assert_array_equal(m.joints, j)
        np.testing.assert_array_equal(m.points, p)
        np.testing.assert_array_equal(m.colors, c)
    for s, (j, p) in zip(splices, sp0):
        np.testing.assert_array_equal(s.joints, j)
        np.testing.assert_array_equal(s.points, p)


def test_latency_figures_are_the_cores(small):
    graph, motions, splices = small
    man = json.loads(encode_graph(motions, graph, splices)[MANIFEST])
    lat = {(r["from"], r["to"]): r for r in man["switch_latency"]}
    # m1 loops 20..109 (90 frames, n = 2); m1 -> m2 leaves at 50 (first frame in place of 49),
    # landing at 10, 20 frames before m2's loop, and at 95 (in place of 94), landing in the loop.
    # Routes go by the time until m2's loop: standing at 49 the player waits for the second exit,
    # 94 - 49 + 2 = 47 steps until m2's first frame; standing at 94 it goes round to the first,
    # 49 - 94 + 90 + 2 = 47 steps too; no moment waits longer
    assert lat[("m1", "m2")]["worst_s"] == pytest.approx(47 / FPS)
    assert lat[("m1", "m2")]["loop_worst_s"] == pytest.approx((49 - 94 + 90 + 2 + 20) / FPS)
    # m2 loops 30..99 (70 frames); its one exit at 70 (in place of 69): standing at 69, once round
    assert lat[("m2", "m1")]["worst_s"] == pytest.approx((69 - 69 + 70 + 2) / FPS)
    stated = dict(graph, transitions=[dict(t, n=2) for t in graph["transitions"]],
                  motions=[dict(m, loop=dict(m["loop"], n=2)) for m in graph["motions"]])
    assert man["switch_latency"] == json.loads(json.dumps(graph_latency(stated)))


def test_quantisation_error_against_kinect_depth_noise():
    # a person-sized box at 2.5 m: 8-bit error is below Kinect v1's depth resolution there
    rng = np.random.default_rng(3)
    pts = (rng.random((20_000, 3)) * [0.8, 1.8, 0.5] + [0, 0, 2.3]).astype(np.float32)
    q, lo, ext = quantise_frame(pts, 8)
    err = np.linalg.norm(dequantise(q, lo, ext, 8) - pts, axis=1)
    kinect_step_m = 2.85e-3 * 2.5**2  # depth resolution of Kinect v1 at 2.5 m, ~18 mm
    assert err.max() < kinect_step_m / 2
    assert np.sqrt((err**2).mean()) < 0.005


def test_paper4_like_package_is_under_25_mb():
    # four motions x 900 frames x 20,000 points; frames the player cannot show carry no cloud
    # here to keep memory small: the encoder stores only the shown ones, which are full.
    F, P = 900, 20_000
    graph = {
        "fps": FPS,
        "motions": [{"id": f"m{k}", "name": f"m{k}", "frames": F, "loop": {"start": 300 + 10 * k, "end": 389 + 10 * k}} for k in range(4)],
        "transitions": [
            {"from": f"m{a}", "to": f"m{b}", "from_frame": 340 + 10 * a + d, "to_frame": 320 + 10 * b + d, "cost": 0.2}
            for a in range(4) for b in range(4) if a != b for d in (0, 40)
        ],
    }
    ids = [m["id"] for m in graph["motions"]]
    # which frames get shown depends only on the graph and the splices' frame numbers
    skeletons = [actor(F, 1, k, 10 + k, colors=False) for k in range(4)]
    shown = shown_frames(graph, splices_for(graph, skeletons))
    motions = [actor(F, P, k, 10 + k, colors=False, cloud_frames=set(shown[ids[k]].tolist())) for k in range(4)]
    splices = splices_for(graph, motions)
    files = encode_graph(motions, graph, splices)
    man = json.loads(files[MANIFEST])
    size = sum(len(v) for v in files.values())
    assert size <= 25 * 1024 * 1024
    assert all(b["points"] == b["frames"] * P for b in man["blocks"])  # every stored frame is complete


def test_bad_input_says_what_is_wrong(small):
    graph, motions, splices = small
    with pytest.raises(ValueError, match="graph order"):
        encode_graph(motions[:1], graph, splices)
    with pytest.raises(ValueError, match="position_bits"):
        PackageParams(position_bits=12)
    with pytest.raises(ValueError, match="not a viewer package"):
        decode_package({"x.bin": b""})
    files = encode_graph(motions, graph, splices)
    files["b000.bin"] = files["b000.bin"][:-4]
    with pytest.raises(ValueError, match="download it again"):
        decode_package(files)


def test_encode_package_from_a_real_build():
    from kinegraph.motion.params import preset
    from kinegraph.motion.pipeline import build_graph
    from kinegraph.motion.synth.synthetic import demo_motions

    result = build_graph(demo_motions(), preset("default"))
    files = encode_package(result, names=["腕上げ", "squat", "wave", "march"])
    man = json.loads(files[MANIFEST])
    graph = result.to_json()
    assert [m["name"] for m in man["motions"]] == ["腕上げ", "squat", "wave", "march"]
    assert [(t["from"], t["to"], t["from_frame"], t["to_frame"]) for t in man["transitions"]] == [
        (t["from"], t["to"], t["from_frame"], t["to_frame"]) for t in graph["transitions"]
    ]
    # every junction's spliced frames, each transition and loop pointing at its own
    assert len(man["splices"]) == len(result.splices())
    for i, t in enumerate(man["transitions"]):
        sp = man["splices"][t["splice"]]
        assert (sp["edge"], sp["index"]) == ("transition", i)
        assert sp["replaced"][sp["n"] - 1] == [t["from"], t["from_frame"]] and sp["replaced"][sp["n"]] == [t["to"], t["to_frame"]]
    assert man["switch_latency"] == graph["quality"]["latency"]
    # skeleton-only motions: joints for every stored frame, no points
    dec = decode_package(files)
    for info, blk in zip(man["blocks"], dec["blocks"]):
        assert info["points"] == 0 and blk["joints"].shape == (info["frames"], 20, 3)
        if info["holds"]["kind"] == "motion":
            h = info["holds"]
            mo = result.motions[result.index(h["motion"])]
            np.testing.assert_array_equal(blk["joints"], mo.joints[h["first"] : h["first"] + h["count"]])


def test_colour_palette_is_exact_up_to_256_colours_and_close_beyond():
    rng = np.random.default_rng(5)
    few = rng.integers(0, 256, (15, 3)).astype(np.uint8)[rng.integers(0, 15, 5000)]
    palette, index, err = palette_colors(few)
    assert err == 0 and len(palette) == 15
    np.testing.assert_array_equal(palette[index], few)
    many = rng.integers(0, 256, (20_000, 3)).astype(np.uint8)
    palette, index, err = palette_colors(many)
    assert len(palette) <= 256
    # 256 cells of RGB space: mean channel error stays a few levels, the worst some tens
    assert np.abs(palette[index].astype(int) - many).mean() < 16 and err < 80


def test_colours_of_few_values_are_stored_as_runs_and_read_back_exactly():
    # a body of a few colours (the synthetic actor's 15): in Morton order neighbours share them
    F, P = 12, 3000
    rng = np.random.default_rng(3)
    m = actor(F, P, seed=5, colors=True)
    part = (m.points[:, 1] * 6).astype(int) % 5  # colour by height band: spatially coherent
    cols = np.array([[200, 150, 120], [30, 30, 90], [90, 60, 40], [230, 230, 230], [10, 10, 10]], np.uint8)[part]
    m = Motion.from_joints(m.joints, FPS, name="banded", points=m.points, point_offsets=m.point_offsets, colors=cols)
    graph = {"format": "kinegraph.graph/2", "fps": FPS, "params": {}, "transitions": [],
             "motions": [{"id": "m1", "name": "banded", "frames": F, "loop": None}]}
    files = encode_graph([m], graph)
    man = json.loads(files[MANIFEST])
    blocks = [b for b in man["blocks"] if b["holds"]["kind"] == "motion"]
    assert blocks and all("color_runs" in b["sections"] and "color_index" not in b["sections"] for b in blocks)
    runs_bytes = sum(b["sections"]["color_runs"][1] for b in blocks)
    assert runs_bytes < 0.5 * sum(b["points"] for b in blocks)  # well under one byte a point
    dec = decode_package(files)
    for info, blk in zip(man["blocks"], dec["blocks"]):
        h = info["holds"]
        for k in range(info["frames"]):
            a, z = blk["offsets"][k], blk["offsets"][k + 1]
            f = h["first"] + k
            want = m.cloud_colors(f)[morton_order(quantise_frame(m.cloud(f), 8)[0])]
            np.testing.assert_array_equal(blk["colors"][a:z], want)
    # and random colours keep one index byte a point (runs would be longer)
    noisy = json.loads(encode_graph([actor(F, P, seed=6, colors=True)], graph)[MANIFEST])
    assert all("color_index" in b["sections"] for b in noisy["blocks"] if b["holds"]["kind"] == "motion")


def test_colour_runs_round_trip_and_refuse_damage():
    rng = np.random.default_rng(0)
    idx = np.repeat(rng.integers(0, 256, 300).astype(np.uint8), rng.integers(1, 500, 300))
    data = color_runs_encode(idx)
    np.testing.assert_array_equal(color_runs_decode(data, len(idx)), idx)
    with pytest.raises(ValueError, match="download it again"):
        color_runs_decode(data[:-1], len(idx))
    with pytest.raises(ValueError, match="download it again"):
        color_runs_decode(data, len(idx) - 1)
