"""Unit and up-axis inference (motion/io/units.py) on real skeletons, turned and scaled."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kinegraph.motion.io import load_motion, load_motions
from kinegraph.motion.io import units
from kgtest import dataset_path

DATA = Path(__file__).parent / "data"
V1 = tuple(range(20))


def kinect_takes():
    """Real Kinect v1 takes of five adults (Kinder-Gator p565/p577, MSRC-12 p06/p19, UTKinect s01)."""
    kg = dataset_path("kinect_v1", "kindergator")
    files = [sorted(kg.glob("POSE-p565_06*.csv"))[0], sorted(kg.glob("POSE-p577_19*.csv"))[0],
             dataset_path("kinect_v1", "msrc12", "P1_1_1_p06.csv"), dataset_path("kinect_v1", "msrc12", "P1_1_1_p19.csv")]
    out = [load_motion(f) for f in files]
    out.append(load_motions(dataset_path("kinect_v1", "utkinect", "joints_s01_e01.txt"), labels=False)[0])
    return [m.joints[m.valid].astype(np.float64) for m in out]


def bvh_skeletons():
    files = sorted(DATA.glob("*.bvh")) + [dataset_path("bvh", "cmu", "131_01.bvh"),
                                           dataset_path("bvh", "bandai_namco", "dataset-1_walk_normal_001.bvh")]
    return [load_motion(f) for f in files]


def test_typical_lengths_are_the_medians_of_the_real_adults():
    """The documented calibration: each ruler's typical length is within 6 % of the median over
    the eleven real adult skeletons (five Kinect v1 people, six BVH exporters)."""
    per = {m.name: [] for m in units.MEASURES}
    for x in kinect_takes():
        for k, v in units.measure(x, V1).items():
            per[k].append(v)
    for m in bvh_skeletons():  # in their own joint layout: a joint the file lacks measures nothing
        for k, v in units.measure(m.joints.astype(np.float64), m.joint_set_obj.to_v1).items():
            per[k].append(v)
    for meas in units.MEASURES:
        med = float(np.median(per[meas.name]))
        print(f"\n{meas.name}: median {med:.3f} m over {len(per[meas.name])} skeletons (typical {meas.typical_m})")
        assert len(per[meas.name]) >= 10
        assert abs(med / meas.typical_m - 1) < 0.06


@pytest.mark.parametrize("unit,scale", [(u, s) for u, s in units.UNITS])
def test_every_unit_is_recovered_from_real_kinect_skeletons(unit, scale):
    for x in kinect_takes():
        got, s, ev = units.infer_unit(x / scale, V1)
        assert (got, s) == (unit, scale) and not ev["ambiguous"], ev


@pytest.mark.parametrize("up", ["y", "z", "x", "-y", "-z", "-x"])
def test_up_axis_recovered_whichever_way_a_real_take_stands(up):
    """A real y-up take turned so that its up is ``up``; inferred, then turned back exactly."""
    x = kinect_takes()[0]
    to_file = {"y": Rotation.identity(), "z": Rotation.from_euler("x", 90, degrees=True),
               "-z": Rotation.from_euler("x", -90, degrees=True), "x": Rotation.from_euler("z", -90, degrees=True),
               "-x": Rotation.from_euler("z", 90, degrees=True), "-y": Rotation.from_euler("x", 180, degrees=True)}[up]
    f = to_file.apply(x.reshape(-1, 3)).reshape(x.shape)
    got, ev = units.infer_up(f, V1)
    assert got == up and ev["dominance"] > 0.9
    np.testing.assert_allclose(units.to_y_up(f, got), x, atol=1e-9)


def test_to_y_up_is_a_proper_rotation_for_every_axis():
    rng = np.random.default_rng(0)
    p = rng.normal(size=(4, 3))
    for up in ("y", "z", "x", "-y", "-z", "-x"):
        M = units.to_y_up(np.eye(3), up).T  # columns: images of the unit vectors
        assert np.linalg.det(M) == pytest.approx(1.0)
        e = {"x": 0, "y": 1, "z": 2}[up[-1]]
        axis = np.zeros(3)
        axis[e] = -1.0 if up.startswith("-") else 1.0
        np.testing.assert_allclose(units.to_y_up(axis, up), [0, 1, 0], atol=1e-12)
        np.testing.assert_allclose(units.to_y_up(p, up), p @ M.T, atol=1e-12)


def test_the_median_ignores_one_odd_ruler():
    """A long neck bone (trunk x 1.8) cannot move the decision: the others outweigh it."""
    x = kinect_takes()[0].copy()
    x[:, 2] = x[:, 0] + 1.8 * (x[:, 2] - x[:, 0])
    got, _, ev = units.infer_unit(x * 100, V1)
    assert got == "cm" and ev["measures"]["trunk"]["implied_scale"] < 0.0065


@pytest.mark.parametrize("value,parsed", [("cm", ("cm", 0.01)), ("MM", ("mm", 0.001)), (0.05, ("given", 0.05)),
                                          ("0.0254", ("given", 0.0254)), ("auto", None), (None, None)])
def test_parse_unit(value, parsed):
    assert units.parse_unit(value) == parsed


def test_untracked_joints_do_not_measure():
    x = kinect_takes()[0].copy()
    x[::3, 13] = np.nan  # the left knee lost in a third of the frames
    a = units.measure(x, V1)["legs"]
    b = units.measure(kinect_takes()[0], V1)["legs"]
    assert a == pytest.approx(b, rel=0.03)
