"""Executing a grounded fold: replay in pybullet, pinch, carry, let go, fold the cloth world.

The arms are driven by pybullet's joint position motors along the time-parameterised
legs (targets and target velocities every physics step, Franka's joint torque limits),
so what they actually do includes the motors' tracking error. At the end of the descend
each hand closes where it actually is: it pinches the cloth if its fingertips are inside
the cloth's outline and no higher than ``PINCH_TOLERANCE_M`` above the cloth top; the
pinched cloth point is then attached to the gripper (it moves rigidly with the grasp
frame) until the hand opens, and is let go where the gripper actually is.

The cloth world is the cloth's physics: each move folds it along the line that the
actual pinch and release points define (``Fold.from_hands``), so a hand that slipped,
missed or placed off changes the fold exactly as far as it moved the cloth. Touching an
obstacle, the other arm or the table with anything but the fingertips is a protective
stop: the arms hold, the hands open, and the rest of the step is not done.

Along the way the paper's two lower spaces are logged (``spaces.py``): the actuator
space (7 joints per arm + a grasp bit per hand) and the union space (per hand: distance
to its cloth point, orientation relative to the cloth, grasp status).
"""

import time
from dataclasses import dataclass, field

import numpy as np
import shapely
import shapely.ops

from ..world.folding import Fold, FoldError
from .scene import ARM_JOINTS, ARMS, FINGER_CLOSED, FINGER_JOINTS, FINGER_OPEN, FINGERTIP_M
from .spaces import actuator_vector, union_vector

PINCH_TOLERANCE_M = 0.003   # fingertips at most this far above the cloth top pinch it
EDGE_TOLERANCE_M = 0.004    # ... and at most this far outside its outline
RELAY_TOLERANCE_M = 0.02    # a hand-over: the taker's fingertips this near the held edge
MAX_FORCE = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)   # Franka joint torque limits, N m
FINGER_FORCE = 20.0


@dataclass
class HandOutcome:
    """What one hand of a move did to the cloth."""

    arm: str
    hand: str
    planned_point: tuple
    planned_place: tuple
    pinch_at: tuple = None        # grasp frame (x, y, z) when the hand closed
    pinched: bool = False
    cloth_point: tuple = None     # (x, y) of the cloth it pinched
    released_at: tuple = None     # (x, y) of the cloth point when the hand let it go
    event: str = None             # "slip", "miss", "stop" or None

    @property
    def grasp_error_m(self):
        if self.pinch_at is None:
            return None
        return float(np.hypot(self.pinch_at[0] - self.planned_point[0],
                              self.pinch_at[1] - self.planned_point[1]))

    @property
    def place_error_m(self):
        if self.released_at is None:
            return None
        return float(np.hypot(self.released_at[0] - self.planned_place[0],
                              self.released_at[1] - self.planned_place[1]))

    def to_dict(self):
        def r(v):
            return None if v is None else [round(float(c), 5) for c in v]
        return {"arm": self.arm, "hand": self.hand, "planned_point": r(self.planned_point),
                "planned_place": r(self.planned_place), "pinch_at": r(self.pinch_at),
                "pinched": self.pinched, "cloth_point": r(self.cloth_point),
                "released_at": r(self.released_at),
                "event": self.event,
                "grasp_error_m": None if self.grasp_error_m is None
                else round(self.grasp_error_m, 5),
                "place_error_m": None if self.place_error_m is None
                else round(self.place_error_m, 5)}


@dataclass
class Trace:
    """Samples along the executed motion: time, leg, actuator (16) and union (12) space."""

    times: list = field(default_factory=list)
    legs: list = field(default_factory=list)
    actuator: list = field(default_factory=list)
    union: list = field(default_factory=list)

    def add(self, t, leg, a, u):
        self.times.append(float(t))
        self.legs.append(leg)
        self.actuator.append(np.asarray(a, float))
        self.union.append(np.asarray(u, float))

    def arrays(self):
        return (np.asarray(self.times), np.asarray(self.actuator).reshape(-1, 16),
                np.asarray(self.union).reshape(-1, 12))

    def to_dict(self):
        return {"times_s": [round(t, 4) for t in self.times], "legs": list(self.legs),
                "actuator": [[round(float(v), 5) for v in a] for a in self.actuator],
                "union": [[round(float(v), 5) for v in u] for u in self.union]}


@dataclass
class ExecutedMove:
    move: object
    hands: list
    before: object = None         # the cloth when the move began
    fold: object = None           # the Fold actually made (None: the cloth did not fold)
    stopped: str = None           # why a protective stop ended it
    rejected: str = None          # why the cloth world refused the fold
    tracking_error_rad: float = 0.0

    def fold_made(self):
        """The fold the hands made so far: each hand that pinched and let go carried its
        cloth point from where it took it to where it let go; a hand that never took hold
        leaves the cloth point it should have moved where it was."""
        pairs = []
        relay = self.move.handover is not None
        for h in self.hands:
            if h.pinched and h.released_at is not None:
                pairs.append((h.cloth_point, h.released_at))
            elif not h.pinched and not relay:   # (in a relay both hands hold one point)
                near = shapely.ops.nearest_points(self.before.outline,
                                                  shapely.Point(*h.planned_point))
                stay = near[0].coords[0]
                pairs.append((stay, stay))
        if not pairs:
            return None
        return Fold.from_hands(pairs)

    def to_dict(self):
        return {"fold_index": self.move.fold_index,
                "hands": [h.to_dict() for h in self.hands],
                "fold": None if self.fold is None else self.fold.to_dict(),
                "stopped": self.stopped, "rejected": self.rejected,
                "tracking_error_rad": round(self.tracking_error_rad, 5)}


@dataclass
class ExecutedStep:
    """A grounded FoldAction, executed: the moves, the cloth before and after, the trace."""

    grounded: object
    moves: list
    before: object
    after: object
    trace: Trace
    seconds: float
    sim_seconds: float
    fault: object = None

    @property
    def completed(self):
        return all(m.stopped is None for m in self.moves) and len(self.moves) == len(
            self.grounded.moves)

    def to_dict(self):
        return {"moves": [m.to_dict() for m in self.moves], "completed": self.completed,
                "fault": None if self.fault is None else self.fault.to_dict(),
                "cloth_before": self.before.summary(), "cloth_after": self.after.summary(),
                "execution_seconds": round(self.seconds, 4),
                "simulated_seconds": round(self.sim_seconds, 3)}


class _Stop(Exception):
    pass


@dataclass
class Executor:
    """Replays grounded steps in a ``RobotScene`` and folds the cloth world accordingly.

    ``dt``: physics step (s); ``trace_every``: physics steps between trace samples;
    ``settle_seconds``: the arms hold still this long before a hand closes or opens.
    """

    scene: object
    dt: float = 1.0 / 120.0       # tracks to 1e-4 rad, as 1/240 does, at half the cost
    trace_every: int = 6
    settle_seconds: float = 0.1
    position_gain: float = 0.3
    velocity_gain: float = 1.0
    show: bool = True             # draw the cloth and the held points in the scene

    def execute(self, grounded, cloth, fault=None, on_event=None) -> "ExecutedStep":
        """Execute ``grounded`` (a GroundedStep planned on ``cloth``) and return what
        happened. ``fault`` (``faults.StepFault``) injects an execution fault;
        ``on_event(name, executor, executed_move)`` is called when hands have closed
        ("grasp") and opened ("place", or "hand-over" in a relay), e.g. for pictures."""
        p, kw = self.scene.p, self.scene._kw
        p.setTimeStep(self.dt, **kw)
        t0 = time.perf_counter()
        trace = Trace()
        self._clock = 0.0
        self._step_count = 0
        before, current = cloth, cloth
        done = []
        obstacle = None
        if fault is not None:
            obstacle = fault.place_obstacle(self.scene, grounded)
        try:
            for k, move in enumerate(grounded.moves):
                em = self._move(move, current, trace, fault, k, on_event)
                done.append(em)
                if em.fold is not None:
                    try:
                        current = current.fold(em.fold)
                    except FoldError as exc:
                        em.rejected = str(exc)
                        em.fold = None
                if em.stopped:
                    break
        finally:
            if obstacle is not None:
                self.scene.remove_obstacle(obstacle)
        if self.show:
            self.scene.show_cloth(current)
        return ExecutedStep(grounded, done, before, current, trace,
                            time.perf_counter() - t0, self._clock, fault)

    # -- one move ------------------------------------------------------------------------
    def _drive(self, arm, q, qd):
        self.scene.p.setJointMotorControlArray(
            self.scene.arms[arm], list(ARM_JOINTS), self.scene.p.POSITION_CONTROL,
            targetPositions=list(map(float, q)), targetVelocities=list(map(float, qd)),
            forces=list(MAX_FORCE), positionGains=[self.position_gain] * 7,
            velocityGains=[self.velocity_gain] * 7, **self.scene._kw)

    def _fingers(self, arm, opening):
        p = self.scene.p
        p.setJointMotorControlArray(self.scene.arms[arm], list(FINGER_JOINTS), p.POSITION_CONTROL,
                                    targetPositions=[opening] * 2, forces=[FINGER_FORCE] * 2,
                                    **self.scene._kw)

    def _move(self, move, cloth, trace, fault, index, on_event):
        scene = self.scene
        for arm in ARMS:
            scene.set_rail(arm, move.rails[arm])
            scene.set_joints(arm, move.start[arm])
            scene.set_fingers(arm, FINGER_OPEN)
            self._drive(arm, move.start[arm], np.zeros(7))
            self._fingers(arm, FINGER_OPEN)
        if self.show:
            scene.show_cloth(cloth)
        hands = {arm: HandOutcome(arm, t.hand, t.point, t.place)
                 for arm, t in move.assignment.items()}
        state = _HandState(move, cloth, hands)
        em = ExecutedMove(move, list(hands.values()), cloth)
        targets = {arm: np.asarray(move.start[arm], float) for arm in ARMS}
        try:
            for leg in move.legs:
                slip = fault.slip_for(index, move, leg.name) if fault is not None else {}
                self._run_leg(leg, targets, state, trace, em, slip, hands)
                if leg.gripper:
                    self._settle(targets, state, trace, leg.name, em)
                    for arm, what in leg.gripper.items():
                        if what == "close":
                            self._close(arm, state, hands[arm], cloth)
                        else:
                            self._release(arm, state, hands[arm])
                    if on_event is not None:
                        handed = any(hands[a].event == "handed over" for a in leg.gripper)
                        on_event("grasp" if "close" in leg.gripper.values()
                                 else "hand-over" if handed else "place", self, em)
        except _Stop as stop:
            em.stopped = str(stop)
            for arm in move.assignment:
                if state.held.get(arm) is not None:
                    self._release(arm, state, hands[arm], event="stop")
        em.fold = em.fold_made()
        return em

    def _sample(self, state, leg_name, trace):
        scene = self.scene
        q = {arm: scene.joints(arm) for arm in ARMS}
        frames = {arm: scene.grasp_frame(arm) for arm in ARMS}
        state.follow(scene, frames, self.show)
        trace.add(self._clock, leg_name,
                  actuator_vector(q, state.closed),
                  union_vector(frames, state.reference_points(), state.cloth.frame_angle,
                               {a: state.held.get(a) is not None for a in ARMS}))

    def _physics_step(self, state, leg_name, trace, em):
        scene = self.scene
        scene.p.stepSimulation(**scene._kw)
        self._clock += self.dt
        self._step_count += 1
        if state.held:
            state.follow(scene, {a: scene.grasp_frame(a) for a in state.held}, self.show)
        if self._step_count % self.trace_every == 0:
            self._sample(state, leg_name, trace)
        if self._step_count % 4 == 0:
            hit = self._contact()
            if hit is not None:
                raise _Stop(f"protective stop in the {leg_name} leg: the {hit[0]} arm "
                            f"(link {hit[1]}) touched {hit[2]}")

    def _contact(self):
        """A contact that stops the robot: (arm, link, what) or None."""
        scene = self.scene
        p, kw = scene.p, scene._kw
        for arm in ARMS:
            body = scene.arms[arm]
            for ob in scene.obstacles:
                for c in p.getContactPoints(bodyA=body, bodyB=ob, **kw):
                    if c[8] < 0.0:
                        return arm, c[3], "an obstacle"
            other = scene.arms[ARMS[1 - ARMS.index(arm)]]
            if arm == ARMS[0]:
                for c in p.getContactPoints(bodyA=body, bodyB=other, **kw):
                    if c[8] < 0.0:
                        return arm, c[3], "the other arm"
            for c in p.getContactPoints(bodyA=body, bodyB=scene.table, **kw):
                if c[8] < -0.002 and c[3] not in FINGER_JOINTS:
                    return arm, c[3], "the table"
        return None

    def _run_leg(self, leg, targets, state, trace, em, slip, hands):
        traj = leg.trajectory
        n = max(1, int(np.ceil(traj.duration / self.dt)))
        arms = leg.arms
        for i in range(1, n + 1):
            t = i * self.dt
            q, qd = traj.at(t)
            for j, arm in enumerate(arms):
                targets[arm] = q[7 * j:7 * j + 7]
                self._drive(arm, targets[arm], qd[7 * j:7 * j + 7])
            for arm, frac in slip.items():
                if state.held.get(arm) is not None and t >= frac * traj.duration:
                    self._release(arm, state, hands[arm], event="slip")
            self._physics_step(state, leg.name, trace, em)
        for arm in arms:
            err = float(np.abs(self.scene.joints(arm) - targets[arm]).max())
            em.tracking_error_rad = max(em.tracking_error_rad, err)

    def _settle(self, targets, state, trace, leg_name, em):
        for arm in ARMS:
            self._drive(arm, targets[arm], np.zeros(7))
        for _ in range(int(round(self.settle_seconds / self.dt))):
            self._physics_step(state, leg_name, trace, em)

    def _close(self, arm, state, hand, cloth):
        scene = self.scene
        self._fingers(arm, FINGER_CLOSED)
        state.closed[arm] = True
        pos, rot = scene.grasp_frame(arm)
        hand.pinch_at = tuple(float(v) for v in pos)
        relay = state.move.handover
        if relay is not None and arm == relay["to"]:
            self._take(arm, state, hand, pos, rot, relay["from"])
            return
        tip = pos[2] - FINGERTIP_M
        xy = pos[:2]
        inside = cloth.outline.buffer(EDGE_TOLERANCE_M).contains(shapely.Point(*xy))
        top = float(cloth.height_at(xy)) if inside else 0.0
        if inside and tip <= top + PINCH_TOLERANCE_M:
            hand.pinched = True
            hand.cloth_point = (float(xy[0]), float(xy[1]))
            point = np.array([xy[0], xy[1], top])
            state.attach(arm, point, pos, rot)
        else:
            hand.event = "miss"

    def _take(self, arm, state, hand, pos, rot, giver):
        """A hand-over: ``arm`` pinches the edge held up by ``giver`` if its fingertips
        are where the cloth beside the giver's fingers hangs."""
        tip = pos + FINGERTIP_M * rot[:, 2]
        beside = np.subtract(state.planned[arm], state.planned[giver])
        if state.held.get(giver) is not None:
            expected = state.points[giver] + np.array([beside[0], beside[1], 0.0])
            if float(np.linalg.norm(tip - expected)) <= RELAY_TOLERANCE_M:
                flat = np.asarray(state.hands[giver].cloth_point) \
                    + (tip[:2] - state.points[giver][:2])
                hand.pinched = True
                hand.cloth_point = (float(flat[0]), float(flat[1]))
                hand.event = "take"
                state.attach(arm, tip, pos, rot)
                state.took[arm] = giver
                return
        hand.event = "miss"

    def _release(self, arm, state, hand, event=None):
        self._fingers(arm, FINGER_OPEN)
        state.closed[arm] = False
        if any(g == arm and state.held.get(t) is not None for t, g in state.took.items()):
            state.held.pop(arm, None)          # handed over: the other hand holds it now
            hand.event = "handed over"
            return
        point = state.detach(arm)
        if point is not None:
            hand.released_at = (float(point[0]), float(point[1]))
            if event:
                hand.event = event


class _HandState:
    """The cloth points the hands hold, and where each hand's cloth point is."""

    def __init__(self, move, cloth, hands):
        self.move = move
        self.cloth = cloth
        self.hands = hands
        self.closed = {a: False for a in ARMS}
        self.held = {}                 # arm -> offset of the point in the grasp frame
        self.points = {}               # arm -> current (x, y, z) of its cloth point
        self.took = {}                 # arm -> the arm it took the cloth from (hand-over)
        self.planned = {arm: t.point for arm, t in move.assignment.items()}
        for arm, t in move.assignment.items():
            z = float(cloth.height_at(t.point))
            self.points[arm] = np.array([t.point[0], t.point[1], z])
        outline = cloth.outline
        self._outline = outline

    def attach(self, arm, point, pos, rot):
        self.points[arm] = np.asarray(point, float)
        self.held[arm] = rot.T @ (self.points[arm] - pos)

    def detach(self, arm):
        off = self.held.pop(arm, None)
        if off is None:
            return None
        pt = self.points[arm]
        pt = np.array([pt[0], pt[1], 0.0])     # it falls onto the cloth or the table
        self.points[arm] = pt
        return pt

    def follow(self, scene, frames, show):
        for arm, off in self.held.items():
            pos, rot = frames[arm] if arm in frames else scene.grasp_frame(arm)
            self.points[arm] = pos + rot @ off
        if show:
            for arm, pt in self.points.items():
                scene.set_marker(f"cloth point {arm}", pt)

    def reference_points(self):
        """Each hand's cloth point; an idle hand's is the nearest point of the cloth."""
        out = {}
        for arm in ARMS:
            if arm in self.points:
                out[arm] = self.points[arm]
        return out, self._outline
