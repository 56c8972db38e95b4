"""Formats are recognised by content, and bad or foreign files are refused with clear messages."""

from __future__ import annotations

import io
import zipfile

import numpy as np
import pytest

from kinegraph.motion.io import ReaderError, detect_format, load_motion, load_motions, load_motions_bytes

KG = "kinect_v1/kindergator/POSE-p565_06-Raise-your-arm-to-one-side-1469182494249.csv"
MSRC = "kinect_v1/msrc12/P1_1_1_p06.csv"
MSR3D = "kinect_v1/msr_action3d/a10_s01_e01_skeleton3D.txt"
MSR2D = "kinect_v1/msr_action3d/a10_s01_e01_skeleton.txt"
UTK = "kinect_v1/utkinect/joints_s01_e01.txt"
CMU = "bvh/cmu/131_01.bvh"
BANDAI = "bvh/bandai_namco/dataset-1_walk_active_001.bvh"
PNG = "depth_oni/frame000_depth_mm.png"
REAL = {KG: "kindergator", MSRC: "msrc12", MSR3D: "msr_action3d", UTK: "utkinect", CMU: "bvh", BANDAI: "bvh"}


def copy(datasets, rel, tmp_path, name, transform=None):
    data = (datasets / rel).read_bytes()
    if transform:
        data = transform(data)
    p = tmp_path / name
    p.write_bytes(data)
    return p


@pytest.mark.parametrize("rel", sorted(REAL))
def test_detected_by_content_whatever_the_name(datasets, tmp_path, rel):
    for name in ("motion.dat", "upload", "wrong.bvh" if REAL[rel] != "bvh" else "wrong.csv"):
        p = copy(datasets, rel, tmp_path, name)
        assert detect_format(p) == REAL[rel]
    opts = {"labels": False} if REAL[rel] == "utkinect" else {}  # no actionLabel.txt beside the copy
    renamed = load_motions(p, **opts)
    original = load_motions(datasets / rel, **opts)
    assert [m.n_frames for m in renamed] == [m.n_frames for m in original]
    np.testing.assert_array_equal(renamed[0].joints, original[0].joints)


@pytest.mark.parametrize("rel", sorted(REAL))
def test_bytes_reader_matches_file_reader(datasets, rel):
    data = (datasets / rel).read_bytes()
    opts = {"labels": False} if REAL[rel] == "utkinect" else {}
    from_bytes = load_motions_bytes(data, "upload.bin", **opts)
    from_file = load_motions(datasets / rel, **opts)
    assert len(from_bytes) == len(from_file) == 1
    np.testing.assert_array_equal(from_bytes[0].joints, from_file[0].joints)
    np.testing.assert_array_equal(from_bytes[0].timestamps_us, from_file[0].timestamps_us)
    assert from_bytes[0].source == "upload.bin"


def test_utkinect_bytes_with_labels(datasets):
    data = (datasets / UTK).read_bytes()
    labels = (datasets / "kinect_v1/utkinect/actionLabel.txt").read_bytes()
    ms = load_motions_bytes(data, "joints_s01_e01.txt", labels=labels)
    assert len(ms) == 10 and ms[0].name == "walk"
    ms = load_motions_bytes(data, "joints_s01_e01.txt", labels=datasets / "kinect_v1/utkinect/actionLabel.txt")
    assert len(ms) == 10
    with pytest.raises(TypeError, match="format 'kindergator' has no option labels; its options: none"):
        load_motions(datasets / KG, labels=labels)
    with pytest.raises(TypeError, match="format 'bvh' has no option fps; its options: unit_scale, up"):
        load_motions(datasets / CMU, fps=30)
    with pytest.raises(ReaderError, match="holds 10 motions"):
        load_motion(datasets / UTK)


def message(exc_info) -> str:
    return str(exc_info.value)


def test_empty_files(tmp_path):
    for content in (b"", b"  \n\n \r\n"):
        p = tmp_path / "empty.csv"
        p.write_bytes(content)
        with pytest.raises(ReaderError, match="empty.csv: the file is empty"):
            load_motions(p)
        with pytest.raises(ReaderError, match="empty"):
            load_motions(p, format="msrc12")


def test_random_bytes_and_foreign_binaries(datasets, tmp_path):
    rng = np.random.default_rng(1)
    p = tmp_path / "noise.csv"
    p.write_bytes(rng.integers(0, 256, 5000, dtype=np.uint8).tobytes())
    with pytest.raises(ReaderError, match="noise.csv: binary data") as e:
        load_motions(p)
    assert "known formats: kindergator, msrc12" in message(e)
    with pytest.raises(ReaderError, match="binary data"):
        load_motions(p, format="kindergator")
    png = copy(datasets, PNG, tmp_path, "take.csv")
    with pytest.raises(ReaderError, match="take.csv: a single PNG image"):
        load_motions(png)
    with pytest.raises(ReaderError, match="this is a PNG image, not a text motion file"):
        load_motions(png, format="kindergator")
    oni = datasets / "depth_oni" / "kinect1_person_standing_depth_only.oni"
    with pytest.raises(ReaderError, match="an OpenNI .oni recording .*kinegraph-capture replay"):
        load_motions(oni)


def test_unknown_text_lists_known_formats(datasets, tmp_path):
    with pytest.raises(ReaderError) as e:
        load_motions(datasets / "kinect_v1" / "kindergator" / "UPSTREAM_README.md")
    assert "unknown format" in message(e) and "bvh, npz, depth_sequence" in message(e)
    with pytest.raises(ReaderError, match=r"UTKinect's action labels, not a take: give the joints_\*.txt"):
        load_motions(datasets / "kinect_v1" / "utkinect" / "actionLabel.txt")  # says what to give instead
    with pytest.raises(ReaderError, match="the name ends in '.bvh' but the content is not BVH"):
        load_motions_bytes(b"# a note\nnothing here\n", "walk.bvh")
    with pytest.raises(ValueError, match="unknown format 'fbx'; known formats"):
        load_motions(datasets / KG, format="fbx")


def test_screen_space_msr_file_is_refused(datasets):
    with pytest.raises(ReaderError, match="screen-space skeleton .*read the matching \\*_skeleton3D.txt"):
        load_motions(datasets / MSR2D)
    with pytest.raises(ReaderError, match="screen-space"):
        load_motions(datasets / MSR2D, format="msr_action3d")


@pytest.mark.parametrize("rel,fmt", [(CMU, "msrc12"), (MSRC, "utkinect"), (UTK, "msrc12"), (KG, "bvh"),
                                     (MSRC, "msr_action3d"), (MSR3D, "kindergator"), (BANDAI, "npz")])
def test_a_file_of_another_kind_is_refused_not_misread(datasets, rel, fmt):
    with pytest.raises(ReaderError) as e:
        load_motions(datasets / rel, format=fmt)
    assert (datasets / rel).name in message(e)


def test_truncated_text_files_name_the_line(datasets, tmp_path):
    p = copy(datasets, MSRC, tmp_path, "cut.csv", lambda d: d[: len(d) // 2])
    n_lines = p.read_bytes().count(b"\n") + 1
    with pytest.raises(ReaderError, match=f"cut.csv: line {n_lines}: .* expected 81 .*truncated"):
        load_motions(p)
    p = copy(datasets, KG, tmp_path, "cut_kg.csv", lambda d: d[: len(d) - 300])
    with pytest.raises(ReaderError, match="expected 63 as in the header — the file looks truncated"):
        load_motions(p)
    p = copy(datasets, MSR3D, tmp_path, "cut3d.txt", lambda d: b"\n".join(d.split(b"\n")[:-8]))
    with pytest.raises(ReaderError, match="not a multiple of 20 — the file looks truncated"):
        load_motions(p)


def test_truncated_bvh(datasets, tmp_path):
    lines = (datasets / CMU).read_bytes().split(b"\n")
    p = copy(datasets, CMU, tmp_path, "short.bvh", lambda d: b"\n".join(lines[:-100]))
    with pytest.raises(ReaderError, match="declares 994 frames but .* truncated"):
        load_motions(p)
    p = copy(datasets, CMU, tmp_path, "cutline.bvh", lambda d: d[: len(d) - 200])
    with pytest.raises(ReaderError, match="looks truncated"):
        load_motions(p)
    p = copy(datasets, CMU, tmp_path, "nohier.bvh", lambda d: b"\n".join(lines[:60]))
    with pytest.raises(ReaderError, match="ends inside the hierarchy"):
        load_motions(p)


def test_wrong_column_count_in_the_middle(datasets, tmp_path):
    def drop_field(d):
        lines = d.split(b"\n")
        lines[99] = b" ".join(lines[99].split()[:-1])
        return b"\n".join(lines)

    p = copy(datasets, MSRC, tmp_path, "cols.csv", drop_field)
    with pytest.raises(ReaderError) as e:
        load_motions(p)
    assert message(e) == f"{p}: line 100: 80 columns, expected 81 (t x0 y0 z0 w0 ... x19 y19 z19 w19)"
    assert e.value.line == 100 and e.value.source == str(p)


def test_nan_and_words_in_numbers(datasets, tmp_path):
    def put(d, old, new, line):
        lines = d.split(b"\n")
        lines[line] = lines[line].replace(old, new, 1)
        return b"\n".join(lines)

    kg_line = (datasets / KG).read_bytes().split(b"\n")[5]
    second = kg_line.split(b",")[2]
    p = copy(datasets, KG, tmp_path, "nan.csv", lambda d: put(d, b"," + second + b",", b",NaN,", 5))
    with pytest.raises(ReaderError, match="nan.csv: line 6: non-finite value"):
        load_motions(p)
    p = copy(datasets, KG, tmp_path, "word.csv", lambda d: put(d, b"," + second + b",", b",oops,", 5))
    with pytest.raises(ReaderError, match="word.csv: line 6: non-numeric value 'oops'"):
        load_motions(p)
    p = copy(datasets, MSRC, tmp_path, "inf.csv", lambda d: put(d, b" 0 ", b" inf ", 3))
    with pytest.raises(ReaderError, match="inf.csv: line 4: non-finite value 'inf'"):
        load_motions(p)
    utk_field = (datasets / UTK).read_bytes().split(b"\n")[10].split()[5]
    p = copy(datasets, UTK, tmp_path, "joints_s01_e01.txt", lambda d: put(d, utk_field, b"x1.5e", 10))
    with pytest.raises(ReaderError, match="line 11: non-numeric value 'x1.5e'"):
        load_motions(p)


def test_header_only_and_backwards_time(datasets, tmp_path):
    p = copy(datasets, KG, tmp_path, "header.csv", lambda d: d.split(b"\n")[0] + b"\n")
    with pytest.raises(ReaderError, match="no frames"):
        load_motions(p)

    def swap(d):
        lines = d.split(b"\n")
        lines[10], lines[11] = lines[11], lines[10]
        return b"\n".join(lines)

    p = copy(datasets, MSRC, tmp_path, "swap.csv", swap)
    with pytest.raises(ReaderError, match="swap.csv: line 12: timestamp .* goes backwards"):
        load_motions(p)


def test_zips_and_folders(datasets, tmp_path):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("notes.txt", "hello")
    p = tmp_path / "a.npz"
    p.write_bytes(buf.getvalue())
    with pytest.raises(ReaderError, match="a zip archive holding neither .npy arrays, PNG frames nor one UTKinect take"):
        load_motions(p)
    with pytest.raises(ReaderError, match="not a .npy array"):
        load_motions(p, format="npz")
    folder = datasets / "depth_and_skeleton" / "msr_action3d_a01_s01_e01" / "depth_png"
    assert detect_format(folder) == "depth_sequence"
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for f in sorted(folder.glob("*.png"))[:3]:
            z.writestr(f.name, f.read_bytes())
    z_path = tmp_path / "frames.zip"
    z_path.write_bytes(buf.getvalue())
    assert detect_format(z_path) == "depth_sequence"
    with pytest.raises(ReaderError, match="a folder without 16-bit PNG depth frames"):
        detect_format(tmp_path)


def test_depth_sequences_go_to_the_depth_reader(datasets):
    # the depth reader itself is tested with its own module; here: folder, zip upload and naming
    src = datasets / "depth_and_skeleton" / "msr_action3d_a01_s01_e01"
    (m,) = load_motions(src / "depth_png")
    assert m.n_frames == 54 and m.has_cloud and m.name == "high arm wave"
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.write(datasets / "depth_oni" / "frame000_depth_mm.png", "frames/000.png")  # 320x240 mm frame
        z.write(datasets / "depth_oni" / "frame000_depth_mm.png", "frames/001.png")
    (u,) = load_motions_bytes(buf.getvalue(), "standing.zip")
    assert u.n_frames == 2 and u.has_cloud and u.name == "standing" and u.source == "standing.zip"
    with pytest.raises(ReaderError, match="neither a PNG depth frame nor a skeleton"):
        bad = io.BytesIO()
        with zipfile.ZipFile(bad, "w") as z:
            z.writestr("a.png", (datasets / "depth_oni" / "frame000_depth_mm.png").read_bytes())
            z.writestr("run.exe", b"MZ")
        load_motions_bytes(bad.getvalue(), "x.zip", format="depth_sequence")


def test_latin1_text_is_read_but_random_bytes_are_not(datasets, tmp_path):
    p = copy(datasets, KG, tmp_path, "accents.csv", lambda d: d.replace(b"Raise-your-arm", "Levez-le-bras-é".encode("latin-1")))
    (m,) = load_motions(p)
    assert m.name.startswith("Levez le bras é") and m.n_frames == 167
    noise = bytes(np.random.default_rng(5).integers(0, 256, 3000, dtype=np.uint8))
    with pytest.raises(ReaderError, match="binary"):
        load_motions_bytes(noise, "n.txt", format="msrc12")



def test_a_zip_of_pngs_that_would_expand_hugely_is_refused_before_extraction():
    import io
    import zipfile

    from kinegraph.motion.io import load_motions_bytes

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:  # 80 MB of zeros packed into ~80 kB
        for k in range(2):
            zf.writestr(f"{k:03d}.png", b"\x89PNG\r\n\x1a\n" + bytes(40 * 1024 * 1024))
    with pytest.raises(ReaderError, match="would expand from .* bytes; depth PNGs do not compress like that"):
        load_motions_bytes(buf.getvalue(), "frames.zip")
