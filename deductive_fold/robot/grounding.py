"""Grounding a fold on the robot: poses from the fold primitive, arms, rails, IK, motion.

A ``FoldAction`` is cut into *moves*, one per fold line: a one- or two-hand fold is one
move, ``fold_sleeves`` (two lines, one hand each) is two one-hand moves, since both hands
at once collide over the middle of the shirt. For each move:

1. Hand tasks. Each grasp of the line becomes a grasp and a place point for one hand,
   gripper down: the fingertips go to ``PINCH_CLEARANCE_M`` above the table at the grasp
   point (pinching every layer of the flap's edge) and put it down on the stack at the
   place point. Around them: a pre-grasp ``approach`` above the grasp, a lift and a
   pre-place at the carry height (a share of the hand's travel), a retreat above the place.
2. Arms and rails. Both ways of giving the grasps to the arms are ranked by how far the
   points lie from a comfortable reach of the rails; for each arm the carriage position
   along its rail is searched on a grid, inside a generous reach envelope first (nothing
   inside it: "unreachable grasp"), then by IK. A one-hand move parks the idle arm at
   the far end of its rail.
3. IK (``ik.py``) for every pose, each seeded from the one before, collision-free
   against the table, the gantry, the other arm (at the same phase) and itself
   (nothing found: "IK failure").
4. Legs. Transit, carry and return are OMPL RRTConnect legs (``motion.py``) of the
   working arms (14-D when both work); descend, lift, lower and retreat are Cartesian:
   IK every 2 cm along the vertical line, seeded by the step before. Every leg is
   collision-checked and time-parameterised; gripper legs close or open the fingers.

Nothing is returned half done: ``ground`` gives a complete ``GroundedStep`` or raises a
``GroundingError`` with a one-line reason.
"""

import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import GroundingError
from .ik import IKResult, IKSolver
from .motion import (
    CORNER_DEG,
    JointPath,
    MotionPlanner,
    PlanStats,
    Trajectory,
    time_parameterise,
)
from .scene import ARMS, FINGER_CLOSED, FINGER_OPEN, FINGERTIP_M

APPROACH_M = 0.08           # pre-grasp and retreat above the grasp and place points
PINCH_CLEARANCE_M = 0.001   # the fingertips stop this far above the table to pinch
LIFT_SHARE = 0.35           # the carry rises to this share of the hand's travel ...
LIFT_RANGE_M = (0.08, 0.22)  # ... within these heights above the grasp point
CARTESIAN_STEP_M = 0.02
GRIPPER_SECONDS = 0.4       # to close or open the fingers
ENVELOPE_M = (0.05, 0.80)   # horizontal distance from a carriage that IK may reach
COMFORT_M = 0.42            # ... and where it reaches best
RAIL_SPREAD_M = 0.06        # carriage positions tried by IK lie this far apart
SIDE_BY_SIDE_M = 0.35       # two working carriages closer than this ...
SIDE_BY_SIDE_COST = 0.5     # ... cost this much more per metre closer
PHASES = ("pre-grasp", "grasp", "lift", "pre-place", "place", "retreat")
# The fingers at each pose (relay.py's phases too): a pose where the hand closes or opens
# must be free both ways, for in the gap between open fingers the other hand may lie,
# which the closing fingers then sweep.
FINGERS = {"pre-grasp": (FINGER_OPEN,), "grasp": (FINGER_OPEN, FINGER_CLOSED),
           "lift": (FINGER_CLOSED,), "pre-place": (FINGER_CLOSED,),
           "place": (FINGER_CLOSED, FINGER_OPEN), "retreat": (FINGER_OPEN,),
           "hand-over": (FINGER_CLOSED, FINGER_OPEN), "release": (FINGER_OPEN,),
           "pre-take": (FINGER_OPEN,), "take": (FINGER_OPEN, FINGER_CLOSED)}
# ... and along each leg: a hand holds the cloth from its close to its open.
HOLDING_LEGS = ("lift", "carry", "lower")


@dataclass(frozen=True)
class HandTask:
    """One hand's part of a move, in the table frame (metres)."""

    hand: str                 # the primitive's name for the hand ("left"/"right")
    point: tuple              # (x, y) of the cloth point to pinch
    place: tuple              # (x, y) where it goes
    grasp_z: float            # grasp frame height at the pinch
    place_z: float            # grasp frame height when it lets go
    lift: float               # carry height above the grasp frame at the pinch

    def targets(self, approach=APPROACH_M):
        """The six poses (grasp frame positions) of ``PHASES``."""
        gx, gy = self.point
        px, py = self.place
        carry = self.grasp_z + self.lift
        return {"pre-grasp": np.array([gx, gy, self.grasp_z + approach]),
                "grasp": np.array([gx, gy, self.grasp_z]),
                "lift": np.array([gx, gy, carry]),
                "pre-place": np.array([px, py, max(carry, self.place_z + approach)]),
                "place": np.array([px, py, self.place_z]),
                "retreat": np.array([px, py, self.place_z + approach])}

    @property
    def travel(self):
        return float(np.hypot(self.place[0] - self.point[0], self.place[1] - self.point[1]))

    def to_dict(self):
        return {"hand": self.hand, "point": [round(float(v), 5) for v in self.point],
                "place": [round(float(v), 5) for v in self.place],
                "grasp_z": round(self.grasp_z, 5), "place_z": round(self.place_z, 5),
                "lift": round(self.lift, 4), "travel": round(self.travel, 4)}


def hand_tasks(cloth, grasps):
    """HandTasks of the grasps of one fold line on ``cloth``."""
    tasks = []
    for g in grasps:
        flap = float(cloth.height_at(g.point))
        below = float(cloth.height_at(g.place))
        travel = float(np.hypot(g.place[0] - g.point[0], g.place[1] - g.point[1]))
        lift = float(np.clip(LIFT_SHARE * travel, *LIFT_RANGE_M))
        tasks.append(HandTask(g.hand, tuple(map(float, g.point)), tuple(map(float, g.place)),
                              PINCH_CLEARANCE_M + FINGERTIP_M,
                              below + flap + FINGERTIP_M, lift))
    return tasks


def split_moves(action):
    """[(fold index, grasps)]: each fold line with the grasps that make it. A grasp
    belongs to the line that mirrors it onto its place point."""
    if len(action.folds) == 1:
        return [(0, list(action.grasps))]
    groups = {i: [] for i in range(len(action.folds))}
    for g in action.grasps:
        err = [float(np.hypot(*(np.asarray(f.reflect(g.point)) - np.asarray(g.place))))
               for f in action.folds]
        groups[int(np.argmin(err))].append(g)
    return [(i, gs) for i, gs in groups.items() if gs]


@dataclass
class Pose:
    """One IK solution: the phase, the arm, the target and what the solver did."""

    phase: str
    arm: str
    target: np.ndarray
    ik: IKResult

    def to_dict(self):
        return {"phase": self.phase, "arm": self.arm,
                "target": [round(float(v), 5) for v in self.target], "ik": self.ik.to_dict()}


@dataclass
class Leg:
    """A piece of motion: OMPL, Cartesian or gripper, with its time law. ``gripper``
    says what the fingers do at its end ({arm: "close"|"open"}, empty if nothing)."""

    name: str
    kind: str
    path: JointPath
    trajectory: Trajectory
    gripper: dict = field(default_factory=dict)

    @property
    def arms(self):
        return self.path.arms

    def to_dict(self):
        return {"name": self.name, "kind": self.kind, "arms": list(self.arms),
                "gripper": dict(self.gripper), "stats": self.path.stats.to_dict(),
                "trajectory": self.trajectory.to_dict()}


@dataclass
class GroundedMove:
    """One fold line made by one or two hands."""

    fold_index: int
    fold: object
    assignment: dict          # arm -> HandTask
    rails: dict               # arm -> carriage y
    start: dict               # arm -> joints at the start (parked)
    poses: list
    legs: list
    seconds: float
    handover: dict = None     # a relay: {"from": arm, "to": arm, "point": xyz} (relay.py)

    @property
    def arms(self):
        return tuple(a for a in ARMS if a in self.assignment)

    @property
    def idle(self):
        return [a for a in ARMS if a not in self.assignment]

    def pose(self, arm, phase):
        return next(p for p in self.poses if p.arm == arm and p.phase == phase)

    def to_dict(self):
        return {"fold_index": self.fold_index, "fold": self.fold.to_dict(),
                "arms": {a: t.to_dict() for a, t in self.assignment.items()},
                "idle": self.idle,
                "rails": {a: round(float(y), 4) for a, y in self.rails.items()},
                "start": {a: [round(float(v), 5) for v in q] for a, q in self.start.items()},
                "poses": [p.to_dict() for p in self.poses],
                "legs": [leg.to_dict() for leg in self.legs],
                "handover": None if self.handover is None else {
                    "from": self.handover["from"], "to": self.handover["to"],
                    "point": [round(float(v), 5) for v in self.handover["point"]]},
                "seconds": round(self.seconds, 4)}


@dataclass
class GroundedStep:
    """A whole FoldAction grounded: its moves, in order."""

    action: object
    moves: list
    seconds: float

    def statistics(self):
        ik = [p.ik for m in self.moves for p in m.poses]
        legs = [leg for m in self.moves for leg in m.legs if leg.kind == "ompl"]
        return {"ik_solves": len(ik),
                "ik_median_ms": round(1e3 * float(np.median([r.seconds for r in ik])), 3),
                "ik_restarts": int(sum(r.restarts for r in ik)),
                "ompl_legs": len(legs),
                "ompl_median_ms": round(1e3 * float(np.median(
                    [leg.path.stats.plan_seconds for leg in legs])), 3) if legs else None,
                "motion_seconds": round(sum(leg.trajectory.duration for m in self.moves
                                            for leg in m.legs), 3),
                "grounding_seconds": round(self.seconds, 4)}

    def to_dict(self):
        return {"action": self.action.to_dict(), "moves": [m.to_dict() for m in self.moves],
                "statistics": self.statistics()}


def set_fingers(scene, arms, opening):
    """Pose the fingers of ``arms`` as they will be (collision checks see them)."""
    for a in arms:
        scene.set_fingers(a, opening)


def _hold(arms, q, seconds):
    """A leg that keeps still for ``seconds`` (the fingers move meanwhile)."""
    w = np.stack([q, q])
    traj = Trajectory(tuple(arms), w, [(0, 1, 0.0, float(seconds), 0.5)])
    return JointPath(tuple(arms), w, PlanStats("gripper", len(q), "exact solution", 0.0, 0.0,
                                               2, 2, 0.0, 0.0, 0)), traj


@dataclass
class Grounder:
    """Grounds FoldActions on a ``RobotScene`` (see the module docstring)."""

    scene: object
    ik: IKSolver = None
    planner: MotionPlanner = None
    approach: float = APPROACH_M
    rail_step: float = 0.02
    rail_candidates: int = 5
    max_seconds: float = 20.0
    seed: int = 0

    def __post_init__(self):
        if self.ik is None:
            self.ik = IKSolver(posture=self.scene.layout.posture, seed=self.seed)
        lay = self.scene.layout
        self._park = {a: lay.park_of(a) for a in ARMS}
        self._posture = {a: lay.posture_of(a) for a in ARMS}
        if self.planner is None:
            self.planner = MotionPlanner(self.scene, seed=self.seed + 1)

    # -- public --------------------------------------------------------------------------
    def ground(self, cloth, action, retarget=None) -> GroundedStep:
        """Ground ``action`` (a FoldAction planned on ``cloth``). ``retarget(move index,
        fold, cloth, [HandTask]) -> [HandTask]`` may change what the hands aim at (fault
        injection: a robot whose idea of the cloth is off)."""
        t0 = time.perf_counter()
        self._deadline = t0 + self.max_seconds
        self.ik.reseed(self.seed)
        moves, current = [], cloth
        for index, grasps in split_moves(action):
            tasks = hand_tasks(current, grasps)
            if retarget is not None:
                tasks = retarget(len(moves), action.folds[index], current, tasks)
            moves.append(self._move(current, action, index, tasks))
            current = current.fold(action.folds[index])
        return GroundedStep(action, moves, time.perf_counter() - t0)

    # -- one move ------------------------------------------------------------------------
    def _check_time(self, what):
        if time.perf_counter() > self._deadline:
            raise GroundingError("time-out", f"grounding took longer than {self.max_seconds:g} s "
                                             f"(at {what})")

    def _rail_options(self, arm, points):
        """Carriage positions of ``arm`` whose reach envelope holds every point, best
        first (the farthest point nearest the comfortable reach)."""
        lay = self.scene.layout
        x = lay.rail_x[ARMS.index(arm)]
        ys = np.arange(lay.rail_y[0], lay.rail_y[1] + 1e-9, self.rail_step)
        pts = np.asarray(points)[:, :2]
        r = np.hypot(pts[None, :, 0] - x, pts[None, :, 1] - ys[:, None])
        inside = np.all((r >= ENVELOPE_M[0]) & (r <= ENVELOPE_M[1]), axis=1)
        cost = np.max(np.abs(r - COMFORT_M), axis=1)
        order = np.argsort(np.where(inside, cost, np.inf), kind="stable")
        picked = []
        for i in order:     # candidates apart: a pose blocked at one is blocked next to it
            if inside[i] and all(abs(ys[i] - y) >= RAIL_SPREAD_M for y, _ in picked):
                picked.append((float(ys[i]), float(cost[i])))
        return picked, float(cost[order[0]])

    def _park_rail(self, arm, points):
        """The carriage position of an idle arm: as far from the work as its rail allows."""
        lay = self.scene.layout
        ys = np.arange(lay.rail_y[0], lay.rail_y[1] + 1e-9, self.rail_step)
        x = lay.rail_x[ARMS.index(arm)]
        pts = np.asarray(points)[:, :2]
        d = np.min(np.hypot(pts[None, :, 0] - x, pts[None, :, 1] - ys[:, None]), axis=1)
        return float(ys[int(np.argmax(d))])

    def _solve_arm(self, arm, targets, down, partner=None, phases=PHASES, yaw=None):
        """IK for the ``phases`` of one arm at its current rail, each seeded by the one
        before, free of collision with the fingers as they are there (``FINGERS``);
        ``partner`` = (other arm, its joints at each phase[, its fingers at each phase])
        puts the other arm there while solving (its fingers, by default, as this arm's:
        the hands of a two-hand move close and open together). ([Pose], all solved)."""
        scene = self.scene
        poses, q = [], None
        yaw_b = None if yaw is None else scene.layout.base_rotation(arm).T @ np.asarray(yaw)
        fingers = ()

        def valid(qq):
            scene.set_joints(arm, qq)
            for own, other in fingers:
                scene.set_fingers(arm, own)
                if partner is not None:
                    scene.set_fingers(partner[0], other)
                if scene.in_collision():
                    return False
            return True

        try:
            for k, phase in enumerate(phases):
                if partner is not None:
                    scene.set_joints(partner[0], partner[1][k])
                    theirs = partner[2][k] if len(partner) > 2 else None
                    fingers = [(f, f if theirs is None else g) for f in FINGERS[phase]
                               for g in (theirs or (f,))]
                else:
                    fingers = [(f, None) for f in FINGERS[phase]]
                tgt = targets[phase]
                local = scene.to_base(arm, tgt)
                res = self.ik.solve(local, down, seed_q=q, valid=valid,
                                    posture=self._posture[arm], yaw=yaw_b)
                if not res.success and q is not None:
                    # A seeded solve that fails gets the full restarts from the posture.
                    res = self.ik.solve(local, down, valid=valid, posture=self._posture[arm],
                                        yaw=yaw_b)
                poses.append(Pose(phase, arm, tgt, res))
                if not res.success:
                    return poses, False
                q = res.q
            return poses, True
        finally:
            set_fingers(scene, ARMS, FINGER_OPEN)

    def _move(self, cloth, action, index, tasks):
        t0 = time.perf_counter()
        fold = action.folds[index]
        targets = [t.targets(self.approach) for t in tasks]
        points = [np.stack(list(tg.values())) for tg in targets]
        if len(tasks) == 1:
            assignments = [(arm,) for arm in ARMS]
        else:
            assignments = [ARMS, ARMS[::-1]]
        options = []
        for arms in assignments:
            per_arm = [self._rail_options(a, pts) for a, pts in zip(arms, points)]
            if all(opts for opts, _ in per_arm):
                options.append((max(c for _, c in per_arm), arms, [o for o, _ in per_arm]))
        where = "; ".join(f"{t.hand} hand at ({t.point[0]:.3f}, {t.point[1]:.3f}) -> "
                          f"({t.place[0]:.3f}, {t.place[1]:.3f})" for t in tasks)
        why_not = ""
        if not options and len(tasks) == 1:
            # too far for one arm: one carries it part way and hands it to the other
            from .relay import ground_relay
            move, why_not = ground_relay(self, cloth, action, index, fold, tasks[0])
            if move is not None:
                move.seconds = time.perf_counter() - t0
                return move
        if not options:
            raise GroundingError("unreachable grasp",
                                 f"{action.label}: no rail position puts {where} within "
                                 f"{ENVELOPE_M[1]:.2f} m of an arm"
                                 + (f"; {why_not}" if why_not else ""))
        options.sort(key=lambda o: o[0])
        failure = None
        for _, arms, rails in options:
            found = self._try(cloth, action, index, fold, tasks, targets, points, arms, rails)
            if isinstance(found, GroundedMove):
                found.seconds = time.perf_counter() - t0
                return found
            failure = failure or found
        raise failure or GroundingError("IK failure", f"{action.label}: {where}")

    def _try(self, cloth, action, index, fold, tasks, targets, points, arms, rails):
        """Ground the move with this arm assignment; a GroundedMove, or the GroundingError
        that stopped it. The first arm's carriage positions are tried in turn; for each,
        the second arm's, with the first arm at the same phase of the fold; poses between
        which a leg finds no path are given up for the next positions."""
        scene = self.scene
        lay = scene.layout
        idle = [a for a in ARMS if a not in arms]
        park = self._park
        for a in idle:
            scene.set_rail(a, self._park_rail(a, np.concatenate(points)))
            scene.set_joints(a, park[a])
        down = {a: lay.base_rotation(a).T @ np.array([0.0, 0.0, -1.0]) for a in ARMS}
        first, second = arms[0], arms[1] if len(arms) == 2 else None
        if second is not None:          # out of the way while the first arm is solved
            scene.set_rail(second, rails[1][0][0])
            scene.set_joints(second, park[second])
        failed, no_legs = None, None
        for ya, _ in rails[0][:self.rail_candidates]:
            self._check_time(f"{action.label}, {first} arm IK")
            scene.set_rail(first, ya)
            pa, ok = self._solve_arm(first, targets[0], down[first])
            scene.set_joints(first, park[first])
            if not ok:
                failed = failed or (first, pa[-1].phase, tasks[0])
                continue
            if second is None:
                seconds = [None]
            else:
                # carriages side by side get in each other's way: try them later
                seconds = [yb for yb, _ in sorted(rails[1], key=lambda yc: yc[1]
                                                  + SIDE_BY_SIDE_COST * max(
                                                      0.0, SIDE_BY_SIDE_M - abs(yc[0] - ya)))]
            for yb in seconds[:self.rail_candidates]:
                poses = {first: pa}
                if second is not None:
                    self._check_time(f"{action.label}, {second} arm IK")
                    scene.set_rail(second, yb)
                    pb, ok = self._solve_arm(second, targets[1], down[second],
                                             (first, [p.ik.q for p in pa]))
                    scene.set_joints(first, park[first])
                    scene.set_joints(second, park[second])
                    if not ok:
                        failed = (second, pb[-1].phase, tasks[1])
                        continue
                    poses[second] = pb
                try:
                    legs = self._legs(arms, poses, park)
                except GroundingError as exc:
                    # no path between these poses: other carriage positions give others
                    no_legs = no_legs or exc
                    continue
                start = {a: park[a].copy() for a in ARMS}
                flat = [p for a in arms for p in poses[a]]
                return GroundedMove(index, fold, dict(zip(arms, tasks)),
                                    {a: scene.rail(a) for a in ARMS}, start, flat, legs, 0.0)
        if no_legs is not None:
            return no_legs
        arm, phase, t = failed
        return GroundingError(
            "IK failure", f"{action.label}: the {arm} arm finds no collision-free {phase} "
            f"pose for the point ({t.point[0]:.3f}, {t.point[1]:.3f}) -> "
            f"({t.place[0]:.3f}, {t.place[1]:.3f}) at {self.rail_candidates} rail positions")

    # -- legs ----------------------------------------------------------------------------
    def _cartesian(self, arms, poses, k0, k1, down, yaw=None):
        """Straight motion of the grasp frames from phase k0 to phase k1: IK every
        CARTESIAN_STEP_M, each seeded by the last; a JointPath or None."""
        scene = self.scene
        per_arm = []
        for arm in arms:
            yaw_b = None if yaw is None else scene.layout.base_rotation(arm).T @ np.asarray(yaw)
            p0, p1 = poses[arm][k0], poses[arm][k1]
            n = max(1, int(np.ceil(np.linalg.norm(p1.target - p0.target) / CARTESIAN_STEP_M)))
            qs, q = [p0.ik.q], p0.ik.q
            for i in range(1, n):
                tgt = p0.target + (p1.target - p0.target) * i / n
                res = self.ik.solve(scene.to_base(arm, tgt), down[arm], seed_q=q,
                                    posture=self._posture[arm], yaw=yaw_b)
                if not res.success or np.abs(res.q - q).max() > 0.5:
                    return None
                q = res.q
                qs.append(q)
            qs.append(p1.ik.q)
            per_arm.append(qs)
        n = max(len(qs) for qs in per_arm)
        rows = []
        for i in range(n):      # the arms in step: the shorter one waits at its end
            rows.append(np.concatenate([qs[min(i, len(qs) - 1)] for qs in per_arm]))
        w = np.array(rows)
        t0 = time.perf_counter()
        c0 = self.planner.checks
        for a, b in zip(w[:-1], w[1:]):
            if not self.planner.check_segment(arms, a, b):
                return None
        length = float(np.linalg.norm(np.diff(w, axis=0), axis=1).sum())
        return JointPath(tuple(arms), w, PlanStats("cartesian", w.shape[1], "exact solution",
                                                   time.perf_counter() - t0, 0.0, len(w),
                                                   len(w), length, length,
                                                   self.planner.checks - c0))

    def _legs(self, arms, poses, park):
        scene = self.scene
        down = {a: scene.layout.base_rotation(a).T @ np.array([0.0, 0.0, -1.0]) for a in ARMS}
        k = {ph: i for i, ph in enumerate(PHASES)}

        def q_of(phase):
            return np.concatenate([poses[a][k[phase]].ik.q for a in arms])

        q_park = np.concatenate([park[a] for a in arms])
        for a in arms:
            scene.set_joints(a, park[a])
        legs = []

        def ompl(name, q0, q1):
            self._check_time(f"the {name} leg")
            set_fingers(scene, arms, FINGER_CLOSED if name in HOLDING_LEGS else FINGER_OPEN)
            path = self.planner.plan(arms, q0, q1)
            legs.append(Leg(name, "ompl" if path.stats.planner == "RRTConnect" else "straight",
                            path, time_parameterise(path, corner_deg=CORNER_DEG)))

        def cart(name, ph0, ph1):
            set_fingers(scene, arms, FINGER_CLOSED if name in HOLDING_LEGS else FINGER_OPEN)
            path = self._cartesian(arms, poses, k[ph0], k[ph1], down)
            if path is None:        # not straight: plan it
                ompl(name, q_of(ph0), q_of(ph1))
                return
            legs.append(Leg(name, "cartesian", path, time_parameterise(path, corner_deg=180.0)))

        def grip(name, phase, what):
            path, traj = _hold(arms, q_of(phase), GRIPPER_SECONDS)
            legs.append(Leg(name, "gripper", path, traj, {a: what for a in arms}))

        try:
            # the descend's end and the lift's start check the grasp pose with the
            # fingers open and closed, the lower's end and the retreat's start the place
            ompl("transit", q_park, q_of("pre-grasp"))
            cart("descend", "pre-grasp", "grasp")
            grip("close", "grasp", "close")
            cart("lift", "grasp", "lift")
            ompl("carry", q_of("lift"), q_of("pre-place"))
            cart("lower", "pre-place", "place")
            grip("open", "place", "open")
            cart("retreat", "place", "retreat")
            ompl("return", q_of("retreat"), q_park)
        finally:
            set_fingers(scene, arms, FINGER_OPEN)
            for a in arms:
                scene.set_joints(a, park[a])
        return legs
