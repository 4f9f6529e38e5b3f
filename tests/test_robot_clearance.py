"""The arms keep their clearance: in the collision check, and along every planned leg
with the fingers as they are there (the protective stop of a fault-free towel step)."""

import numpy as np
import pytest

from deductive_fold.execute import lay_out
from deductive_fold.robot.execution import Executor
from deductive_fold.robot.grounding import HOLDING_LEGS, Grounder
from deductive_fold.robot.ik import IKSolver
from deductive_fold.robot.scene import ARMS, FINGER_CLOSED, FINGER_OPEN, RobotScene
from deductive_fold.world.primitives import primitive


@pytest.fixture(scope="module")
def scene():
    with RobotScene() as s:
        yield s


def _gap(scene):
    """The smallest distance between the two arms as they are posed (<= 5 cm)."""
    p, kw = scene.p, scene._kw
    pts = p.getClosestPoints(scene.arms["left"], scene.arms["right"], 0.05, **kw)
    return min((c[8] for c in pts), default=0.05)


def test_arms_closer_than_their_clearance_collide_though_they_do_not_touch(scene):
    # the right gripper brought along y toward the left one until the gap between the
    # arms is a few mm
    scene.set_rail("left", -0.3)
    scene.set_rail("right", 0.5)
    ik = IKSolver(posture=scene.layout.posture, seed=0)

    def pose(arm, y):
        r, _ = scene.base_frame(arm)
        res = ik.solve(scene.to_base(arm, [0.0, y, 0.15]), r.T @ np.array([0.0, 0.0, -1.0]),
                       posture=scene.layout.posture_of(arm))
        assert res.success
        scene.set_joints(arm, res.q)

    pose("left", 0.1)
    lo, hi = 0.1, 0.4           # the right gripper's y: the arms overlap ... far apart
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        pose("right", mid)
        gap = _gap(scene)
        if 0.002 < gap < 0.6 * scene.layout.arm_clearance:
            break
        lo, hi = (mid, hi) if gap <= 0.002 else (lo, mid)
    assert 0.002 < gap < 0.6 * scene.layout.arm_clearance
    hits = [c for c in scene.collisions() if c[2].startswith("arm:")]
    assert hits and all(0.0 < c[4] < scene.layout.arm_clearance for c in hits)
    assert scene.in_collision() and scene.in_collision(("right",))
    pose("right", 0.4)
    assert _gap(scene) > scene.layout.arm_clearance and not scene.in_collision()
    for arm in ARMS:
        scene.set_joints(arm, scene.layout.park_of(arm))


def test_a_two_hand_towel_fold_keeps_the_arms_apart_along_every_leg(scene):
    # towel seed 102's second fold: its planned lift let the closed fingers of one hand
    # into the other, a protective stop in a fault-free step
    cloth, _ = lay_out("towel", 102, jitter=True)
    cloth = cloth.fold(primitive("fold_half_v_from_left").plan(cloth).folds[0])
    action = primitive("fold_half_h_from_bottom").plan(cloth)
    step = Grounder(scene, seed=102).ground(cloth, action)
    worst = np.inf
    for move in step.moves:
        for arm in ARMS:
            scene.set_rail(arm, move.rails[arm])
            scene.set_joints(arm, move.start[arm])
        for leg in move.legs:
            for arm in leg.arms:
                scene.set_fingers(arm, FINGER_CLOSED if leg.name in HOLDING_LEGS
                                  else FINGER_OPEN)
            w = leg.path.waypoints
            for a, b in zip(w[:-1], w[1:]):        # 1 cm of joint space apart
                n = max(1, int(np.ceil(np.linalg.norm(b - a) / 0.01)))
                for k in range(n + 1):
                    q = a + (b - a) * k / n
                    for i, arm in enumerate(leg.arms):
                        scene.set_joints(arm, q[7 * i:7 * i + 7])
                    worst = min(worst, _gap(scene))
    for arm in ARMS:
        scene.set_fingers(arm, FINGER_OPEN)
    # between the planner's checks (0.03 rad apart) the gap may shrink a little
    assert worst > 0.5 * scene.layout.arm_clearance
    done = Executor(scene, show=False).execute(step, cloth)
    assert done.completed, [m.stopped for m in done.moves]
