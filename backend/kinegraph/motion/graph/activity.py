"""How much a motion moves, where its active part is, and the period of its movement.

Real takes begin and end with the person standing still; a loop of standing still is the
cheapest loop of all and useless. These measures let the loop search hold the activity:

- joint movement per frame: sum over joints of ||x_f - x_{f-1}|| (metres per frame);
- the active part: the frames from the first to the last where the movement, averaged over
  about a second, reaches half of its high level (its 95th percentile);
- the period: the lag of the first strong peak of the autocorrelation of (lightly smoothed)
  joint velocities over the active part.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["joint_speed", "active_part", "movement_period", "Activity", "analyse_activity"]


def joint_speed(joints: np.ndarray, valid: np.ndarray, joint_mask: np.ndarray | None = None) -> np.ndarray:
    """Joint movement per frame.

    Parameters
    ----------
    joints : ndarray of shape (F, J, 3)
    valid : ndarray of shape (F,), bool
    joint_mask : ndarray of shape (J,), bool, optional

    Returns
    -------
    ndarray of shape (F,), float64
        ``s[f]`` = sum_k ||x_f^k - x_{f-1}^k|| over masked joints; 0 at f = 0 and wherever f or
        f - 1 is invalid.
    """
    X = np.asarray(joints, dtype=np.float64)
    if joint_mask is not None:
        X = X[:, np.asarray(joint_mask, dtype=bool)]
    v = np.asarray(valid, dtype=bool)
    s = np.zeros(len(X))
    if len(X) > 1:
        d = np.linalg.norm(np.diff(X, axis=0), axis=2).sum(axis=1)
        ok = v[1:] & v[:-1]
        s[1:] = np.where(ok, d, 0.0)
    return s


def _moving_mean(x: np.ndarray, w: int) -> np.ndarray:
    w = max(1, int(w))
    c = np.concatenate(([0.0], np.cumsum(x)))
    F = len(x)
    lo = np.clip(np.arange(F) - w // 2, 0, F)
    hi = np.clip(np.arange(F) - w // 2 + w, 0, F)
    return (c[hi] - c[lo]) / np.maximum(hi - lo, 1)


def active_part(speed: np.ndarray, fps: float, *, level_fraction: float = 0.5) -> tuple[int, int]:
    """First and last frame (inclusive) of the part of a motion that moves.

    Parameters
    ----------
    speed : ndarray of shape (F,)
        ``joint_speed`` of the motion.
    fps : float
        Frame rate; the movement is averaged over one second.
    level_fraction : float
        A frame is active where the averaged movement reaches this fraction of its 95th percentile.
    """
    F = len(speed)
    if F == 0:
        return 0, -1
    sm = _moving_mean(speed, int(round(fps)))
    hi = np.percentile(sm, 95)
    if hi <= 0:
        return 0, F - 1
    idx = np.flatnonzero(sm >= level_fraction * hi)
    return int(idx[0]), int(idx[-1])


def movement_period(
    joints: np.ndarray,
    valid: np.ndarray,
    span: tuple[int, int],
    *,
    min_lag: int,
    max_lag: int,
    joint_mask: np.ndarray | None = None,
    min_correlation: float = 0.2,
) -> int | None:
    """Period of the movement in frames, or None when the active part does not repeat.

    The joint positions of ``span`` are smoothed over 5 frames, differentiated, and the
    autocorrelation of the velocities (summed over joints and axes, normalised by the overlap)
    is searched for its first strong peak after its first zero crossing: the first local maximum
    within 80 % of the highest peak in ``min_lag .. max_lag``.

    Parameters
    ----------
    joints : ndarray of shape (F, J, 3)
    valid : ndarray of shape (F,), bool
    span : (first, last) frames, inclusive
    min_lag, max_lag : int
        Lags searched, frames.
    joint_mask : ndarray of shape (J,), bool, optional
    min_correlation : float
        Peaks below this normalised correlation do not count.
    """
    a, b = span
    X = np.asarray(joints[a : b + 1], dtype=np.float64)
    if joint_mask is not None:
        X = X[:, np.asarray(joint_mask, dtype=bool)]
    v = np.asarray(valid[a : b + 1], dtype=bool)
    n = len(X)
    if n < 8:
        return None
    X = X.reshape(n, -1)
    # fill untracked frames with the previous tracked pose so they add no velocity
    if not v.all():
        if not v.any():
            return None
        idx = np.where(v, np.arange(n), 0)
        np.maximum.accumulate(idx, out=idx)
        first = int(np.flatnonzero(v)[0])
        idx[:first] = first
        X = X[idx]
    k = np.ones(5) / 5
    Xs = np.stack([np.convolve(np.pad(X[:, c], 2, mode="edge"), k, mode="valid") for c in range(X.shape[1])], axis=1)
    V = np.diff(Xs, axis=0)
    V -= V.mean(axis=0)
    m = len(V)
    size = 1 << int(np.ceil(np.log2(2 * m)))
    spec = np.fft.rfft(V, n=size, axis=0)
    ac = np.fft.irfft((spec * spec.conj()).real, n=size, axis=0)[:m].sum(axis=1)
    if ac[0] <= 0:
        return None
    ac = ac / (m - np.arange(m)) / (ac[0] / m)
    max_lag = min(max_lag, int(m * 0.8))
    if max_lag <= max(min_lag, 2):
        return None
    neg = np.flatnonzero(ac[1 : max_lag + 1] < 0)
    if neg.size == 0:
        return None
    lo = max(min_lag, int(neg[0]) + 1)
    seg = ac[lo : max_lag + 1]
    if seg.size < 3:
        return None
    peaks = [i for i in range(1, len(seg) - 1) if seg[i] >= seg[i - 1] and seg[i] >= seg[i + 1]]
    peaks = [i for i in peaks if seg[i] >= min_correlation]
    if not peaks:
        return None
    top = max(seg[i] for i in peaks)
    for i in peaks:
        if seg[i] >= 0.8 * top:
            return lo + i
    return None


@dataclass(frozen=True)
class Activity:
    """Activity figures of one motion.

    Attributes
    ----------
    speed : ndarray of shape (F,)
        Joint movement per frame (metres per frame, summed over joints).
    active : (int, int)
        First and last frame of the active part, inclusive.
    active_level : float
        Mean movement per frame over the active part.
    period : int or None
        Period of the movement in frames.
    """

    speed: np.ndarray
    active: tuple[int, int]
    active_level: float
    period: int | None

    def mean_speed(self, first: int, last: int) -> float:
        """Mean movement per frame over frames first..last inclusive."""
        return float(self.speed[first : last + 1].mean()) if last >= first else 0.0


def analyse_activity(
    joints: np.ndarray,
    valid: np.ndarray,
    fps: float,
    *,
    joint_mask: np.ndarray | None = None,
    min_period: int = 2,
    max_period: int = 300,
) -> Activity:
    """Speed, active part, active level and period of one motion (see the module docstring)."""
    s = joint_speed(joints, valid, joint_mask)
    a, b = active_part(s, fps)
    level = float(s[a + 1 : b + 1].mean()) if b > a else 0.0
    period = movement_period(joints, valid, (a, b), min_lag=min_period, max_lag=max_period, joint_mask=joint_mask)
    return Activity(speed=s, active=(a, b), active_level=level, period=period)
