"""Collision-free joint-space motion: OMPL RRTConnect for one arm (7-D) or both together
(14-D), pybullet collision checks, path simplification, and a time law.

A leg plans the moving arms from a start to a goal configuration while the other arm
stays where the scene has it. Valid states touch nothing (``RobotScene.collisions``: the
table, the other arm within its clearance, the gantry, obstacles, itself). OMPL's global
seed is set before every plan (``ompl.util.RNG.setSeed``) and all its objects are made
afresh, so the same leg gives the same path. Paths are simplified with ``reduceVertices``
then ``ropeShortcutPath`` (a tenth of ``simplifyMax``'s time for about the same path).

The time law moves along the collision-checked polyline itself (so the executed motion
is exactly the checked path) with trapezoidal speed profiles within the joint velocity
and acceleration limits, rest to rest between the corners where the path turns by more
than ``CORNER_DEG`` (a Cartesian leg's closely spaced vertices are one run).
"""

import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import GroundingError

# Franka's published joint limits (rad/s, rad/s^2), scaled down for a cloth fold.
PANDA_VELOCITY = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])
PANDA_ACCELERATION = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])
VELOCITY_SCALE = 0.5
ACCELERATION_SCALE = 0.3
CORNER_DEG = 20.0          # an OMPL path stops where it turns more than this
ROPE_DELTA = 2.0           # ropeShortcutPath's step (1.0 doubles the checks for 8% shorter)


@dataclass
class PlanStats:
    """What planning one leg took."""

    planner: str
    dim: int
    status: str
    plan_seconds: float = 0.0
    simplify_seconds: float = 0.0
    raw_states: int = 0
    states: int = 0
    raw_length: float = 0.0
    length: float = 0.0
    checks: int = 0

    def to_dict(self):
        return {"planner": self.planner, "dim": self.dim, "status": self.status,
                "plan_ms": round(1e3 * self.plan_seconds, 2),
                "simplify_ms": round(1e3 * self.simplify_seconds, 2),
                "raw_states": self.raw_states, "states": self.states,
                "raw_length_rad": round(self.raw_length, 4), "length_rad": round(self.length, 4),
                "validity_checks": self.checks}


@dataclass
class JointPath:
    """A collision-checked piecewise-linear path of the ``arms`` (7 joints each, in
    order), and how it was made."""

    arms: tuple
    waypoints: np.ndarray
    stats: PlanStats

    @property
    def length(self):
        return float(np.linalg.norm(np.diff(self.waypoints, axis=0), axis=1).sum())


def _limits(arms):
    v = np.tile(PANDA_VELOCITY * VELOCITY_SCALE, len(arms))
    a = np.tile(PANDA_ACCELERATION * ACCELERATION_SCALE, len(arms))
    return v, a


@dataclass
class Trajectory:
    """A path in time. The waypoints are cut into blocks; each block is run along its
    polyline with one trapezoidal speed profile on the joint-space arc length, starting
    and ending at rest. An OMPL path has one block per segment (it stops at each vertex,
    where it turns); a Cartesian leg is one block (its vertices lie on a smooth curve)."""

    arms: tuple
    waypoints: np.ndarray          # (n, 7k)
    blocks: list                   # [(first waypoint, last waypoint, t0, T, accel share)]

    @property
    def duration(self):
        return float(self.blocks[-1][2] + self.blocks[-1][3]) if self.blocks else 0.0

    def _block(self, t):
        for b in self.blocks:
            if t <= b[2] + b[3]:
                return b
        return self.blocks[-1]

    def at(self, t):
        """(q, qdot) at time ``t`` (clipped to the trajectory)."""
        t = float(np.clip(t, 0.0, self.duration))
        i0, i1, t0, T, f = self._block(t)
        w = self.waypoints[i0:i1 + 1]
        seg = np.linalg.norm(np.diff(w, axis=0), axis=1)
        L = float(seg.sum())
        if T <= 0 or L <= 0:
            return w[-1].copy(), np.zeros(w.shape[1])
        ta = f * T
        vpk = L / (T - ta)
        acc = vpk / ta
        u = t - t0
        if u < ta:
            s, sd = 0.5 * acc * u * u, acc * u
        elif u <= T - ta:
            s, sd = 0.5 * acc * ta * ta + vpk * (u - ta), vpk
        else:
            r = max(T - u, 0.0)
            s, sd = L - 0.5 * acc * r * r, acc * r
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        k = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1))
        while k < len(seg) - 1 and seg[k] <= 0:
            k += 1
        d = (w[k + 1] - w[k]) / seg[k] if seg[k] > 0 else np.zeros(w.shape[1])
        return w[k] + d * (s - cum[k]), d * sd

    def waypoint_times(self):
        """When the trajectory passes each waypoint."""
        out = np.zeros(len(self.waypoints))
        for i0, i1, t0, T, f in self.blocks:
            w = self.waypoints[i0:i1 + 1]
            cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(w, axis=0), axis=1))])
            L = cum[-1]
            for j, s in enumerate(cum):
                out[i0 + j] = t0 + (_time_at(s, L, T, f) if L > 0 else T)
        return out

    def to_dict(self):
        return {"arms": list(self.arms), "duration_s": round(self.duration, 4),
                "times_s": [round(float(t), 4) for t in self.waypoint_times()],
                "waypoints": [[round(float(v), 5) for v in w] for w in self.waypoints],
                "blocks": [{"from": int(i0), "to": int(i1), "start_s": round(t0, 4),
                            "duration_s": round(T, 4), "accel_share": round(f, 4)}
                           for i0, i1, t0, T, f in self.blocks]}


def _time_at(s, L, T, f):
    """Inverse of the trapezoid: when arc length ``s`` of ``L`` is reached."""
    ta = f * T
    vpk = L / (T - ta)
    acc = vpk / ta
    s_a = 0.5 * acc * ta * ta
    if s <= s_a:
        return float(np.sqrt(2.0 * s / acc))
    if s <= L - s_a:
        return float(ta + (s - s_a) / vpk)
    return float(T - np.sqrt(max(2.0 * (L - s) / acc, 0.0)))


def _trapezoid(w, vmax, amax):
    """(T, accel share) of the fastest rest-to-rest run along the polyline ``w`` within
    the joint limits (the tightest segment direction sets the path speed)."""
    d = np.diff(w, axis=0)
    seg = np.linalg.norm(d, axis=1)
    L = float(seg.sum())
    if L <= 1e-12:
        return 0.0, 0.5
    u = np.abs(d[seg > 1e-12] / seg[seg > 1e-12, None])
    with np.errstate(divide="ignore"):
        v = float(np.min(vmax[None, :] / u))
        a = float(np.min(amax[None, :] / u))
    if v * v / a >= L:             # never reaches full speed: a triangle
        return 2.0 * np.sqrt(L / a), 0.5
    T = L / v + v / a
    return T, (v / a) / T


def _corners(w, corner_deg):
    """Indices of the inner vertices of the polyline ``w`` where it turns by more than
    ``corner_deg`` degrees."""
    d = np.diff(w, axis=0)
    n = np.linalg.norm(d, axis=1)
    out = []
    for i in range(1, len(w) - 1):
        if n[i - 1] < 1e-12 or n[i] < 1e-12:
            continue
        c = float(d[i - 1] @ d[i] / (n[i - 1] * n[i]))
        if np.degrees(np.arccos(np.clip(c, -1.0, 1.0))) > corner_deg:
            out.append(i)
    return out


def time_parameterise(path: JointPath, corner_deg=0.0) -> Trajectory:
    """Rest-to-rest trapezoids within every joint's scaled velocity and acceleration
    limit, one per run of the polyline between corners that turn by more than
    ``corner_deg`` (0: stop at every vertex; 180: one run over the whole path)."""
    vmax, amax = _limits(path.arms)
    w = np.asarray(path.waypoints, float)
    stops = [0] + _corners(w, corner_deg) + [len(w) - 1]
    cuts = list(zip(stops[:-1], stops[1:]))
    blocks, t = [], 0.0
    for i0, i1 in cuts:
        T, f = _trapezoid(w[i0:i1 + 1], vmax, amax)
        blocks.append((i0, i1, t, T, f))
        t += T
    return Trajectory(tuple(path.arms), w, blocks)


def _bisection_order(n):
    """0..n, ends first, then midpoints of ever finer halves: a blocked segment is
    usually blocked in its middle, so checks in this order fail early."""
    order, seen = [0, n], {0, n}
    step = n
    while step > 1:
        half = step // 2 if step % 2 == 0 else (step + 1) // 2
        for k in range(half, n, step):
            if k not in seen:
                order.append(k)
                seen.add(k)
        step = half
    order += [k for k in range(n + 1) if k not in seen]
    return order


@dataclass
class MotionPlanner:
    """OMPL RRTConnect legs in the joint space of one or both arms of a ``RobotScene``.

    ``resolution_rad``: the largest joint-space step (L2, radians) between collision
    checks along a motion; ``timeout``: seconds per leg; ``seed``: OMPL's RNG seed.
    """

    scene: object
    timeout: float = 2.0
    resolution_rad: float = 0.03
    seed: int = 1
    simplify: bool = True
    range_rad: float = 0.0             # RRTConnect's step; 0: OMPL's default
    straight_first: bool = True        # try the straight segment before sampling
    checks: int = field(default=0, init=False)

    def _setter(self, arms):
        scene = self.scene

        def set_state(x):
            for i, arm in enumerate(arms):
                scene.set_joints(arm, x[7 * i:7 * i + 7])
        return set_state

    def valid(self, arms, x):
        self._setter(arms)(x)
        self.checks += 1
        return not self.scene.in_collision()

    def check_segment(self, arms, a, b):
        """True if the straight joint-space segment a -> b touches nothing."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / self.resolution_rad)))
        return all(self.valid(arms, a + (b - a) * k / n) for k in _bisection_order(n))

    def plan(self, arms, start, goal, seed=None) -> JointPath:
        """A collision-free path of ``arms`` (a tuple of arm names) from ``start`` to
        ``goal`` (concatenated 7-joint vectors). The other arm stays as the scene has it.
        Raises GroundingError ("no collision-free path" or "time-out")."""
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou

        arms = tuple(arms)
        dim = 7 * len(arms)
        start, goal = np.asarray(start, float), np.asarray(goal, float)
        t0 = time.perf_counter()
        checks0 = self.checks
        names = " and ".join(f"the {a} arm" for a in arms)
        for what, x in (("start", start), ("goal", goal)):
            if not self.valid(arms, x):
                hit = self.scene.collisions(arms)[0]
                raise GroundingError(
                    "no collision-free path",
                    f"{names}: the {what} configuration touches {hit[2]} "
                    f"(link {hit[1]}, {1e3 * hit[4]:.1f} mm)")
        # A straight line is the shortest path; try it before sampling.
        if self.straight_first and self.check_segment(arms, start, goal):
            stats = PlanStats("straight line", dim, "exact solution",
                              time.perf_counter() - t0, 0.0, 2, 2,
                              float(np.linalg.norm(goal - start)),
                              float(np.linalg.norm(goal - start)), self.checks - checks0)
            return JointPath(arms, np.stack([start, goal]), stats)

        ou.setLogLevel(ou.LOG_NONE)
        ou.RNG.setSeed(int(self.seed if seed is None else seed) or 1)
        kin_lo = self.scene.lower_limits
        kin_hi = self.scene.upper_limits
        space = ob.RealVectorStateSpace(dim)
        bounds = ob.RealVectorBounds(dim)
        for i in range(dim):
            bounds.setLow(i, float(kin_lo[i % 7]))
            bounds.setHigh(i, float(kin_hi[i % 7]))
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        set_state = self._setter(arms)

        def is_valid(s):
            set_state([s[i] for i in range(dim)])
            self.checks += 1
            return not self.scene.in_collision()

        si.setStateValidityChecker(is_valid)
        si.setStateValidityCheckingResolution(self.resolution_rad / space.getMaximumExtent())
        si.setup()
        a, b = si.allocState(), si.allocState()
        for i in range(dim):
            a[i], b[i] = float(start[i]), float(goal[i])
        pdef = ob.ProblemDefinition(si)
        pdef.setStartAndGoalStates(a, b)
        planner = og.RRTConnect(si)
        if self.range_rad > 0:
            planner.setRange(self.range_rad)
        planner.setProblemDefinition(pdef)
        planner.setup()
        status = planner.solve(float(self.timeout))
        t1 = time.perf_counter()
        text = str(status).lower()
        if status != ob.PlannerStatus.EXACT_SOLUTION:
            kind = "time-out" if status == ob.PlannerStatus.TIMEOUT \
                or "approximate" in text else "no collision-free path"
            raise GroundingError(kind, f"{names}: RRTConnect found no path in "
                                       f"{self.timeout:g} s ({text})")
        path = pdef.getSolutionPath()

        def states(pth):
            return np.array([[pth.getState(i)[j] for j in range(dim)]
                             for i in range(pth.getStateCount())])
        raw = states(path)
        if self.simplify:
            simplifier = og.PathSimplifier(si)
            simplifier.reduceVertices(path)
            simplifier.ropeShortcutPath(path, ROPE_DELTA)
        t2 = time.perf_counter()
        out = states(path)
        out[0], out[-1] = start, goal
        stats = PlanStats("RRTConnect", dim, text, t1 - t0, t2 - t1, len(raw), len(out),
                          float(np.linalg.norm(np.diff(raw, axis=0), axis=1).sum()),
                          float(np.linalg.norm(np.diff(out, axis=0), axis=1).sum()),
                          self.checks - checks0)
        return JointPath(arms, out, stats)
