"""Key frames of a dense recording: the states where the cloth has settled after a change.

A person folding moves the cloth, then lets go; the states worth ranking are the still
ones in between. :class:`KeyframeDetector` finds them from the fluents of every frame:

1. Per fluent, the frame-to-frame change is divided by the noise level, estimated
   robustly as 1.4826 x the median absolute change (most frames of a demonstration are
   still, so the median change is sensor noise): over the whole recording, and over a
   window of ``4 min_still + 1`` frames, whose local level is used when it is higher, up
   to ``local_noise`` times the recording's (a small, far or nearly square cloth
   measures noisier than a spread one). A floor of ``relative_floor`` x the fluent's
   5-95 % range keeps a noise-free recording from dividing by zero.
2. The motion score of a frame is the root mean square of the normalised changes of
   the fluents after a running median over ``median_window`` frames (which keeps the
   step a fold makes and drops a measurement flickering between two readings), maxed
   over ``smooth`` frames either side; a frame is still when the score is at most
   ``threshold``. Sensor noise gives 1 to 2 (more for a nearly square cloth, whose axes
   wobble), a fold tens. A frame the extractor failed on (NaN row, e.g. arms hiding the
   cloth) counts as moving.
3. A settled state is a run of at least ``min_still`` still frames. Its key frame is the
   run's middle frame: furthest from the hands that arrive and leave.
4. Consecutive runs whose median fluents differ by no more than ``threshold`` (same
   units) are one state (a hand passed without folding); the first run is kept.

The recordings pipeline detects on ``DETECTION_FLUENTS``: the paper's size, thickness,
symmetry and first two Hu moments. The higher Hu moments of a nearly symmetric mask are
near zero and their logarithms jump by whole units when one pixel changes: noise, not
motion.

``every_nth`` and ``given_indices`` are the simple alternatives.
"""

import numpy as np
from sklearn.base import BaseEstimator

from ..errors import DataError

DETECTION_FLUENTS = ["thickness", "width", "height", "x_symmetry", "y_symmetry", "hu1", "hu2"]


class KeyframeDetector(BaseEstimator):
    """Settled-after-change key frames (scikit-learn style; see the module doc).

    ``fit(X)`` takes the (n_frames, n_fluents) fluents of a recording in time order and
    sets ``scale_`` (noise level per fluent), ``local_scale_`` (per frame change and
    fluent), ``motion_`` (score per frame), ``still_``,
    ``runs_`` ((start, stop) positions of settled runs, stop exclusive) and
    ``keyframes_`` (positions of the key frames).
    """

    def __init__(self, threshold=5.0, min_still=5, smooth=1, median_window=5, local_noise=4.0,
                 relative_floor=1e-3):
        self.threshold = threshold
        self.min_still = min_still
        self.smooth = smooth
        self.median_window = median_window
        self.local_noise = local_noise
        self.relative_floor = relative_floor

    def fit(self, X, y=None, source=None):
        from scipy.ndimage import maximum_filter1d, median_filter

        X = np.asarray(X, float)
        if X.ndim != 2 or len(X) == 0:
            raise DataError("key-frame detection needs a (frames, fluents) array with frames",
                            source)
        valid = np.isfinite(X).all(axis=1)
        if not valid.any():
            raise DataError("no frame of the recording could be measured", source)
        d = np.abs(np.diff(X, axis=0))
        pair_ok = valid[1:] & valid[:-1]
        if pair_ok.any():
            noise = 1.4826 * np.median(d[pair_ok], axis=0)
        else:
            noise = np.zeros(X.shape[1])
        spread = np.subtract(*np.percentile(X[valid], [95, 5], axis=0))
        self.scale_ = np.maximum(noise, self.relative_floor * spread + 1e-12)
        score = np.zeros(len(X))
        self.local_scale_ = np.empty((0, X.shape[1]))     # no change with a single frame
        if len(X) > 1:
            # the local noise level (rolling median change), within [1, local_noise] x the
            # recording's: a small, far or nearly square cloth measures noisier
            filled = np.where(pair_ok[:, None], d, self.scale_ / 1.4826)
            window = 4 * int(self.min_still) + 1
            local = 1.4826 * median_filter(filled, size=(window, 1), mode="nearest")
            self.local_scale_ = np.clip(local, self.scale_, self.local_noise * self.scale_)
            ds = d
            if self.median_window > 1:
                # a running median keeps the step of a fold and drops one-frame flips of a
                # measurement between two readings (e.g. a cloth end at the threshold)
                pos = np.where(valid, np.arange(len(X)), 0)
                pos = np.maximum.accumulate(pos)
                pos[: np.argmax(valid)] = np.argmax(valid)
                Xs = median_filter(X[pos], size=(int(self.median_window), 1), mode="nearest")
                ds = np.abs(np.diff(Xs, axis=0))
            z = np.where(pair_ok[:, None], ds / self.local_scale_, 0.0)
            score[1:] = np.sqrt((z ** 2).mean(axis=1))
            score[1:][~pair_ok] = np.inf
        score[~valid] = np.inf
        if self.smooth > 0 and len(X) > 1:
            score = maximum_filter1d(score, size=2 * int(self.smooth) + 1, mode="nearest")
        self.motion_ = score
        self.still_ = valid & (score <= self.threshold)
        edges = np.diff(np.r_[0, self.still_.astype(np.int8), 0])
        starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        long_enough = (stops - starts) >= self.min_still
        runs = list(zip(starts[long_enough].tolist(), stops[long_enough].tolist()))
        if not runs:
            raise DataError(f"no settled state: no run of {self.min_still} still frames among "
                            f"{len(X)} (take every frame, every N-th or given indices "
                            "instead, or fewer settle frames: --keyframes, --settle-frames)",
                            source)
        kept = [runs[0]]
        last_state = np.median(X[runs[0][0]:runs[0][1]], axis=0)
        for a, b in runs[1:]:
            state = np.median(X[a:b], axis=0)
            if np.sqrt((((state - last_state) / self.scale_) ** 2).mean()) > self.threshold:
                kept.append((a, b))
                last_state = state
        self.runs_ = kept
        self.keyframes_ = np.array([(a + b - 1) // 2 for a, b in kept], dtype=int)
        return self


def every_nth(n_frames, n):
    """Positions 0, n, 2n, ... of a recording of ``n_frames`` frames."""
    if n < 1:
        raise DataError(f"every-N needs N >= 1, got {n}")
    return np.arange(0, n_frames, int(n))


def given_indices(frame_indices, wanted, source=None):
    """Positions of the frames whose file-name indices are ``wanted`` (in time order)."""
    lookup = {int(f): i for i, f in enumerate(frame_indices)}
    missing = [int(w) for w in wanted if int(w) not in lookup]
    if missing:
        raise DataError(f"frame(s) {missing} are not in the recording", source)
    return np.array(sorted({lookup[int(w)] for w in wanted}), dtype=int)
