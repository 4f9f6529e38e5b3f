"""The arm model: pinocchio's kinematics against pybullet's, and the CLIK solver."""

import numpy as np
import pytest

from deductive_fold.robot.ik import IKSolver, PandaKinematics
from deductive_fold.robot.scene import ARMS, FINGERTIP_M, RobotScene


@pytest.fixture(scope="module")
def scene():
    with RobotScene() as s:
        yield s


@pytest.fixture(scope="module")
def kin():
    return PandaKinematics()


def test_pinocchio_forward_kinematics_agrees_with_pybullet(scene, kin):
    rng = np.random.default_rng(0)
    for arm, y in zip(ARMS, (0.31, -0.42)):
        scene.set_rail(arm, y)
        for _ in range(25):
            q = rng.uniform(kin.lower, kin.upper)
            scene.set_joints(arm, q)
            pos_pb, rot_pb = scene.grasp_frame(arm)
            pos, rot = kin.fk(q)
            r, _ = scene.base_frame(arm)
            assert np.abs(scene.to_world(arm, pos) - pos_pb).max() < 1e-6
            assert np.abs(r @ rot - rot_pb).max() < 1e-6
        scene.set_joints(arm, scene.layout.park_of(arm))


def test_jacobian_matches_finite_differences(kin):
    q = np.array([0.3, -0.5, 0.4, -2.0, 0.2, 1.8, 0.5])
    kin.fk(q)
    J = kin.jacobian(q)[:3]
    h = 1e-6
    num = np.column_stack([(kin.fk(q + h * e)[0] - kin.fk(q - h * e)[0]) / (2 * h)
                           for e in np.eye(7)])
    assert np.abs(J - num).max() < 1e-6


def test_clik_reaches_table_targets_gripper_down_within_limits(scene, kin):
    ik = IKSolver(posture=scene.layout.posture, seed=3)
    rng = np.random.default_rng(1)
    arm = "left"
    scene.set_rail(arm, 0.0)
    r, t = scene.base_frame(arm)
    down = r.T @ np.array([0.0, 0.0, -1.0])
    results = []
    for _ in range(40):      # inside the reach disc, from the pinch height to a carry
        rad, ang = rng.uniform(0.15, 0.65), rng.uniform(-np.pi, np.pi)
        target = t[:2] + rad * np.array([np.cos(ang), np.sin(ang)])
        xyz = np.array([target[0], target[1], rng.uniform(0.01, 0.2)])
        res = ik.solve(scene.to_base(arm, xyz), down)
        results.append(res.success)
        if res.success:
            assert kin.within_limits(res.q)
            scene.set_joints(arm, res.q)
            pos, rot = scene.grasp_frame(arm)
            assert np.linalg.norm(pos - xyz) < 2e-4       # pybullet sees the same pose
            assert rot[:, 2] @ np.array([0.0, 0.0, -1.0]) > np.cos(2e-3)
    assert np.mean(results) >= 0.95
    scene.set_joints(arm, scene.layout.park_of(arm))


def test_clik_gives_up_on_unreachable_or_refused_targets(kin):
    ik = IKSolver(restarts=2, seed=0)
    far = ik.solve([1.6, 0.0, 0.3])
    assert not far.success and far.q is None and far.position_error_m > 0.5
    refused = ik.solve([0.4, 0.0, 0.3], valid=lambda q: False)
    assert not refused.success and refused.q is None and refused.rejected >= 1


def test_fingertips_reach_the_table_just_below_the_pinch_height(scene):
    """FINGERTIP_M is the measured distance from the grasp frame to the fingertips."""
    ik = IKSolver(posture=scene.layout.posture, seed=0)
    arm = "right"
    scene.set_rail(arm, 0.0)
    r, t = scene.base_frame(arm)
    down = r.T @ np.array([0.0, 0.0, -1.0])
    touching = []
    for z in (FINGERTIP_M + 0.001, FINGERTIP_M - 0.002):
        res = ik.solve(scene.to_base(arm, [t[0] - 0.3, t[1], z]), down)
        scene.set_joints(arm, res.q)
        touching.append(any(c[2] == "table" for c in scene.collisions([arm])))
    assert touching == [False, True]
    scene.set_joints(arm, scene.layout.park_of(arm))
