"""The loop's fault test: is the fold the actuator made the fold it should have made, as
far as the utility can tell from a few camera frames?

The utility is a sum over fluents, U(x) = sum_j lambda_j(x_j), so the shortfall of the
made cloth ``y`` from the expected one ``e`` is a sum of per-fluent shortfalls
lambda_j(e_j) - lambda_j(y_j). Each frame of the camera measures both clothes with the
same noise, and yet a fluent can jump in one frame and not in the next: a mirror
symmetry moves by 0.05 (0.5 of utility) between two clothes a micrometre apart, a
log-scale Hu moment near zero by a whole unit. Such jumps hit one fluent in one frame, a
different fluent in another. So the test takes, fluent by fluent, the median over the
frames of its shortfall, and sums those (``shortfall``): one frame's jump in one fluent
does not move it, a fold that went wrong moves the same fluents in every frame.

And it looks again when in doubt (``sequential_shortfall``): ``first`` frames, and while
the shortfall is beyond the threshold two more, up to ``most``; a step is flagged when
the shortfall stays beyond it in every look. That is flagging when the smallest
|shortfall| over the looks is beyond it (``doubt_statistic``), which is what a threshold is
calibrated on; fault-free steps mostly stop after the first look, so the extra frames
are paid for by faulty steps.
"""

import numpy as np


def shortfall(contrib_expected, contrib_made):
    """Sum over fluents of the median over frames of lambda_j(expected) - lambda_j(made);
    both (frames, fluents)."""
    d = np.asarray(contrib_expected, float) - np.asarray(contrib_made, float)
    return float(np.median(np.atleast_2d(d), axis=0).sum())


def looks(first, most):
    """The numbers of frames of each look: first, first + 2, ... up to most."""
    return list(range(first, max(first, most) + 1, 2)) if most > first else [first]


def doubt_statistic(contrib_expected, contrib_made, first, most):
    """The shortfall of smallest magnitude over the looks (signed): a step is flagged
    under threshold t exactly when this is beyond t (needs ``most`` frames)."""
    vals = [shortfall(contrib_expected[:k], contrib_made[:k]) for k in looks(first, most)]
    return min(vals, key=abs)


def sequential_shortfall(frame, threshold, first, most):
    """Look in ``first`` frames, then while the shortfall is beyond ``threshold`` (None:
    always) two more, up to ``most``. ``frame(i)`` gives frame i's (expected, made)
    contributions. Returns (shortfall of the last look, the doubt statistic over the looks
    made, frames looked at, contributions (expected, made) of every frame looked at)."""
    ce, cm = [], []
    vals = []
    for k in looks(first, most):
        while len(ce) < k:
            e, m = frame(len(ce))
            ce.append(e)
            cm.append(m)
        vals.append(shortfall(ce, cm))
        if threshold is not None and abs(vals[-1]) <= threshold:
            break
    return vals[-1], min(vals, key=abs), len(ce), (np.array(ce), np.array(cm))
