"""Tracking at the rate the tracker keeps: skeletons between tracked frames are interpolated,
marked inferred (joint_conf 1), in camera order; implausible bones are dropped. (The real
MediaPipe run is in test_mediapipe_photo.py; here the tracker is the synthetic actor's own
skeleton behind a gate the test opens, so that which frames get tracked is decided by the test.)"""

from __future__ import annotations

import threading
import time

import numpy as np

from kinegraph_capture.frames import Frame
from kinegraph_capture.sources.synthetic import SyntheticParams, skeleton_at
from kinegraph_capture.trackers import AsyncTracker, SkeletonInterpolator, drop_implausible

P = SyntheticParams()


def _skel(i: int) -> tuple[np.ndarray, np.ndarray]:
    return skeleton_at(i / 30.0, P), np.full(20, 2, np.uint8)


def test_frames_between_tracked_ones_are_interpolated_and_marked_inferred():
    it = SkeletonInterpolator(20, max_gap_s=0.5)
    for i in range(8):
        it.add(i, i * 33_333, f"frame {i}", submitted=i in (0, 3, 6))
    assert it.pop_ready() == []                      # nothing known yet
    j3, c3 = _skel(3)
    c3[7] = 0                                        # HandLeft lost on frame 3
    it.tracked(3, j3, c3)
    assert it.pop_ready() == []                      # frame 0 still unanswered: order is kept
    it.tracked(0, *_skel(0))
    ready = it.pop_ready()
    assert [r[0] for r in ready] == ["frame 0", "frame 1", "frame 2", "frame 3"]
    (_, j0, c0), (_, j1, c1), (_, j2, c2), (_, jj3, cc3) = ready
    assert c0.tolist() == [2] * 20 and cc3[7] == 0 and cc3[0] == 2
    keep = np.arange(20) != 7
    assert np.allclose(j1[keep], (j0 + (j3 - j0) / 3)[keep], atol=1e-4)
    assert np.allclose(j2[keep], (j0 + 2 * (j3 - j0) / 3)[keep], atol=1e-4)
    assert c1[keep].tolist() == [1] * 19 and c1[7] == 0 and j1[7].tolist() == [0, 0, 0]
    it.tracked(6, *_skel(6))
    rest = it.flush()
    assert [r[0] for r in rest] == ["frame 4", "frame 5", "frame 6", "frame 7"]
    assert rest[0][2].max() == 1 and rest[2][2].max() == 2 and rest[3][2].max() == 0   # 7: after the last
    assert it.counts == {"tracked": 3, "interpolated": 4, "none": 1}


def test_a_gap_longer_than_the_limit_is_not_interpolated():
    it = SkeletonInterpolator(20, max_gap_s=0.1)
    for i in range(6):
        it.add(i, i * 33_333, i, submitted=i in (0, 5))
    it.tracked(0, *_skel(0))
    it.tracked(5, *_skel(5))
    out = it.flush()
    assert [o[2].max() for o in out] == [2, 0, 0, 0, 0, 2]


def test_async_tracker_tracks_the_newest_frame_whenever_it_is_free():
    gate, started = threading.Event(), threading.Event()
    seen = []

    def slow_lifter(f: Frame):
        seen.append(f.index)
        started.set()
        if f.index == 0:
            assert gate.wait(60)
        return _skel(f.index)

    tr = AsyncTracker(slow_lifter, 20)
    frames = [Frame(i, i * 33_333, np.zeros((4, 4), np.uint16)) for i in range(7)]
    out = tr.push(frames[0], 0)                      # free: frame 0 goes to the tracker
    out += tr.push(frames[1], 1) + tr.push(frames[2], 2)   # busy: these wait for interpolation
    assert started.wait(60)
    assert out == [] and seen == [0]
    gate.set()
    deadline = time.monotonic() + 60
    while tr._done.empty() and time.monotonic() < deadline:   # the tracker answers frame 0
        time.sleep(0.01)
    out += tr.push(frames[3], 3)                     # frame 0 ready; frame 3 goes to the tracker
    out += tr.push(frames[4], 4)
    out += tr.finish()
    tr.close()
    order = [o[0] for o in out]
    assert order == [0, 1, 2, 3, 4] and seen[:2] == [0, 3]
    kinds = [int(o[2].max()) for o in out]
    assert kinds[0] == 2 and kinds[3] == 2 and kinds[1] == kinds[2] == 1
    assert tr.stats.tracked + tr.stats.interpolated + tr.stats.without == 5 and len(tr.stats.seconds) >= 2


def test_bones_longer_than_a_person_are_dropped_from_the_hips_outwards():
    j, c = _skel(0)
    j, c = j.copy(), c.copy()
    assert drop_implausible(j, c) == 0               # the actor is a plausible person
    j[9, 2] += 1.5                                   # right elbow lifted onto the wall behind
    assert drop_implausible(j, c) == 1
    assert c[9] == 0 and c[10] == 2 and j[9].tolist() == [0, 0, 0]   # its wrist is kept, unjudged
