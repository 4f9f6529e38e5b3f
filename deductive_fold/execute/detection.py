"""The loop's fault test: is the fold the actuator made the fold it should have made, as
far as the utility can tell from a few camera frames?

The utility is a sum over fluents, U(x) = sum_j lambda_j(x_j), so the made cloth ``y``
and the expected one ``e`` differ in utility fluent by fluent: lambda_j(e_j) -
lambda_j(y_j). Each frame of the camera measures both clothes with the same noise, and
yet a fluent can jump in one frame and not in the next: a mirror symmetry moves by 0.05
(0.5 of utility) between two clothes a micrometre apart, a log-scale Hu moment near zero
by a whole unit. Such jumps hit one fluent in one frame, a different fluent in another.
So the test takes, fluent by fluent, the median over the frames, and then

* ``shortfall``: their sum, how much less utility the made fold has in all (what the
  narration says);
* ``deviation``: the sum of their magnitudes, what the test compares with the threshold. A
  place a few cm off trades one fluent's utility for another's (wider, but more
  symmetric): on 14 such faults the shortfall was under 0.05 for 6 (one 0.000), the
  deviation above 0.11 for all; it is still not the fold that was planned.

One frame's jump in one fluent does not move either; a fold that went wrong moves the
same fluents in every frame.

And it looks again when in doubt (``sequential_test``): ``first`` frames, and while the
deviation is beyond the threshold two more, up to ``most``; a step is flagged when it
stays beyond in every look. That is flagging when the smallest deviation over the looks
is beyond it (``doubt_statistic``), which is what a threshold is calibrated on;
fault-free steps mostly stop after the first look, so the extra frames are paid for by
faulty steps.

``flagged`` is the decision, the one the loop and the benchmarks take: the utility test,
or a fault the actuator sensed itself.
"""

import numpy as np


def _medians(contrib_expected, contrib_made):
    d = np.asarray(contrib_expected, float) - np.asarray(contrib_made, float)
    return np.median(np.atleast_2d(d), axis=0)


def shortfall(contrib_expected, contrib_made):
    """Sum over fluents of the median over frames of lambda_j(expected) - lambda_j(made);
    both (frames, fluents)."""
    return float(_medians(contrib_expected, contrib_made).sum())


def deviation(contrib_expected, contrib_made):
    """Sum over fluents of the magnitude of that median (>= |shortfall|)."""
    return float(np.abs(_medians(contrib_expected, contrib_made)).sum())


def looks(first, most):
    """The numbers of frames of each look: first, first + 2, ... up to most."""
    return list(range(first, max(first, most) + 1, 2)) if most > first else [first]


def doubt_statistic(contrib_expected, contrib_made, first, most):
    """The smallest deviation over the looks: a step is flagged under threshold t exactly
    when this is beyond t (needs ``most`` frames)."""
    return min(deviation(contrib_expected[:k], contrib_made[:k]) for k in looks(first, most))


def sequential_test(frame, threshold, first, most):
    """Look in ``first`` frames, then while the deviation is beyond ``threshold`` (None:
    always) two more, up to ``most``. ``frame(i)`` gives frame i's (expected, made)
    contributions. Returns {shortfall, deviation: of the last look; doubt: the smallest
    deviation of the looks made; frames: how many were looked at}."""
    ce, cm = [], []
    devs = []
    for k in looks(first, most):
        while len(ce) < k:
            e, m = frame(len(ce))
            ce.append(e)
            cm.append(m)
        devs.append(deviation(ce, cm))
        if threshold is not None and devs[-1] <= threshold:
            break
    return {"shortfall": shortfall(ce, cm), "deviation": devs[-1], "doubt": min(devs),
            "frames": len(ce)}


def flagged(doubt, threshold, sensed=None):
    """Is the step a fault? Its ``doubt`` statistic (``sequential_test``'s "doubt", the
    smallest deviation of the looks made) beyond ``threshold``, or a fault the actuator
    ``sensed`` itself (a sentence, or None). Under the threshold the test looked with,
    doubt is beyond it exactly when the last look's deviation is."""
    return bool(doubt > threshold or sensed is not None)
