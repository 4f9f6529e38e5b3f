"""OMPL legs in the robot scene, and the time law."""

import numpy as np
import pytest

from deductive_fold.errors import GroundingError
from deductive_fold.robot.motion import (
    ACCELERATION_SCALE,
    PANDA_ACCELERATION,
    PANDA_VELOCITY,
    VELOCITY_SCALE,
    JointPath,
    MotionPlanner,
    PlanStats,
    _bisection_order,
    time_parameterise,
)
from deductive_fold.robot.scene import RobotScene


@pytest.fixture(scope="module")
def scene():
    with RobotScene() as s:
        s.set_rail("left", 0.0)
        s.set_rail("right", 0.6)
        yield s


def _other_side(scene):
    """Two configurations of the left arm, the gripper low on either side of y = 0."""
    from deductive_fold.robot.ik import IKSolver
    ik = IKSolver(posture=scene.layout.posture, seed=0)
    r, _ = scene.base_frame("left")
    down = r.T @ np.array([0.0, 0.0, -1.0])
    qa = ik.solve(scene.to_base("left", [-0.15, -0.35, 0.08]), down).q
    qb = ik.solve(scene.to_base("left", [-0.15, 0.35, 0.08]), down).q
    return qa, qb


def test_rrtconnect_plans_around_an_obstacle_and_is_reproducible(scene):
    qa, qb = _other_side(scene)
    scene.set_joints("left", (qa + qb) / 2)       # where the straight line passes
    middle, _ = scene.grasp_frame("left")
    scene.set_joints("left", scene.layout.park_of("left"))
    box = scene.add_obstacle(middle, (0.06, 0.06, 0.06))
    try:
        planner = MotionPlanner(scene, seed=7)
        assert not planner.check_segment(("left",), qa, qb)      # the box is in the way
        path = planner.plan(("left",), qa, qb)
        assert path.stats.planner == "RRTConnect" and path.stats.states >= 3
        assert np.allclose(path.waypoints[0], qa) and np.allclose(path.waypoints[-1], qb)
        fine = MotionPlanner(scene, resolution_rad=0.01)
        assert all(fine.check_segment(("left",), a, b)
                   for a, b in zip(path.waypoints[:-1], path.waypoints[1:]))
        again = MotionPlanner(scene, seed=7).plan(("left",), qa, qb)
        assert np.array_equal(again.waypoints, path.waypoints)
        assert path.stats.length <= path.stats.raw_length + 1e-9
    finally:
        scene.remove_obstacle(box)
    scene.set_joints("left", scene.layout.park_of("left"))


def test_a_configuration_in_collision_is_a_one_line_grounding_error(scene):
    qa, _ = _other_side(scene)
    box = scene.add_obstacle((-0.15, -0.35, 0.08), (0.05, 0.05, 0.05))
    try:
        with pytest.raises(GroundingError) as err:
            MotionPlanner(scene).plan(("left",), scene.layout.park_of("left"), qa)
        assert err.value.kind == "no collision-free path"
        assert "goal configuration touches obstacle" in str(err.value)
        assert "\n" not in str(err.value)
    finally:
        scene.remove_obstacle(box)
    scene.set_joints("left", scene.layout.park_of("left"))


def test_the_time_law_keeps_the_joint_limits_and_the_path():
    rng = np.random.default_rng(2)
    w = np.cumsum(rng.normal(0.0, 0.4, (6, 14)), axis=0)
    path = JointPath(("left", "right"), w, PlanStats("test", 14, "exact solution"))
    vmax = np.tile(PANDA_VELOCITY * VELOCITY_SCALE, 2)
    amax = np.tile(PANDA_ACCELERATION * ACCELERATION_SCALE, 2)
    for corner in (0.0, 180.0):
        traj = time_parameterise(path, corner_deg=corner)
        t = np.linspace(0.0, traj.duration, 4001)
        q = np.array([traj.at(x)[0] for x in t])
        qd = np.array([traj.at(x)[1] for x in t])
        assert np.allclose(q[0], w[0]) and np.allclose(q[-1], w[-1])
        assert np.all(np.abs(qd) <= vmax * (1 + 1e-9))
        # qdot is the derivative of q (away from the vertices, where a run turns)
        near = np.min(np.abs(t[:, None] - traj.waypoint_times()[None, :]), axis=1) < 0.01
        assert np.allclose(np.gradient(q, t, axis=0)[~near], qd[~near], atol=1e-2)
        # every sample lies on the polyline
        seg_d = [min(_dist_to_segment(x, a, b) for a, b in zip(w[:-1], w[1:]))
                 for x in q[::97]]
        assert max(seg_d) < 1e-9
        times = traj.waypoint_times()
        assert np.all(np.diff(times) >= 0) and times[-1] == pytest.approx(traj.duration)
        if corner == 0.0:   # rest to rest per segment: within the acceleration limit
            qdd = np.gradient(qd, t, axis=0)
            assert np.percentile(np.abs(qdd) / amax, 99) <= 1.0 + 1e-6


def _dist_to_segment(x, a, b):
    d = b - a
    s = np.clip((x - a) @ d / (d @ d), 0.0, 1.0)
    return float(np.linalg.norm(x - (a + s * d)))


@pytest.mark.parametrize("n", [1, 2, 5, 16, 33])
def test_bisection_order_checks_every_point_once(n):
    order = _bisection_order(n)
    assert sorted(order) == list(range(n + 1)) and order[:2] == [0, n]
