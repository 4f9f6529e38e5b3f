"""Fault injection at the FoldAction level, the calibrated threshold, and detection."""

import numpy as np
import pytest
import shapely

from deductive_fold.robot.execution import Executor
from deductive_fold.robot.faults import (
    FAULT_KINDS,
    SHORTFALL_THRESHOLD,
    FaultInjector,
    StepFault,
    _beyond_edge,
    calibrate_threshold,
    fold_trial,
    hands_per_move,
)
from deductive_fold.robot.grounding import Grounder
from deductive_fold.robot.observe import Observer
from deductive_fold.robot.scene import RobotScene
from deductive_fold.world.demos import demonstrate


@pytest.fixture(scope="module")
def rig(models):
    utility, _ = models
    with RobotScene() as scene:
        yield Grounder(scene), Executor(scene, show=False), utility, Observer()


@pytest.fixture(scope="module")
def shirt():
    return demonstrate("t-shirt", ["fold_sleeves", "fold_half_v_from_left",
                                   "fold_third_h_from_bottom"], seed=0)


def test_a_slip_is_flagged_and_a_fault_free_fold_is_not(rig, shirt):
    # the loop's test and decision, under the loop's calibrated threshold
    grounder, executor, utility, observer = rig
    action, cloth = shirt.actions[2], shirt.states[2]
    ok = fold_trial(grounder, executor, utility, observer, cloth, action, None, seed=7)
    assert ok.completed and ok.error is None and ok.sensed is None
    assert ok.threshold == SHORTFALL_THRESHOLD and ok.test["frames"] >= 3
    assert not ok.flagged()
    slip = StepFault("slip", move=0, fraction=0.4)
    bad = fold_trial(grounder, executor, utility, observer, cloth, action, slip, seed=7)
    assert bad.fault == "slip" and bad.completed
    assert bad.flagged(by="utility") and bad.flagged(by="sensed") and bad.flagged()
    assert bad.test["frames"] == 5               # in doubt: looked at again, still beyond
    assert bad.predicted == pytest.approx(ok.predicted)
    # a protective stop is felt, whatever the camera sees
    block = StepFault("blocked path", move=0, fraction=0.5)
    stop = fold_trial(grounder, executor, utility, observer, cloth, action, block, seed=7)
    assert not stop.completed and stop.sensed.startswith("protective stop")
    assert stop.flagged() and stop.flagged(by="sensed")


def test_each_fault_changes_what_the_robot_does_to_the_cloth(rig, shirt):
    grounder, executor, _, _ = rig
    cloth, action = shirt.states[1], shirt.actions[1]          # a two-hand half fold
    ideal = action.apply(cloth).outline
    outcome = {}
    for kind in FAULT_KINDS:
        fault = StepFault(kind, move=0, hand=1, fraction=0.5, offset=(0.04, 0.0))
        done = executor.execute(fault.ground(grounder, cloth, action), cloth, fault)
        got = done.after.outline
        outcome[kind] = (done, shapely.intersection(ideal, got).area
                         / shapely.union(ideal, got).area)
    hands = {k: v[0].moves[0].hands for k, v in outcome.items()}
    assert [h.event for h in hands["grasp miss"]].count("miss") == 1
    assert all(h.event == "slip" for h in hands["slip"])
    assert [h.event for h in hands["hand lost"]].count("slip") == 1
    assert outcome["blocked path"][0].moves[0].stopped.startswith("protective stop")
    assert not outcome["blocked path"][0].completed
    off = [min(np.hypot(*(np.subtract(h.released_at, g.place))) for g in action.grasps)
           for h in hands["place off"]]
    assert sorted(off)[1] == pytest.approx(0.04, abs=0.003)  # one hand, 4 cm off
    assert sorted(off)[0] < 0.002
    for kind, (_, iou) in outcome.items():
        assert iou < 0.99, kind
    assert outcome["place off"][1] > 0.8                      # only a few cm off


def test_the_injector_is_seeded_and_keeps_its_rate():
    inj = FaultInjector(rate=0.25, seed=3)
    moves = [[1, 1], [2], [1]] * 200
    drawn = [inj.draw(i, m) for i, m in enumerate(moves)]
    share = np.mean([d is not None for d in drawn])
    assert abs(share - 0.25) < 0.05
    assert drawn == [FaultInjector(rate=0.25, seed=3).draw(i, m) for i, m in enumerate(moves)]
    assert drawn != [FaultInjector(rate=0.25, seed=4).draw(i, m) for i, m in enumerate(moves)]
    for d, m in zip(drawn, moves):
        if d is not None and d.kind == "hand lost":
            assert m[d.move] == 2
    assert {d.kind for d in drawn if d is not None} == set(FAULT_KINDS)
    assert FaultInjector(rate=1.0, kinds=("hand lost",)).draw(0, [1, 1]) is None
    with pytest.raises(ValueError):
        FaultInjector(kinds=("gremlin",))


def test_calibration_takes_the_quantile_of_fault_free_statistics():
    s = np.linspace(-0.2, 0.3, 101)
    assert calibrate_threshold(s, false_alarm=0.05) == pytest.approx(0.275)
    assert calibrate_threshold([0.0, 0.001], floor=0.02) == 0.02
    assert np.mean([x > calibrate_threshold(s) for x in s]) <= 0.05
    with pytest.raises(ValueError):
        calibrate_threshold([])


def test_a_missed_grasp_aims_just_past_the_cloth_edge(shirt):
    cloth, action = shirt.states[1], shirt.actions[1]
    fold = action.folds[0]
    for g in action.grasps:
        q = _beyond_edge(cloth, g.point, fold.normal, 0.03)
        assert not cloth.outline.contains(shapely.Point(q))
        assert 0.02 < cloth.outline.distance(shapely.Point(q)) <= 0.031
    assert hands_per_move(shirt.actions[0]) == [1, 1]
    assert hands_per_move(action) == [2]
