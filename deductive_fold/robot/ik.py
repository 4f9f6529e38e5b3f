"""Kinematics of one Panda arm with pinocchio, and inverse kinematics by damped least squares.

The model is pybullet_data's ``franka_panda/panda.urdf`` reduced to its 7 arm joints (the
fingers locked), with the grasp frame ``panda_grasptarget``. Targets are positions with
the gripper pointing straight down; the yaw about the vertical is left free (a pinch of
flat cloth works at any yaw), so the task has 5 dimensions and the arm two redundant
ones. The first start is a nominal posture turned about joint 1 to face the target (the
elbow then points the way the posture's does); restarts alternate between that posture
with noise and uniform draws within the limits.

CLIK: ``dq = J^T (J J^T + lambda I)^-1 e`` with the damping ``lambda = lambda_0 + k |e|^2``
(large steps far from the target, Gauss-Newton near it), each step scaled so that no joint
moves more than ``step_cap`` rad, and the joints clipped to their limits; a start that
stops making progress is given up early. Restarts come from a seeded generator; a
solution is accepted only when a validity callback (collision check) accepts it.
"""

import time
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

PANDA_URDF = "franka_panda/panda.urdf"
GRASP_FRAME = "panda_grasptarget"
FINGER_JOINTS = ("panda_finger_joint1", "panda_finger_joint2")
N_JOINTS = 7
DOWN = np.array([0.0, 0.0, -1.0])


def panda_urdf_path():
    """The Panda URDF shipped with pybullet_data."""
    import pybullet_data

    return str(Path(pybullet_data.getDataPath()) / PANDA_URDF)


@lru_cache(maxsize=1)
def _reduced_model():
    import pinocchio as pin

    full = pin.buildModelFromUrdf(panda_urdf_path())
    lock = [full.getJointId(n) for n in FINGER_JOINTS]
    q_ref = pin.neutral(full)
    return pin.buildReducedModel(full, lock, q_ref)


class PandaKinematics:
    """Forward kinematics and Jacobian of the grasp frame, in the arm's base frame."""

    def __init__(self):
        import pinocchio as pin

        self._pin = pin
        self.model = _reduced_model()
        self.data = self.model.createData()
        self.frame = self.model.getFrameId(GRASP_FRAME)
        self.lower = np.array(self.model.lowerPositionLimit, float)
        self.upper = np.array(self.model.upperPositionLimit, float)
        self.velocity_limit = np.array(self.model.velocityLimit, float)
        self.joint_names = [self.model.names[i] for i in range(1, self.model.njoints)]

    def fk(self, q):
        """(position (3,), rotation (3, 3)) of the grasp frame in the base frame."""
        self._pin.framesForwardKinematics(self.model, self.data, np.asarray(q, float))
        m = self.data.oMf[self.frame]
        return np.array(m.translation), np.array(m.rotation)

    def jacobian(self, q):
        """6 x 7 Jacobian of the grasp frame (linear rows first), axes of the base frame;
        call after ``fk`` at the same ``q``."""
        return self._pin.computeFrameJacobian(self.model, self.data, np.asarray(q, float),
                                              self.frame, self._pin.LOCAL_WORLD_ALIGNED)

    def within_limits(self, q, tol=1e-9):
        q = np.asarray(q, float)
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))


@dataclass
class IKResult:
    """One solve: the joints (None if it failed) and what it took."""

    q: np.ndarray
    success: bool
    position_error_m: float
    angle_error_rad: float
    iterations: int          # over all starts
    restarts: int            # starts after the first
    seconds: float
    rejected: int = 0        # converged but refused by the validity check (collision)

    def to_dict(self):
        return {"q": None if self.q is None else [round(float(v), 6) for v in self.q],
                "success": self.success,
                "position_error_m": float(f"{self.position_error_m:.3g}"),
                "angle_error_rad": float(f"{self.angle_error_rad:.3g}"),
                "iterations": self.iterations, "restarts": self.restarts,
                "rejected": self.rejected, "ms": round(1e3 * self.seconds, 3)}


@dataclass
class IKSolver:
    """Damped least-squares CLIK on the reduced 7-DoF Panda (see the module docstring).

    ``posture`` is the nominal posture the null-space term pulls toward (and the first
    start when no seed is given); ``seed`` seeds the random restarts.
    """

    max_iter: int = 100
    restarts: int = 16
    tol_m: float = 1e-4
    tol_rad: float = 1e-3
    damping: float = 1e-5          # lambda_0
    damping_gain: float = 0.1      # k in lambda = lambda_0 + k |e|^2
    step_cap: float = 0.3          # rad per joint and iteration
    # A null-space pull toward the posture costs convergence (first-start success 95% ->
    # 82% at 0.05 on table targets): starting from the posture turned toward the target
    # keeps the solutions in the posture's family without it.
    posture_gain: float = 0.0
    restart_spread: float = 0.5    # rad: random starts near the turned posture
    stall_iter: int = 12           # give a start up after this many steps without progress
    posture: tuple = None
    seed: int = 0
    kinematics: PandaKinematics = field(default=None, repr=False)

    def __post_init__(self):
        if self.kinematics is None:
            self.kinematics = PandaKinematics()
        if self.posture is None:
            self.posture = tuple(0.5 * (self.kinematics.lower + self.kinematics.upper))
        self._rng = np.random.default_rng(self.seed)

    def reseed(self, seed):
        self._rng = np.random.default_rng(seed)

    def _turned(self, posture, target):
        """The posture turned about the base's vertical axis (joint 1) to face the target:
        joint 1 turns the whole arm about it, so the posture's grasp point turns with it."""
        pos, _ = self.kinematics.fk(posture)
        turn = np.arctan2(target[1], target[0]) - np.arctan2(pos[1], pos[0])
        q = np.array(posture, float)
        lo, hi = self.kinematics.lower[0], self.kinematics.upper[0]
        j1 = (q[0] + turn + np.pi) % (2 * np.pi) - np.pi
        if j1 > hi:
            j1 -= 2 * np.pi
        if j1 < lo:      # the turn falls in joint 1's dead zone: the nearest limit
            j1 = hi if abs(j1 + 2 * np.pi - hi) < abs(j1 - lo) else lo
        q[0] = j1
        return q

    def _descend(self, p, z, q, posture, yaw=None):
        """Iterate from ``q``: (q, converged, iterations, position error, angle error).
        ``yaw``: a horizontal axis the grasp frame's x axis must lie along (either way)."""
        kin = self.kinematics
        lo, hi = kin.lower, kin.upper
        eye6, eye7 = np.eye(6), np.eye(N_JOINTS)
        ep_n = ang = np.inf
        best, since = np.inf, 0
        for it in range(1, self.max_iter + 1):
            pos, rot = kin.fk(q)
            ep = p - pos
            zc = rot[:, 2]
            c = np.cross(zc, z)
            s = float(np.linalg.norm(c))
            ang = float(np.arctan2(s, float(zc @ z)))
            if s > 1e-12:
                er = c * (ang / s)
            elif ang > 1.0:           # pointing exactly the wrong way: any horizontal axis
                er = np.cross(zc, [1.0, 0.0, 0.0])
                er *= ang / max(np.linalg.norm(er), 1e-12)
            else:
                er = np.zeros(3)
            if yaw is not None:      # turn about the gripper axis onto the nearer of +-yaw
                xc = rot[:, 0]
                target = yaw if float(xc @ yaw) >= 0 else -yaw
                turn = float(np.arctan2(np.cross(xc, target) @ zc, xc @ target))
                er = er + turn * zc
                ang = max(ang, abs(turn))
            ep_n = float(np.linalg.norm(ep))
            if ep_n < self.tol_m and ang < self.tol_rad:
                return q, True, it - 1, ep_n, ang
            score = ep_n + 0.1 * ang
            if score < 0.9 * best:
                best, since = score, 0
            else:
                since += 1
                if since >= self.stall_iter:      # stuck (a limit, a local minimum)
                    return q, False, it, ep_n, ang
            J = kin.jacobian(q)
            # A free yaw about the gripper axis: drop angular velocity about it.
            Jr = J[3:] if yaw is not None else J[3:] - np.outer(zc, zc @ J[3:])
            Jt = np.vstack([J[:3], Jr])
            e = np.concatenate([ep, er])
            A = Jt @ Jt.T + (self.damping + self.damping_gain * float(e @ e)) * eye6
            dq = Jt.T @ np.linalg.solve(A, e)
            if self.posture_gain:   # a pull toward the posture, in the task's null space
                null = eye7 - np.linalg.pinv(Jt, rcond=1e-4) @ Jt
                dq += null @ (self.posture_gain * (posture - q))
            biggest = float(np.abs(dq).max())
            if biggest > self.step_cap:
                dq *= self.step_cap / biggest
            q = np.clip(q + dq, lo, hi)
        return q, False, self.max_iter, ep_n, ang

    def solve(self, position, direction=DOWN, seed_q=None, valid=None, posture=None,
              yaw=None):
        """Joints putting the grasp frame at ``position`` with its z axis along ``direction``
        (both in the arm's base frame). ``seed_q`` is the first start (default: the
        posture); then up to ``restarts`` random starts. ``valid(q) -> bool`` rejects
        solutions (e.g. in collision). ``yaw`` (base frame, perpendicular to
        ``direction``) fixes the yaw too: the grasp frame's x axis along +-yaw."""
        t0 = time.perf_counter()
        p = np.asarray(position, float)
        z = np.asarray(direction, float)
        z = z / np.linalg.norm(z)
        if yaw is not None:
            yaw = np.asarray(yaw, float) - (np.asarray(yaw, float) @ z) * z
            yaw = yaw / np.linalg.norm(yaw)
        posture = np.asarray(self.posture if posture is None else posture, float)
        kin = self.kinematics
        turned = self._turned(posture, p)
        iterations, rejected = 0, 0
        best = (np.inf, np.inf)
        for attempt in range(self.restarts + 1):
            if attempt == 0:
                q0 = turned if seed_q is None else np.asarray(seed_q, float)
            elif attempt % 2:        # near the posture turned toward the target ...
                q0 = turned + self._rng.normal(0.0, self.restart_spread, N_JOINTS)
            else:                    # ... or anywhere
                q0 = self._rng.uniform(kin.lower, kin.upper)
            q0 = np.clip(q0, kin.lower, kin.upper)
            q, ok, it, ep, ang = self._descend(p, z, q0.copy(), posture, yaw)
            iterations += it
            if ok and (valid is None or valid(q)):
                return IKResult(q, True, ep, ang, iterations, attempt,
                                time.perf_counter() - t0, rejected)
            if ok:
                rejected += 1
            if ep + ang < sum(best):
                best = (ep, ang)
        return IKResult(None, False, best[0], best[1], iterations, self.restarts,
                        time.perf_counter() - t0, rejected)
