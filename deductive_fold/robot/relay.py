"""A one-hand fold too long for either arm, made by both: a hand-over in the air.

A long narrow flap (a scarf folded end to end) is one hand's fold that carries the
cloth point further than any arm reaches from its carriage. Arm A pinches it and carries
it to a hand-over point H on the way, at the carry height; arm B pinches the same edge
``RELAY_OFFSET_M`` beside A's fingers (the cloth point g' next to A's point g), coming in
from the side along the edge with its fingers open across the hanging cloth; A lets go
and rises, and B lays g' down at its mirror image across the fold line. The cloth world
folds by B's pair (g', where B let go), the same line as A's would have been.

Phases: A pre-grasp, grasp, lift, hand-over, release; B pre-take, take, pre-place,
place, retreat. Legs: A transit, descend, close, lift, carry; B transit, descend, close;
A open, retreat, return; B carry, lower, open, retreat, return.
"""

import numpy as np
import shapely

from .grounding import (
    CORNER_DEG,
    GRIPPER_SECONDS,
    SIDE_BY_SIDE_COST,
    SIDE_BY_SIDE_M,
    GroundedMove,
    HandTask,
    Leg,
    _hold,
    set_fingers,
)
from .motion import time_parameterise
from .scene import ARMS, FINGER_CLOSED, FINGER_OPEN

RELAY_OFFSET_M = (0.12, 0.10, 0.085)   # B's pinch beside A's, along the edge, in turn
RELAY_TURNS_DEG = (0.0, 15.0, -15.0, 30.0, -30.0)   # ... off the fold line's direction
RELAY_INWARD_M = (0.02, 0.04)      # ... or pulled toward the fold line
RELAY_APPROACH_M = 0.08            # B comes in from the side, along the edge
RELAY_SHARES = (0.5, 0.4, 0.6, 0.3, 0.7)    # where along the way the hand-over is tried
A_PHASES = ("pre-grasp", "grasp", "lift", "hand-over", "release")
B_PHASES = ("pre-take", "take", "pre-place", "place", "retreat")


def _targets(task, fold, shift, offset, share, approach):
    """(A's targets, B's targets, A's and B's HandTasks) for a hand-over at ``share`` of
    the way, A pinching the cloth ``shift`` and B ``offset`` (vectors, metres) from the
    task's point."""
    g = np.asarray(task.point, float) + shift
    gb = np.asarray(task.point, float) + offset
    pb = np.asarray(fold.reflect(gb))
    carry = task.grasp_z + task.lift
    h = g + share * (np.asarray(task.place) + shift - g)
    hb = h + (gb - g)
    a = {"pre-grasp": np.array([*g, task.grasp_z + approach]),
         "grasp": np.array([*g, task.grasp_z]),
         "lift": np.array([*g, carry]),
         "hand-over": np.array([*h, carry]),
         "release": np.array([*h, carry + approach])}
    side = (gb - g) / np.linalg.norm(gb - g)
    b = {"pre-take": np.array([*(hb + RELAY_APPROACH_M * side), carry]),
         "take": np.array([*hb, carry]),
         "pre-place": np.array([*pb, max(carry, task.place_z + approach)]),
         "place": np.array([*pb, task.place_z]),
         "retreat": np.array([*pb, task.place_z + approach])}
    task_a = HandTask(task.hand, (float(g[0]), float(g[1])), (float(h[0]), float(h[1])),
                      task.grasp_z, float(carry), task.lift)    # A lets go in the air, at H
    task_b = HandTask(task.hand, (float(gb[0]), float(gb[1])), (float(pb[0]), float(pb[1])),
                      task.grasp_z, task.place_z, task.lift)
    return a, b, task_a, task_b


def _offsets(fold):
    """(A's shift, B's offset) from the task's point, in turn: A at the point and B
    beside it along the fold line either way, turned a little toward either side (a
    slanted line leaves the edge beside A's point off the line's direction); or both
    hands moved apart about the point (a narrow end, a scarf folded lengthwise first, has
    no room beside the point but has it either side: along a straight end any point
    folds by the same line); then all of these with the moved pinches pulled toward the
    fold line (an end laid askew, or a ragged one)."""
    t = np.asarray(fold.direction, float)
    n = np.asarray(fold.normal, float)
    zero = np.zeros(2)

    def beside():
        for d in RELAY_OFFSET_M:
            for turn in RELAY_TURNS_DEG:
                for sign in (1.0, -1.0):
                    a = np.radians(turn)
                    r = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
                    yield sign * d * (r @ t)

    for inward in (0.0, *RELAY_INWARD_M):
        pull = inward * n
        for v in beside():
            yield zero, v - pull
        for v in beside():
            yield -0.5 * v - pull, 0.5 * v - pull


def ground_relay(grounder, cloth, action, index, fold, task):
    """(GroundedMove, None) handing ``task``'s cloth point over between the arms, or
    (None, why not)."""
    inner = cloth.outline.buffer(-0.005)       # the grasp itself lies 1 cm inside the edge
    room = False
    for shift, offset in _offsets(fold):
        ga, gb = np.asarray(task.point) + shift, np.asarray(task.point) + offset
        if not (inner.contains(shapely.Point(*gb)) and inner.contains(shapely.Point(*ga))):
            continue          # a pinch would miss the edge
        room = True
        for share in RELAY_SHARES:
            ta, tb, task_a, task_b = _targets(task, fold, shift, offset, share,
                                              grounder.approach)
            for arms in (ARMS, ARMS[::-1]):
                move = _try(grounder, action, index, fold, task_a, task_b, ta, tb, arms)
                if move is not None:
                    return move, None
    if not room:
        return None, (f"no hand-over either: the cloth's edge has no room for a second "
                      f"hand {min(RELAY_OFFSET_M):.3f}-{max(RELAY_OFFSET_M):.2f} m beside "
                      "the first")
    return None, "no hand-over either: no collision-free poses and legs for one"


def _try(grounder, action, index, fold, task_a, task_b, ta, tb, arms):
    scene, park = grounder.scene, grounder._park
    a, b = arms
    opts_a, _ = grounder._rail_options(a, np.stack(list(ta.values())))
    opts_b, _ = grounder._rail_options(b, np.stack(list(tb.values())))
    if not opts_a or not opts_b:
        return None
    down = {arm: scene.layout.base_rotation(arm).T @ np.array([0.0, 0.0, -1.0])
            for arm in ARMS}
    # the fingers straddle the edge the cloth hangs from: they open across it, so the
    # grasp frame's x axis (across the fingers' travel) lies along the edge
    yaw = np.array([*fold.direction, 0.0])
    k = grounder.rail_candidates
    for ya, _ in opts_a[:k]:
        grounder._check_time(f"{action.label}, hand-over, {a} arm IK")
        scene.set_rail(b, opts_b[0][0])
        scene.set_joints(b, park[b])
        scene.set_rail(a, ya)
        pa, ok = grounder._solve_arm(a, ta, down[a], phases=A_PHASES, yaw=yaw)
        scene.set_joints(a, park[a])
        if not ok:
            continue
        at_handover = pa[3].ik.q
        # the taker's carriage away from the giver's: side by side their arms collide
        ys = sorted(opts_b, key=lambda yc: yc[1] + SIDE_BY_SIDE_COST * max(
            0.0, SIDE_BY_SIDE_M - abs(yc[0] - ya)))
        for yb, _ in ys[:k]:
            scene.set_rail(b, yb)
            held = (FINGER_CLOSED,)            # A holds the cloth until B has it
            partner = (a, [at_handover, at_handover, park[a], park[a], park[a]],
                       [held, (FINGER_CLOSED, FINGER_OPEN), None, None, None])
            pb, ok = grounder._solve_arm(b, tb, down[b], partner, phases=B_PHASES, yaw=yaw)
            if ok:      # A rises from the hand-over while B holds: A's release pose again
                ok = _release_beside(grounder, a, b, pa, pb, down[a], yaw)
            scene.set_joints(a, park[a])
            scene.set_joints(b, park[b])
            if not ok:
                continue
            legs = _legs(grounder, a, b, pa, pb, down, yaw)
            if legs is None:
                continue
            poses = {a: pa, b: pb}
            return GroundedMove(index, fold, {a: task_a, b: task_b},
                                {arm: scene.rail(arm) for arm in ARMS},
                                {arm: park[arm].copy() for arm in ARMS},
                                [p for arm in arms for p in poses[arm]], legs, 0.0,
                                {"from": a, "to": b, "point": pa[3].target})
    return None


def _release_beside(grounder, a, b, pa, pb, down_a, yaw):
    """A's release pose (solved with B parked) must also be free with B at its take;
    re-solve it there if not. Updates ``pa`` in place; False if no pose is free."""
    scene = grounder.scene
    scene.set_joints(b, pb[1].ik.q)
    scene.set_fingers(b, FINGER_CLOSED)       # B holds the cloth
    scene.set_joints(a, pa[4].ik.q)
    if not scene.in_collision():
        scene.set_fingers(b, FINGER_OPEN)
        return True

    def valid(q):
        scene.set_joints(a, q)
        return not scene.in_collision()

    yaw_b = scene.layout.base_rotation(a).T @ np.asarray(yaw)
    res = grounder.ik.solve(scene.to_base(a, pa[4].target), down_a, seed_q=pa[3].ik.q,
                            valid=valid, posture=grounder._posture[a], yaw=yaw_b)
    scene.set_fingers(b, FINGER_OPEN)
    if not res.success:
        return False
    pa[4] = type(pa[4])(pa[4].phase, a, pa[4].target, res)
    return True


def _legs(grounder, a, b, pa, pb, down, yaw):
    """The relay's legs, or None if one of them cannot be planned."""
    from ..errors import GroundingError

    scene, park, planner = grounder.scene, grounder._park, grounder.planner
    legs = []

    def ompl(name, arm, q0, q1):
        grounder._check_time(f"the {name} leg of the hand-over")
        path = planner.plan((arm,), q0, q1)
        legs.append(Leg(name, "ompl" if path.stats.planner == "RRTConnect" else "straight",
                        path, time_parameterise(path, corner_deg=CORNER_DEG)))

    def cart(name, arm, poses, k0, k1):
        path = grounder._cartesian((arm,), {arm: poses}, k0, k1, down, yaw)
        if path is None:
            ompl(name, arm, poses[k0].ik.q, poses[k1].ik.q)
        else:
            legs.append(Leg(name, "cartesian", path, time_parameterise(path, corner_deg=180.0)))

    def grip(name, arm, q, what):
        path, traj = _hold((arm,), q, GRIPPER_SECONDS)
        legs.append(Leg(name, "gripper", path, traj, {arm: what}))

    def fingers(arm, opening):
        set_fingers(scene, (arm,), opening)

    try:
        for arm in ARMS:
            scene.set_joints(arm, park[arm])
        ompl("transit", a, park[a], pa[0].ik.q)
        cart("descend", a, pa, 0, 1)
        grip("close", a, pa[1].ik.q, "close")
        fingers(a, FINGER_CLOSED)                 # A holds from here to its open
        cart("lift", a, pa, 1, 2)
        ompl("carry", a, pa[2].ik.q, pa[3].ik.q)
        scene.set_joints(a, pa[3].ik.q)           # A holds the cloth up while B comes
        ompl("transit", b, park[b], pb[0].ik.q)
        cart("descend", b, pb, 0, 1)
        grip("close", b, pb[1].ik.q, "close")
        fingers(b, FINGER_CLOSED)                 # B holds while A lets go and leaves
        scene.set_joints(b, pb[1].ik.q)
        grip("open", a, pa[3].ik.q, "open")
        fingers(a, FINGER_OPEN)
        cart("retreat", a, pa, 3, 4)
        ompl("return", a, pa[4].ik.q, park[a])
        scene.set_joints(a, park[a])
        ompl("carry", b, pb[1].ik.q, pb[2].ik.q)
        cart("lower", b, pb, 2, 3)
        grip("open", b, pb[3].ik.q, "open")
        fingers(b, FINGER_OPEN)
        cart("retreat", b, pb, 3, 4)
        ompl("return", b, pb[4].ik.q, park[b])
    except GroundingError:
        return None
    finally:
        set_fingers(scene, ARMS, FINGER_OPEN)
        for arm in ARMS:
            scene.set_joints(arm, park[arm])
    return legs

