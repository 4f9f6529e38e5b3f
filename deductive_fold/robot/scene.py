"""The robot scene: two 7-DoF Pandas hanging from an overhead gantry over the cloth world's table.

Frame: the cloth world's table frame, the one the virtual camera (``world/camera.py``)
renders in: metres, the table top at z = 0, y away from the camera stand at the bottom
edge. The table is the camera scene's table (``TableScene``).

Layout. Each arm hangs upside down from a carriage on its own linear rail; the rails run
along y at ``rail_x`` (left arm at negative x, right arm at positive x), ``mount_height``
above the table. The carriage position (``rail y``) is chosen per fold step and held
during it; the arm's 7 joints do the fold. Why this layout: a fold carries each hand up
to 1.15 m (a pair of pants folded in half), across or along the garment, often with both
grasps on one side of it. Arms standing at the table's edges reach 0.1-0.78 m gripper
down and cover 40-84% of the fold steps of the garment kinds, whatever the rail
positions; hanging over the cloth, each arm covers a disc of about 0.74 m radius around
its carriage and the pair covers the whole table (``benchmarks/grounding.py`` measures
this per garment kind with full IK and collision checks).

Everything runs headless (``p.DIRECT``), one physics client per scene, deterministic.
"""

import math
import os
import sys
from dataclasses import dataclass, field

import numpy as np

from ..world.camera import TableScene
from .ik import N_JOINTS, PANDA_URDF

ARMS = ("left", "right")
ARM_JOINTS = tuple(range(N_JOINTS))
FINGER_JOINTS = (9, 10)
GRASP_LINK = 11                  # panda_grasptarget
HAND_LINK = 8
FINGER_OPEN = 0.04               # metres per finger
FINGERTIP_M = 0.0082             # the fingertips reach this far below the grasp frame
FINGER_CLOSED = 0.0
# Link pairs of one arm that touch by construction (link7-hand, the two fingers): never a
# collision. pybullet already skips each parent-child pair.
SELF_EXEMPT = frozenset({(6, 8), (9, 10)})
TABLE_THICKNESS = 0.04
BEAM_HALF = (0.04, None, 0.03)   # half sizes of a gantry beam (x, length, z)


def _rot_x_pi():
    return np.diag([1.0, -1.0, -1.0])


MIRROR = np.array([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0])


def mirror_joints(q):
    """The joints that mirror a Panda configuration across its base's x-z plane (joints
    1, 3, 5, 7 turn about the base z axis at zero, 2, 4, 6 about y)."""
    return MIRROR * np.asarray(q, float)


@dataclass(frozen=True)
class Layout:
    """Where the arms hang and how far their carriages travel."""

    rail_x: tuple = (-0.25, 0.25)        # x of the left and the right arm's rail
    mount_height: float = 0.85           # base flange above the table top, metres
    rail_y: tuple = (-0.95, 0.75)        # carriage travel along y (both rails)
    table: TableScene = field(default_factory=TableScene)
    arm_clearance: float = 0.01          # the arms keep this far apart, metres
    # Posture the IK pulls toward, of the left arm in its own base frame (the gripper
    # points away from the mount, i.e. down): the best joint-limit margin of many
    # solutions for a point 0.4 m in front of the carriage and 0.15 m above the table;
    # its elbow points away from the other arm. The right arm's is its mirror image.
    posture: tuple = (-1.41, -1.28, 1.17, -2.51, -2.06, 1.56, -1.28)
    # Folded up beside the beam, out of the camera's view and of the other arm's way
    # (left arm; the right arm's is its mirror image).
    park: tuple = (-0.56, -1.68, 1.99, -1.75, -2.29, 1.63, -1.34)

    def posture_of(self, arm):
        q = np.asarray(self.posture, float)
        return q if arm == ARMS[0] else mirror_joints(q)

    def park_of(self, arm):
        q = np.asarray(self.park, float)
        return q if arm == ARMS[0] else mirror_joints(q)

    def base_rotation(self, arm):
        """World-from-base rotation: upside down, the arm's front (base +x) toward the
        middle of the table."""
        r = _rot_x_pi()
        if arm == "right":      # turned half round about the vertical
            r = np.diag([-1.0, -1.0, 1.0]) @ r
        return r

    def base_position(self, arm, y):
        return np.array([self.rail_x[ARMS.index(arm)], float(y), self.mount_height])

    def clip_rail(self, y):
        return float(np.clip(y, *self.rail_y))

    def to_dict(self):
        return {"rail_x": list(self.rail_x), "mount_height": self.mount_height,
                "rail_y": list(self.rail_y), "table_size": list(self.table.size),
                "table_centre": list(self.table.centre), "arm_clearance": self.arm_clearance,
                "posture": list(self.posture), "park": list(self.park),
                "mount": "inverted on overhead rails along y"}


def import_pybullet():
    """pybullet, imported without the build-time banner it writes on stderr."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    sys.stderr.flush()
    saved, devnull = os.dup(2), os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return pybullet


def _quat(rot):
    """pybullet quaternion (x, y, z, w) of a rotation matrix."""
    from scipy.spatial.transform import Rotation

    return tuple(float(v) for v in Rotation.from_matrix(rot).as_quat())


class RobotScene:
    """A pybullet world with the table, the gantry and the two arms (see the module doc).

    ``set_rail``, ``set_joints`` and ``set_fingers`` pose the arms kinematically;
    ``collisions`` lists what touches. Use as a context manager or call ``close``.
    """

    def __init__(self, layout=None):
        import pybullet_data

        p = import_pybullet()
        self.p = p
        self.layout = layout or Layout()
        self.client = p.connect(p.DIRECT)
        self._kw = {"physicsClientId": self.client}
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), **self._kw)
        p.setGravity(0.0, 0.0, -9.81, **self._kw)
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, **self._kw)
        self.table = self._make_table()
        self.beams = {arm: self._make_beam(arm) for arm in ARMS}
        self.arms = {}
        self._rail = {}
        for arm in ARMS:
            y0 = self.layout.clip_rail(0.0)
            self.arms[arm] = p.loadURDF(
                PANDA_URDF, self.layout.base_position(arm, y0).tolist(),
                _quat(self.layout.base_rotation(arm)), useFixedBase=True,
                flags=p.URDF_USE_SELF_COLLISION, **self._kw)
            self._rail[arm] = y0
            for a, b in SELF_EXEMPT:     # also out of the physics: they would jam the joints
                p.setCollisionFilterPair(self.arms[arm], self.arms[arm], a, b, 0, **self._kw)
        body = self.arms[ARMS[0]]
        info = p.getDynamicsInfo(body, -1, **self._kw)
        self._inertial = (np.array(info[3]), np.array(info[4]))   # base COM in link frame
        joints = [p.getJointInfo(body, j, **self._kw) for j in ARM_JOINTS]
        self.lower_limits = np.array([j[8] for j in joints])
        self.upper_limits = np.array([j[9] for j in joints])
        self._arm_joints = list(ARM_JOINTS)
        self.obstacles = []
        self._cloth_bodies = []
        self._markers = {}
        for arm in ARMS:
            self.set_joints(arm, self.layout.park_of(arm))
            self.set_fingers(arm, FINGER_OPEN)

    # -- building ------------------------------------------------------------------------
    def _box(self, centre, half, rgba, collide=True):
        p = self.p
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=list(half), **self._kw) \
            if collide else -1
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=list(half), rgbaColor=list(rgba),
                                  **self._kw)
        return p.createMultiBody(0.0, col, vis, list(centre), **self._kw)

    def _make_table(self):
        t = self.layout.table
        rgba = [c / 255 for c in t.table_color] + [1.0]
        return self._box((t.centre[0], t.centre[1], -TABLE_THICKNESS / 2),
                         (t.size[0] / 2, t.size[1] / 2, TABLE_THICKNESS / 2), rgba)

    def _make_beam(self, arm):
        lo, hi = self.layout.rail_y
        x = self.layout.rail_x[ARMS.index(arm)]
        half = (BEAM_HALF[0], (hi - lo) / 2 + 0.15, BEAM_HALF[2])
        z = self.layout.mount_height + BEAM_HALF[2]
        return self._box((x, (lo + hi) / 2, z), half, (0.55, 0.57, 0.6, 1.0))

    def add_obstacle(self, centre, half_extents, rgba=(0.85, 0.2, 0.15, 1.0)):
        """A fixed box the arms must not touch; returns its body id."""
        body = self._box(centre, half_extents, rgba)
        self.obstacles.append(body)
        return body

    def remove_obstacle(self, body):
        self.p.removeBody(body, **self._kw)
        self.obstacles.remove(body)

    # -- posing --------------------------------------------------------------------------
    def rail(self, arm):
        return self._rail[arm]

    def set_rail(self, arm, y):
        """Move ``arm``'s carriage to ``y`` (clipped to the rail)."""
        y = self.layout.clip_rail(y)
        pos = self.layout.base_position(arm, y)
        rot = self.layout.base_rotation(arm)
        com = pos + rot @ self._inertial[0]
        from scipy.spatial.transform import Rotation

        q = Rotation.from_matrix(rot) * Rotation.from_quat(self._inertial[1])
        self.p.resetBasePositionAndOrientation(self.arms[arm], com.tolist(),
                                               q.as_quat().tolist(), **self._kw)
        self._rail[arm] = y
        return y

    def base_frame(self, arm):
        """(rotation, position) of ``arm``'s base in the table frame."""
        return self.layout.base_rotation(arm), self.layout.base_position(arm, self._rail[arm])

    def to_base(self, arm, xyz):
        r, t = self.base_frame(arm)
        return r.T @ (np.asarray(xyz, float) - t)

    def to_world(self, arm, xyz):
        r, t = self.base_frame(arm)
        return r @ np.asarray(xyz, float) + t

    def set_joints(self, arm, q):
        self.p.resetJointStatesMultiDof(self.arms[arm], self._arm_joints,
                                        [[float(v)] for v in q], **self._kw)

    def joints(self, arm):
        body = self.arms[arm]
        return np.array([self.p.getJointState(body, j, **self._kw)[0] for j in ARM_JOINTS])

    def set_fingers(self, arm, opening):
        body = self.arms[arm]
        for j in FINGER_JOINTS:
            self.p.resetJointState(body, j, float(opening), **self._kw)

    def grasp_frame(self, arm):
        """(position, rotation matrix) of the grasp frame in the table frame, as pybullet
        has it (the URDF link frame)."""
        st = self.p.getLinkState(self.arms[arm], GRASP_LINK, computeForwardKinematics=True,
                                 **self._kw)
        rot = np.array(self.p.getMatrixFromQuaternion(st[5])).reshape(3, 3)
        return np.array(st[4]), rot

    # -- collisions ----------------------------------------------------------------------
    def collisions(self, arms=ARMS, first=False):
        """What the given arms touch, as (arm, link, other, other link, distance) rows:
        the table (any penetration), the other arm (closer than ``arm_clearance``), the
        gantry (except the arm's own mount), obstacles, and itself (pairs that do not
        touch by construction). ``first``: stop at the first one.

        The arms' clearance is measured with ``getClosestPoints``: the contact points of
        ``performCollisionDetection`` are only the touching ones (pybullet reports no
        contact 3 mm apart), so with them alone the clearance held nowhere and a planned
        path could pass the other arm by a hair, which the tracking error then closed."""
        p, kw = self.p, self._kw
        p.performCollisionDetection(**kw)
        found = []
        names = {self.table: "table", **{b: f"beam:{a}" for a, b in self.beams.items()},
                 **{b: "obstacle" for b in self.obstacles},
                 **{b: f"arm:{a}" for a, b in self.arms.items()}}
        for arm in arms:
            body = self.arms[arm]
            for c in p.getContactPoints(bodyA=body, **kw):
                other, la, lb, dist = c[2], c[3], c[4], c[8]
                what = names.get(other)
                if what is None or (what.startswith("arm:") and other != body):
                    continue          # the other arm: by its clearance, below
                if other == body:
                    if la > lb or (min(la, lb), max(la, lb)) in SELF_EXEMPT or dist >= 0:
                        continue
                elif what == f"beam:{arm}":
                    if la in (-1, 0) or dist >= 0:
                        continue
                elif dist >= 0:
                    continue
                found.append((arm, la, what, lb, float(dist)))
                if first:
                    return found
        arm = arms[0] if arms else None
        if arm is not None:                     # listed once, from the first arm
            other = ARMS[1 - ARMS.index(arm)]
            for c in p.getClosestPoints(self.arms[arm], self.arms[other],
                                        self.layout.arm_clearance, **kw):
                if c[8] < self.layout.arm_clearance:
                    found.append((arm, c[3], f"arm:{other}", c[4], float(c[8])))
                    if first:
                        return found
        return found

    def in_collision(self, arms=ARMS):
        return bool(self.collisions(arms, first=True))

    def config_valid(self, configs):
        """Pose the arms (``{arm: q}``) and check that they touch nothing."""
        for arm, q in configs.items():
            self.set_joints(arm, q)
        return not self.in_collision(ARMS)

    # -- the cloth, drawn ----------------------------------------------------------------
    def show_cloth(self, cloth):
        """Draw ``cloth`` on the table as flat sheets at the heights of its stack (visual
        only: the robot never collides with cloth), darker where more layers lie."""
        import shapely

        p, kw = self.p, self._kw
        self.clear_cloth()
        by_count = {}
        for poly, count, height in cloth.regions():
            by_count.setdefault(count, []).append((poly, height))
        base = np.asarray(cloth.garment.color, float) / 255.0
        for count, faces in sorted(by_count.items()):
            verts, idx = [], []
            for poly, height in faces:
                for tri in shapely.get_parts(shapely.constrained_delaunay_triangles(poly)):
                    xy = np.asarray(tri.exterior.coords)[:3]
                    if abs(shapely.area(tri)) < 1e-10:
                        continue
                    k = len(verts)
                    # counter-clockwise seen from above: the face looks up
                    if shapely.is_ccw(tri.exterior):
                        order = (0, 1, 2)
                    else:
                        order = (0, 2, 1)
                    verts += [[float(x), float(y), float(height) + 1e-4] for x, y in xy]
                    idx += [k + o for o in order]
            if not idx:
                continue
            shade = float(np.clip(1.0 - 0.07 * (count - 1), 0.45, 1.0))
            vis = p.createVisualShape(p.GEOM_MESH, vertices=verts, indices=idx,
                                      rgbaColor=[*(base * shade), 1.0], **kw)
            self._cloth_bodies.append(p.createMultiBody(0.0, -1, vis, [0, 0, 0], **kw))

    def clear_cloth(self):
        for b in self._cloth_bodies:
            self.p.removeBody(b, **self._kw)
        self._cloth_bodies = []

    def set_marker(self, name, xyz, rgba=(0.9, 0.1, 0.1, 1.0), radius=0.012):
        """A small visual sphere (a held cloth point, a target), created on first use."""
        p, kw = self.p, self._kw
        if name not in self._markers:
            vis = p.createVisualShape(p.GEOM_SPHERE, radius=radius, rgbaColor=list(rgba), **kw)
            self._markers[name] = p.createMultiBody(0.0, -1, vis, list(map(float, xyz)), **kw)
        else:
            p.resetBasePositionAndOrientation(self._markers[name], list(map(float, xyz)),
                                              [0, 0, 0, 1], **kw)

    # -- lifetime ------------------------------------------------------------------------
    def close(self):
        if self.client is not None:
            self.p.disconnect(**self._kw)
            self.client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass


def overview_eye(layout, azimuth_deg=-28.0, elevation_deg=38.0, distance=2.5):
    """A camera position looking at the table from the front-left, above the gantry."""
    a, e = math.radians(azimuth_deg), math.radians(elevation_deg)
    t = layout.table.centre
    return (t[0] + distance * math.cos(e) * math.sin(a),
            t[1] - distance * math.cos(e) * math.cos(a), 0.3 + distance * math.sin(e))
