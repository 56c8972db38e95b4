"""Upload with reader options (issue 18): the reading is reported, overrides work, bad values are
refused naming the option and nothing is stored."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from factories import auth

DATA = Path(__file__).resolve().parents[1] / "motion" / "io" / "data"


def post(client, name: str, data: bytes, query: str = ""):
    return client.post(f"/api/v1/motions{query}", files={"file": (name, data, "application/octet-stream")}, headers=auth())


def stored(client) -> int:
    return client.get("/api/v1/motions", headers=auth()).json()["total"]


def test_upload_reports_what_was_inferred_and_options_override(client):
    data = (DATA / "video2bvh_cxk_zup_mm.bvh").read_bytes()
    r = post(client, "cxk.bvh", data)
    assert r.status_code == 201, r.text
    reading = r.json()[0]["reading"]
    assert (reading["format"], reading["unit"], reading["up_axis"], reading["unit_by"], reading["up_by"]) == ("bvh", "mm", "z", "skeleton", "skeleton")
    assert 1.2 <= reading["height_m"] <= 2.1
    r = post(client, "cxk.bvh", data, "?unit_scale=0.001&up=z")
    assert r.status_code == 201, r.text
    reading = r.json()[0]["reading"]
    assert (reading["unit"], reading["unit_by"], reading["up_by"]) == ("given", "option unit_scale", "option up")
    assert stored(client) == 2
    # a listing carries no reading (it is the upload's answer)
    assert client.get("/api/v1/motions", headers=auth()).json()["items"][0]["reading"] is None


@pytest.mark.parametrize("query,option", [
    ("?unit_scale=furlong", "unit_scale"),
    ("?unit_scale=-2", "unit_scale"),
    ("?up=sideways", "up"),
    ("?body=2", "body"),  # a BVH file has one body: the option does not apply
])
def test_bad_reader_options_are_422_naming_the_option_and_store_nothing(client, query, option):
    r = post(client, "bio.bvh", (DATA / "biovision_example.bvh").read_bytes(), query)
    assert r.status_code == 422, r.text
    assert re.search(rf"\b{option}\b", r.json()["detail"]), r.json()["detail"]
    assert stored(client) == 0


def test_an_option_the_format_does_not_take_names_it_and_the_formats_options(client):
    from tests_data import msrc12_text

    r = post(client, "P1_1_1_p06.csv", msrc12_text(30), "?unit_scale=cm")
    assert r.status_code == 422
    assert r.json()["detail"] == ("P1_1_1_p06.csv: format 'msrc12' has no option unit_scale; its options: none; "
                                  "leave it unset for this file")
    assert stored(client) == 0


def test_a_file_whose_unit_cannot_be_told_names_the_option_and_where(client):
    text = re.sub(r"OFFSET\s+[-\d.]+\s+[-\d.]+\s+[-\d.]+", "OFFSET 0 0 0", (DATA / "biovision_example.bvh").read_text())
    head, _ = text.split("Frame Time: 0.033333\n")
    flat = (head + "Frame Time: 0.033333\n" + (" ".join(["0"] * 57) + "\n") * 2).encode()
    r = post(client, "flat.bvh", flat)
    assert r.status_code == 422 and "POST /motions?unit_scale=cm" in r.json()["detail"]
    assert stored(client) == 0
    assert post(client, "flat.bvh", flat, "?unit_scale=cm").status_code == 201


def ntu_of(x1, extra_bodies=0):
    """An NTU RGB+D .skeleton text of Kinect v1 joints (F, 20, 3) in the Kinect v2 layout, with
    ``extra_bodies`` more people standing still 1 m apart each."""
    import numpy as np

    from kinegraph.motion.joints import KINECT_V1_NAMES, KINECT_V2_NAMES

    alias = {"HipCenter": "SpineBase", "Spine": "SpineMid", "ShoulderCenter": "SpineShoulder"}
    x2 = np.zeros((len(x1), 25, 3))
    for k, n in enumerate(KINECT_V1_NAMES):
        x2[:, KINECT_V2_NAMES.index(alias.get(n, n))] = x1[:, k]
    out = [str(len(x1))]
    for f in range(len(x1)):
        bodies = [x2[f]] + [x2[0] + [1.0 + b, 0, 0] for b in range(extra_bodies)]
        out.append(str(len(bodies)))
        for b, x in enumerate(bodies):
            out += [f"{7000 + b} 0 1 1 1 1 0 0.0 0.0 2", "25"]
            out += [" ".join(f"{v:.6f}" for v in x[j]) + " 0 0 0 0 1 0 0 0 2" for j in range(25)]
    return ("\n".join(out) + "\n").encode()


def test_a_file_of_several_people_gives_the_main_actor_or_everyone(client):
    from kinegraph.motion.io import load_motion

    x1 = load_motion(DATA / "bvhpython_mocapbank.bvh").to_kinect_v1().joints[:30]
    data = ntu_of(x1, extra_bodies=2)
    r = post(client, "S001C001P001R001A050.skeleton", data)
    assert r.status_code == 201, r.text
    (row,) = r.json()
    assert row["joint_set"] == "kinect_v2" and row["reading"]["body_id"] == "7000" and row["reading"]["bodies"] == 3
    r = post(client, "S001C001P001R001A050.skeleton", data, "?body=all")
    assert [m["name"] for m in r.json()] == [f"S001C001P001R001A050: body {k}" for k in range(3)]
    r = post(client, "S001C001P001R001A050.skeleton", data, "?body=5")
    assert r.status_code == 422 and "body: 5 asked for, but the file tracks 3 bodies" in r.json()["detail"]
    assert stored(client) == 4
