"""Grounding fold primitives on the two-arm robot, and executing them in pybullet."""

import json

import numpy as np
import pytest
import shapely

from deductive_fold.errors import GroundingError, SchemaError
from deductive_fold.robot.artifact import (
    read_grounded_plan,
    step_record,
    write_grounded_plan,
)
from deductive_fold.robot.execution import Executor
from deductive_fold.robot.grounding import PHASES, Grounder, split_moves
from deductive_fold.robot.reach import USER_OUTLINES, user_garments
from deductive_fold.robot.scene import ARMS, RobotScene
from deductive_fold.robot.spaces import ACTUATOR_NAMES, UNION_NAMES
from deductive_fold.world.demos import demonstrate
from deductive_fold.world.folding import Cloth
from deductive_fold.world.garments import load_outline
from deductive_fold.world.primitives import primitive

RECIPE = ["fold_sleeves", "fold_half_v_from_left", "fold_third_h_from_bottom",
          "fold_half_h_from_top"]


@pytest.fixture(scope="module")
def robot():
    with RobotScene() as scene:
        yield scene, Grounder(scene, seed=0), Executor(scene)


@pytest.fixture(scope="module")
def shirt():
    return demonstrate("t-shirt", RECIPE, seed=0)


def test_every_step_of_a_shirt_and_a_towel_recipe_is_grounded(robot, shirt):
    scene, grounder, _ = robot
    towel = demonstrate("towel", ["fold_half_v_from_left", "fold_third_h_from_bottom",
                                  "fold_half_h_from_top"], seed=1, jitter=True)
    for demo in (shirt, towel):
        for action, cloth in zip(demo.actions, demo.states):
            step = grounder.ground(cloth, action)
            moves = split_moves(action)
            assert len(step.moves) == len(moves)
            for move, (_, grasps) in zip(step.moves, moves):
                assert len(move.arms) == len(grasps)
                assert len(move.poses) == len(PHASES) * len(move.arms)
                assert all(p.ik.success for p in move.poses)
                assert [leg.name for leg in move.legs] == [
                    "transit", "descend", "close", "lift", "carry", "lower", "open",
                    "retreat", "return"]
    # both sleeves at once are two one-hand moves; a wide half fold takes both arms
    sleeves = grounder.ground(shirt.states[0], shirt.actions[0])
    assert [len(m.arms) for m in sleeves.moves] == [1, 1]
    half = grounder.ground(shirt.states[1], shirt.actions[1])
    assert half.moves[0].arms == ARMS


def test_ik_solutions_put_the_gripper_on_its_targets_without_collision(robot, shirt):
    scene, grounder, _ = robot
    step = grounder.ground(shirt.states[1], shirt.actions[1])
    move = step.moves[0]
    for arm in ARMS:
        scene.set_rail(arm, move.rails[arm])
    for phase in PHASES:
        for arm in ARMS:
            scene.set_joints(arm, move.pose(arm, phase).ik.q)
        assert not scene.collisions(), phase
        for arm in ARMS:
            pos, rot = scene.grasp_frame(arm)
            assert np.linalg.norm(pos - move.pose(arm, phase).target) < 2e-4
            assert rot[:, 2][2] < -0.999          # gripper down
    for arm in ARMS:
        scene.set_joints(arm, scene.layout.park_of(arm))


def test_grounding_and_execution_are_reproducible(robot, shirt):
    _, grounder, executor = robot
    cloth, action = shirt.states[2], shirt.actions[2]
    a = grounder.ground(cloth, action)
    b = grounder.ground(cloth, action)
    for ma, mb in zip(a.moves, b.moves):
        assert ma.rails == mb.rails
        for la, lb in zip(ma.legs, mb.legs):
            assert np.array_equal(la.path.waypoints, lb.path.waypoints)
    ea, eb = executor.execute(a, cloth), executor.execute(b, cloth)
    for x, y in zip(ea.trace.arrays(), eb.trace.arrays()):
        assert np.array_equal(x, y)
    assert ea.moves[0].fold == eb.moves[0].fold


def test_a_fold_too_long_for_one_arm_is_handed_over(robot, tmp_path):
    scene, grounder, executor = robot
    scarf = next(g for g in user_garments(tmp_path) if g.kind == "scarf")
    cloth = Cloth.lay_flat(scarf)
    action = primitive("fold_half_v_from_left").plan(cloth)     # one hand carries 1.3 m
    assert not action.two_hands and action.grasps[0].place[0] > 0.6
    step = grounder.ground(cloth, action)
    move = step.moves[0]
    assert move.handover is not None and set(move.arms) == set(ARMS)
    giver, taker = move.handover["from"], move.handover["to"]
    assert [(leg.name, leg.arms) for leg in move.legs][4:9] == [
        ("carry", (giver,)), ("transit", (taker,)), ("descend", (taker,)),
        ("close", (taker,)), ("open", (giver,))]
    done = executor.execute(step, cloth)
    hands = {h.arm: h for h in done.moves[0].hands}
    assert hands[giver].event == "handed over" and hands[giver].released_at is None
    assert hands[taker].event == "take" and hands[taker].place_error_m < 0.002
    want = action.apply(cloth).outline
    assert shapely.intersection(want, done.after.outline).area / want.area > 0.99
    doc = step_record(0, step, cloth, done)
    assert doc["moves"][0]["handover"]["from"] == giver
    path = write_grounded_plan(tmp_path / "relay.json", [doc], scene.layout)
    assert read_grounded_plan(path)["steps"][0]["moves"][0]["handover"]["to"] == taker


def test_a_narrow_end_is_handed_over_with_the_hands_either_side_of_its_point(robot,
                                                                            tmp_path):
    scene, grounder, executor = robot
    scarf = next(g for g in user_garments(tmp_path) if g.kind == "scarf")
    flat = Cloth.lay_flat(scarf)
    cloth = primitive("fold_half_h_from_top").plan(flat).apply(flat)    # 0.12 m wide now
    action = primitive("fold_half_v_from_left").plan(cloth)
    point = np.asarray(action.grasps[0].point)
    step = grounder.ground(cloth, action)
    move = step.moves[0]
    assert move.handover is not None       # no room for a second hand beside the point ...
    a, b = (np.asarray(move.assignment[arm].point)
            for arm in (move.handover["from"], move.handover["to"]))
    fold = action.folds[0]
    # ... so both pinch off it, on either side along the fold line's direction
    along = np.asarray(fold.direction)
    assert (a - point) @ along * ((b - point) @ along) < 0
    assert abs(fold.signed_distance(a) - fold.signed_distance(point)) < 1e-9
    done = executor.execute(step, cloth)
    want = action.apply(cloth).outline
    assert shapely.intersection(want, done.after.outline).area / want.area > 0.99


def test_a_fold_out_of_every_arms_reach_is_an_unreachable_grasp(robot, tmp_path):
    _, grounder, _ = robot
    sheet = tmp_path / "sheet.json"        # a bed sheet: its corners lie beyond the rails'
    sheet.write_text(json.dumps({"kind": "sheet", "vertices": [[-1.2, -0.6], [1.2, -0.6],
                                                              [1.2, 0.6], [-1.2, 0.6]]}))
    cloth = Cloth.lay_flat(load_outline(sheet))
    action = primitive("fold_half_h_from_bottom").plan(cloth)
    with pytest.raises(GroundingError) as err:
        grounder.ground(cloth, action)
    assert err.value.kind == "unreachable grasp"
    assert "fold_half_h_from_bottom" in str(err.value) and "\n" not in str(err.value)
    assert set(USER_OUTLINES) >= {"scarf", "apron"}


def test_an_executed_fold_folds_the_cloth_world_where_the_hands_went(robot, shirt):
    scene, grounder, executor = robot
    cloth, action = shirt.states[1], shirt.actions[1]
    step = grounder.ground(cloth, action)
    done = executor.execute(step, cloth)
    assert done.completed and len(done.moves) == 1
    move = done.moves[0]
    assert move.tracking_error_rad < 0.01
    for h in move.hands:
        assert h.pinched and h.event is None
        assert h.grasp_error_m < 0.002 and h.place_error_m < 0.002
    ideal = action.folds[0]
    made = move.fold
    assert np.degrees(np.arccos(np.clip(np.dot(made.normal, ideal.normal), -1, 1))) < 0.5
    assert abs(made.signed_distance(ideal.point)) < 0.002
    want = action.apply(cloth).outline
    got = done.after.outline
    assert shapely.intersection(want, got).area / shapely.union(want, got).area > 0.99
    assert done.after.n_layers == action.apply(cloth).n_layers
    # the two lower spaces along the motion
    t, act, uni = done.trace.arrays()
    assert act.shape == (len(t), len(ACTUATOR_NAMES)) == (len(t), 16)
    assert uni.shape == (len(t), len(UNION_NAMES)) == (len(t), 12)
    carry = np.array([leg == "carry" for leg in done.trace.legs])
    grasped = uni[:, [5, 11]]
    assert carry.any() and np.all(grasped[carry] == 1) and np.all(act[carry][:, 14:] == 1)
    transit = np.array([leg == "transit" for leg in done.trace.legs])
    assert np.all(grasped[transit] == 0)
    # while a hand holds its cloth point, the distance stays what it was at the pinch
    held = uni[carry][:, [0, 6]]
    assert np.all(held < 0.01) and np.all(np.ptp(held, axis=0) < 1e-6)
    quats = uni[:, [1, 2, 3, 4]]
    assert np.allclose(np.linalg.norm(quats, axis=1), 1.0, atol=1e-6)


def test_the_grounded_plan_artifact_round_trips_and_its_reader_names_the_fault(
        robot, shirt, tmp_path):
    scene, grounder, executor = robot
    cloth, action = shirt.states[2], shirt.actions[2]
    step = grounder.ground(cloth, action)
    done = executor.execute(step, cloth)
    path = write_grounded_plan(tmp_path / "grounded.json",
                               [step_record(0, step, cloth, done)], scene.layout,
                               {"seed": 0})
    doc = read_grounded_plan(path)
    assert doc["schema"] == "deductive-fold/grounded-plan" and doc["version"] == 1
    s = doc["steps"][0]
    assert s["primitive"]["label"] == action.label
    assert len(s["execution"]["trace"]["actuator"][0]) == 16
    assert doc["robot"]["union_space"] == list(UNION_NAMES)

    def broken(edit, name):
        d = json.loads(path.read_text())
        edit(d)
        p = tmp_path / name
        p.write_text(json.dumps(d))
        with pytest.raises(SchemaError) as err:
            read_grounded_plan(p)
        return str(err.value)

    def short_waypoint(d):
        d["steps"][0]["moves"][0]["legs"][0]["trajectory"]["waypoints"][1].pop()

    msg = broken(short_waypoint, "a.json")
    assert "steps[0].moves[0].legs[0].trajectory.waypoints[1]" in msg and "expected 7" in msg
    msg = broken(lambda d: d["steps"][0]["moves"][0].pop("rails"), "b.json")
    assert "missing field 'rails'" in msg and "b.json" in msg
    msg = broken(lambda d: d.update(schema="deductive-fold/plan"), "c.json")
    assert "expected schema 'deductive-fold/grounded-plan'" in msg

    def bad_union(d):
        d["steps"][0]["execution"]["trace"]["union"][3] = [0.0] * 11

    assert "trace.union[3]" in broken(bad_union, "d.json")
    with pytest.raises(ValueError):      # a non-finite number: nothing is written
        write_grounded_plan(tmp_path / "nan.json", [dict(s, index=float("nan"))],
                            scene.layout)
    assert not (tmp_path / "nan.json").exists()


def test_poses_between_which_a_leg_finds_no_path_give_way_to_other_carriages(robot, shirt):
    scene, _, _ = robot
    grounder = Grounder(scene, seed=0)
    tried, real = [], grounder._legs

    def first_fails(arms, poses, park):
        tried.append((arms, {a: scene.rail(a) for a in arms}))
        if len(tried) == 1:
            raise GroundingError("no collision-free path", "a leg found no path (test)")
        return real(arms, poses, park)

    grounder._legs = first_fails
    step = grounder.ground(shirt.states[1], shirt.actions[1])      # a two-hand half fold
    assert len(tried) == 2
    # the same arms at other carriage positions, not the other assignment of the arms
    (arms0, rails0), (arms1, rails1) = tried
    assert arms1 == arms0 and rails1 != rails0
    assert step.moves[0].rails[arms1[1]] == rails1[arms1[1]]
