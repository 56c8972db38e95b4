"""Where the 0.08 m per joint transition/loop threshold sits on real Kinect v1 recordings.

The paper names a threshold on DistMotion but gives no value; 0.08 m per joint
(``TransitionParams.max_cost_per_joint``, ``LoopParams.max_cost_per_joint`` of the default
preset) is the product's. These tests measure DistMotion per joint (Eq. 2, window N = 5 at
30 fps, divided by the joints used; "aligned" = after the floor alignment of
``align.aligned_dist_motion``) on the shared sessions for three kinds of pairs:

* the same movement phase: consecutive repetitions (MSRC-12 P1_1_1_p06 and p19, the repeated
  Kinder-Gator exercises), the rest stance at the start and at the end of each Kinder-Gator take,
  and the same exercise performed by the two Kinder-Gator adults;
* visibly different poses: arms overhead against arms down (MSRC-12), and each Kinder-Gator
  exercise's extreme pose against its rest stance;
* Kinect v1 noise: frame-to-frame jitter of a person standing still, and DistMotion between two
  windows of the same still stance.

Run with -s to print the figures quoted in backend/docs/method.md ("The 0.08 m per joint
threshold").
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import find_peaks

from kgtest import dataset_path
from kinegraph.motion.graph.activity import analyse_activity
from kinegraph.motion.graph.align import aligned_dist_motion
from kinegraph.motion.graph.distance import dist_motion
from kinegraph.motion.io import load_motions
from kinegraph.motion.resample import resample

THRESHOLD = 0.08  # m per joint, both presets' transition threshold and the default's loop limit
N = 5  # DistMotion window half-width (GraphParams.window)
FPS = 30.0  # the graph rate (GraphParams.fps)

EXERCISES = {  # Kinder-Gator file tag -> short name
    "06-Raise-your-arm": "raise arm", "10-Put-your-hands-on-your-hips-and-lean": "lean",
    "12-Put-your-hands-on-your-hips-and-twist": "twist", "13-Touch-your-toes": "touch toes",
    "14-Do-a-forward-lunge": "lunge", "15-Lift-your-leg": "leg lift", "17-Walk-in-place": "walk in place",
    "19-Run-in-place": "run in place", "23-Do-two-jumping-jacks": "jumping jacks",
}
REPEATED = ("twist", "walk in place", "run in place", "jumping jacks")  # a movement done several times
WHOLE_BODY = ("touch toes", "lunge", "jumping jacks")  # extreme pose: trunk bent, step taken or both arms up
ONE_LIMB = ("raise arm", "lean", "twist", "leg lift")  # extreme pose: one limb or the trunk's lean


def _load(path):
    m = load_motions(path)[0].to_kinect_v1()
    if abs(m.fps - FPS) > 1e-6 * FPS:  # as pipeline.build_graph prepares motions
        m = resample(m, FPS)
    return m


def _raw(a, b):
    """Full DistMotion matrix per joint, (Fa, Fb), inf where undefined."""
    mask = a.joint_present & b.joint_present
    return dist_motion(a.joints, a.valid, b.joints, b.valid, N, mask) / mask.sum()


def _aligned(a, b, rows, cols):
    """Floor-aligned DistMotion per joint of frames rows of a against cols of b."""
    mask = a.joint_present & b.joint_present
    d, _, _ = aligned_dist_motion(a.joints, a.valid, b.joints, b.valid, N, mask,
                                  np.asarray(rows, np.int64), np.asarray(cols, np.int64))
    return d / mask.sum()


def _pct(x, ps=(50, 90, 100)):
    return " / ".join(f"{v:.3f}" for v in np.percentile(x, ps))


def _under(x):
    """Shares under 0.05, 0.08 and 0.12 m per joint: how the choice would move the figures."""
    x = np.asarray(x)
    return " / ".join(f"{(x < t).mean():.0%}" for t in (0.05, THRESHOLD, 0.12)) + " under 0.05 / 0.08 / 0.12"


@pytest.fixture(scope="module")
def msrc():
    return {t: _load(dataset_path("kinect_v1", "msrc12", f"P1_1_1_{t}.csv")) for t in ("p06", "p19")}


@pytest.fixture(scope="module")
def kindergator():
    folder = dataset_path("kinect_v1", "kindergator")
    out = {}
    for person in ("p565", "p577"):
        for tag, name in EXERCISES.items():
            files = sorted(folder.glob(f"POSE-{person}_{tag}*.csv"))
            assert len(files) == 1, f"{person} {tag}: {files}"
            out[person, name] = _load(files[0])
    return out


def _hand_height(m):
    j = m.joints.astype(float)
    return np.convolve((j[:, 7, 1] + j[:, 11, 1]) / 2, np.ones(5) / 5, mode="same")


def _next_repetition_best(m, period_at, frames, *, aligned):
    """For each frame p, the least DistMotion per joint to a frame q in [p + T/2, p + 3T/2)."""
    frames = np.asarray(frames)
    qs = np.arange(m.n_frames)
    d = _aligned(m, m, frames, qs) if aligned else _raw(m, m)[frames]
    out = []
    for i, p in enumerate(frames):
        t = period_at(p)
        row = d[i, p + t // 2 : min(p + (3 * t) // 2, m.n_frames)]
        if row.size and np.isfinite(row).any():
            out.append(float(row[np.isfinite(row)].min()))
    return np.array(out)


def _rest_frames(m):
    """Start and end rest stance of a Kinder-Gator take (frames whose whole window is inside).

    The takes begin with a calibration pose (arms spread), drop the arms, stand, exercise and
    stand again until the end: start = the second after the hands first come down beside the
    hips, end = the last second.
    """
    j = m.joints.astype(float)
    hand = (j[:, 7, 1] + j[:, 11, 1]) / 2 - j[:, 0, 1]
    spread = np.linalg.norm(j[:, 7] - j[:, 11], axis=1)
    down = np.flatnonzero((hand < -0.2) & (spread < 0.6))[0]
    start = np.arange(max(down, N), down + int(FPS))
    end = np.arange(m.n_frames - N - int(FPS), m.n_frames - N)
    return start, end


# ------------------------------------------------------------------------------ same phase
def test_consecutive_repetitions_of_msrc12_arm_lifts_match_under_the_threshold(msrc):
    """Every frame against its best match one repetition later (peaks of hand height delimit them)."""
    shares = {}
    for take, m in msrc.items():
        peaks, _ = find_peaks(_hand_height(m), prominence=0.4)
        assert len(peaks) >= 8
        gaps = np.diff(peaks)
        # frames of repetition k (half-way between peaks on each side), period = the peak gap after it
        bounds = np.concatenate([[max(N, peaks[0] - gaps[0] // 2)], (peaks[:-1] + peaks[1:]) // 2])
        frames = np.arange(bounds[0], bounds[-1])
        rep = np.searchsorted(bounds, frames, side="right") - 1
        period = lambda p: int(gaps[min(rep[p - bounds[0]], len(gaps) - 1)])
        raw = _next_repetition_best(m, period, frames, aligned=False)
        ali = _next_repetition_best(m, period, frames, aligned=True)
        shares[take] = ((raw < THRESHOLD).mean(), (ali < THRESHOLD).mean())
        hip = m.joints[peaks, 0].astype(float)
        print(f"\nMSRC-12 {take}: {len(frames)} frames vs the next repetition: best match per joint "
              f"p50/p90/max raw {_pct(raw)} ({_under(raw)}), aligned {_pct(ali)} ({_under(ali)}); "
              f"hips at the peaks span {np.ptp(hip[:, 0]):.2f} m in x, {np.ptp(hip[:, 2]):.2f} m in z")
    assert shares["p06"][0] >= 0.9 and shares["p06"][1] >= 0.9
    # p19 steps about between repetitions (hips move 0.3 m in z): in place only a third match,
    # with the floor offset removed nearly all do
    assert shares["p19"][0] < 0.5
    assert shares["p19"][1] >= 0.85


def test_repeated_kindergator_exercises_match_their_next_repetition(kindergator):
    pooled_raw, pooled_ali = [], []
    for (person, name), m in sorted(kindergator.items()):
        if name not in REPEATED:
            continue
        act = analyse_activity(m.joints, m.valid, m.fps, min_period=15, max_period=150)
        if act.period is None:  # no repetition found (p577 walk in place, p565 run in place)
            print(f"\n{person} {name}: no period")
            continue
        t = act.period
        a, b = act.active
        frames = np.arange(max(a, N), b - (3 * t) // 2)
        raw = _next_repetition_best(m, lambda p: t, frames, aligned=False)
        ali = _next_repetition_best(m, lambda p: t, frames, aligned=True)
        pooled_raw.append(raw)
        pooled_ali.append(ali)
        print(f"\n{person} {name}: period {t}, {len(frames)} frames vs the next repetition: p50/p90/max "
              f"raw {_pct(raw)} ({(raw < THRESHOLD).mean():.0%} < {THRESHOLD}), aligned {_pct(ali)} ({(ali < THRESHOLD).mean():.0%})")
    raw, ali = np.concatenate(pooled_raw), np.concatenate(pooled_ali)
    print(f"\npooled over {len(pooled_raw)} takes: raw {_under(raw)}, aligned {_under(ali)}")
    assert len(pooled_raw) >= 5
    assert (raw < THRESHOLD).mean() >= 0.85 and (ali < THRESHOLD).mean() >= 0.9


def test_rest_stance_at_the_start_matches_the_rest_stance_at_the_end(kindergator):
    """Each end-rest frame's best match among the start-rest frames of the same take."""
    med_raw, med_ali, pooled = [], [], []
    for (person, name), m in sorted(kindergator.items()):
        start, end = _rest_frames(m)
        raw = _raw(m, m)[np.ix_(end, start)].min(axis=1)
        ali = _aligned(m, m, end, start).min(axis=1)
        med_raw.append(np.median(raw))
        med_ali.append(np.median(ali))
        pooled.append(ali)
        print(f"\n{person} {name}: rest {start[0]}..{start[-1]} vs {end[0]}..{end[-1]}: best match median raw "
              f"{med_raw[-1]:.3f}, aligned {med_ali[-1]:.3f} (max {ali.max():.3f})")
    ali = np.concatenate(pooled)
    print(f"\n18 takes: median best match raw {_pct(med_raw, (0, 50, 100))} (min/median/max over takes), aligned "
          f"{_pct(med_ali, (0, 50, 100))}; aligned frames {_under(ali)}")
    assert max(med_ali) < THRESHOLD  # every take's rest stances match once the floor offset is removed
    assert (ali < THRESHOLD).mean() >= 0.9 and np.median(med_ali) < 0.5 * THRESHOLD
    # in place most match too; the person ends a step away after some (lunge: 0.18 m per joint)
    assert np.median(med_raw) < THRESHOLD


def test_the_same_exercise_by_two_people_does_not_match_under_the_threshold(kindergator):
    """Not a same-phase pair for DistMotion: positions, not angles, are compared, and the two
    adults differ in size (head to feet 1.51 m and 1.64 m)."""
    medians = {}
    for name in EXERCISES.values():
        a, b = kindergator["p565", name], kindergator["p577", name]
        (a0, a1), (b0, b1) = (analyse_activity(m.joints, m.valid, m.fps).active for m in (a, b))
        rows = np.arange(max(a0, N), min(a1, a.n_frames - N))
        cols = np.arange(max(b0, N), min(b1, b.n_frames - N))
        best = _aligned(a, b, rows, cols).min(axis=1)
        medians[name] = float(np.median(best))
        print(f"\np565 vs p577 {name}: best aligned match per frame p50/p90/max {_pct(best)} ({(best < THRESHOLD).mean():.0%} < {THRESHOLD})")
    height = {p: np.median([np.median(m.joints[:, 3, 1] - (m.joints[:, 15, 1] + m.joints[:, 19, 1]) / 2)
                            for (q, _), m in kindergator.items() if q == p]) for p in ("p565", "p577")}
    print(f"\nhead above feet: p565 {height['p565']:.2f} m, p577 {height['p577']:.2f} m")
    assert sum(v > THRESHOLD for v in medians.values()) >= 7
    assert height["p577"] - height["p565"] > 0.08


# ------------------------------------------------------------------------------ different poses
def test_arms_overhead_and_arms_down_are_far_above_the_threshold(msrc):
    for take, m in msrc.items():
        h = _hand_height(m)
        v = m.valid
        up = np.flatnonzero(v & (h >= np.percentile(h[v], 90)))
        down = np.flatnonzero(v & (h <= np.percentile(h[v], 10)))
        d = _raw(m, m)[np.ix_(up, down)]
        d = d[np.isfinite(d)]
        print(f"\nMSRC-12 {take}: arms overhead vs arms down, {d.size} pairs: per joint min {d.min():.3f}, "
              f"p5 {np.percentile(d, 5):.3f}, median {np.median(d):.3f}")
        assert (d > THRESHOLD).mean() >= 0.99 and np.percentile(d, 5) > 2 * THRESHOLD


def test_exercise_extremes_against_the_rest_stance(kindergator):
    """The extreme pose of each take (farthest from its end rest stance) against that stance."""
    by_kind = {"whole": [], "one": [], "legs": []}
    for (person, name), m in sorted(kindergator.items()):
        start, end = _rest_frames(m)
        j = m.joints.astype(float)
        far = np.linalg.norm(j - j[end].mean(axis=0), axis=2).mean(axis=1)
        far[: start[-1]] = 0.0
        far[end[0] - N :] = 0.0
        e = int(np.argmax(far))
        ext = np.arange(e - 2, e + 3)
        raw = float(np.min(_raw(m, m)[np.ix_(ext, end)]))
        ali = float(np.min(_aligned(m, m, ext, end)))
        kind = "whole" if name in WHOLE_BODY else "one" if name in ONE_LIMB else "legs"
        by_kind[kind].append(ali)
        print(f"\n{person} {name} ({kind}): extreme at frame {e} vs the rest stance: raw {raw:.3f}, aligned {ali:.3f} per joint")
    for k, v in by_kind.items():
        print(f"\n{k}: aligned min/median/max {_pct(v, (0, 50, 100))}")
    assert min(by_kind["whole"]) > 2 * THRESHOLD  # trunk bent, a step taken, both arms up: far above
    # one limb raised, or the trunk leant or turned, is about the threshold: a move of one limb
    # by ~0.5 m is the size of change 0.08 m per joint stands for
    assert 0.5 * THRESHOLD < np.median(by_kind["one"]) < 2 * THRESHOLD
    # walking or running on the spot moves a knee and a foot at a time: below the threshold
    assert np.median(by_kind["legs"]) < THRESHOLD


# ------------------------------------------------------------------------------ noise
def test_kinect_noise_of_a_person_standing_still_is_far_below_the_threshold(msrc, kindergator):
    """Still = mean joint movement under 5 mm per frame over the 15 frames around."""
    jitter, same = [], []
    for m in list(msrc.values()) + list(kindergator.values()):
        j = m.joints.astype(float)
        move = np.zeros(m.n_frames)
        move[1:] = np.linalg.norm(np.diff(j, axis=0), axis=2).mean(axis=1)
        still = (np.convolve(move, np.ones(15) / 15, mode="same") < 0.005) & m.valid
        still[1:] &= m.valid[:-1]
        f = np.flatnonzero(still[1:]) + 1
        jitter.append(np.linalg.norm(j[f] - j[f - 1], axis=2))
        d = _raw(m, m)
        for p in range(N + 10, m.n_frames - N):  # two windows of one still stance, 10 frames apart
            if still[p - 10 - N + 1 : p + N + 1].all():
                same.append(d[p, p - 10])
    jitter, same = np.concatenate(jitter), np.array(same)
    hands = jitter[:, [7, 11]]
    print(f"\nstill frames {len(jitter)}: frame-to-frame joint movement median {np.median(jitter) * 1000:.1f} mm, "
          f"p95 {np.percentile(jitter, 95) * 1000:.1f} mm (hands median {np.median(hands) * 1000:.1f}, p95 "
          f"{np.percentile(hands, 95) * 1000:.1f} mm)")
    print(f"\nstill window vs the same stance 10 frames earlier, {len(same)} pairs: per joint p50/p95/max "
          f"{_pct(same, (50, 95, 100))}")
    assert len(same) >= 100
    assert np.median(jitter) < 0.005
    assert np.percentile(same, 95) < 0.5 * THRESHOLD and same.max() < THRESHOLD
