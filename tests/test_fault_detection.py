"""The loop's fault test (execute/detection.py): per fluent the median over camera frames
of the utility term's shortfall; their sum (the shortfall) and the sum of their
magnitudes (the deviation, which is tested); and a second look while in doubt."""

import numpy as np
import pytest

from deductive_fold.execute.detection import (
    deviation,
    doubt_statistic,
    flagged,
    looks,
    sequential_test,
    shortfall,
)


def _frames(n, fluents=4, noise=0.002, seed=0):
    rng = np.random.default_rng(seed)
    e = rng.normal(0.0, 1.0, (n, fluents))
    return e, e + rng.normal(0.0, noise, (n, fluents))


def test_one_frames_jump_in_one_fluent_moves_neither_shortfall_nor_deviation():
    e, m = _frames(3)
    calm, calm_dev = shortfall(e, m), deviation(e, m)
    m2 = m.copy()
    m2[1, 2] -= 0.5            # a symmetry that jumped in one frame
    m2[2, 0] -= 0.4            # another fluent in another frame
    assert abs(shortfall(e, m2) - calm) < 0.01 and abs(deviation(e, m2) - calm_dev) < 0.01
    # the median of the per-frame totals is moved by them (two of three frames jumped)
    per_frame = (e - m2).sum(axis=1)
    assert abs(float(np.median(per_frame)) - calm) > 0.3


def test_a_fold_that_went_wrong_moves_the_same_fluents_in_every_frame():
    e, m = _frames(5)
    m2 = m.copy()
    m2[:, 1] -= 0.3            # made 0.3 less of one fluent's utility, seen in every frame
    assert shortfall(e, m2) == pytest.approx(shortfall(e, m) + 0.3, abs=0.01)
    assert deviation(e, m2) == pytest.approx(0.3, abs=0.02)


def test_a_fold_that_trades_one_fluent_for_another_deviates_though_it_falls_short_of_nothing():
    e, m = _frames(5)
    m2 = m.copy()
    m2[:, 0] -= 0.2            # wider than planned ...
    m2[:, 3] += 0.2            # ... and more symmetric: the same utility in all
    assert abs(shortfall(e, m2)) < 0.01
    assert deviation(e, m2) == pytest.approx(0.4, abs=0.02)
    assert deviation(e, m2) >= abs(shortfall(e, m2))


def test_looks_are_two_frames_apart():
    assert looks(3, 5) == [3, 5]
    assert looks(3, 7) == [3, 5, 7]
    assert looks(3, 3) == [3]
    assert looks(1, 4) == [1, 3]


def _counting(e, m):
    seen = []

    def frame(i):
        seen.append(i)
        return e[i], m[i]
    return frame, seen


def test_a_step_within_the_threshold_is_looked_at_once():
    e, m = _frames(7)
    frame, seen = _counting(e, m)
    t = sequential_test(frame, 0.05, 3, 7)
    assert t["frames"] == 3 and seen == [0, 1, 2]
    assert t["deviation"] == t["doubt"] == pytest.approx(deviation(e[:3], m[:3]))
    assert t["shortfall"] == pytest.approx(shortfall(e[:3], m[:3]))


def test_a_step_in_doubt_is_looked_at_again_and_flagged_only_if_it_stays_beyond():
    e, m = _frames(7)
    m2 = m.copy()
    m2[:2, 0] -= 0.5           # frames 0 and 1 jumped together: three frames are in doubt
    frame, seen = _counting(e, m2)
    t = sequential_test(frame, 0.05, 3, 7)
    assert deviation(e[:3], m2[:3]) > 0.05                # the first look was in doubt
    assert t["frames"] == 5 and seen == list(range(5))    # one more look settled it
    assert t["deviation"] <= 0.05
    # the flag under any threshold is the doubt statistic's (computed on all frames)
    d = doubt_statistic(np.array(e), np.array(m2), 3, 7)
    for thr in (0.01, 0.05, 0.2, 0.6):
        flagged = sequential_test(_counting(e, m2)[0], thr, 3, 7)["deviation"] > thr
        assert flagged == (d > thr)


def test_without_a_threshold_every_look_is_made():
    e, m = _frames(7)
    frame, seen = _counting(e, m)
    t = sequential_test(frame, None, 3, 7)
    assert t["frames"] == 7 and t["doubt"] == pytest.approx(doubt_statistic(e, m, 3, 7))


def test_the_decision_is_the_utility_test_or_what_the_actuator_sensed():
    e, m = _frames(7)
    m2 = m.copy()
    m2[:, 1] -= 0.3                        # the fold went wrong: every frame shows it
    for thr in (0.01, 0.05, 0.2, 0.6):
        for ee, mm in ((e, m), (e, m2)):
            t = sequential_test(_counting(ee, mm)[0], thr, 3, 7)
            # the doubt statistic decides as the last look does, under the threshold
            # the test looked with
            assert flagged(t["doubt"], thr) == (t["deviation"] > thr)
            assert flagged(t["doubt"], thr, "a protective stop")
    t = sequential_test(_counting(e, m2)[0], 0.05, 3, 7)
    assert flagged(t["doubt"], 0.05) and not flagged(t["doubt"], 0.6)
