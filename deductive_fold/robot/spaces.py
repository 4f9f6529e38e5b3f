"""The paper's actuator and union spaces of the two-arm robot.

* Actuator space (16 numbers): the 7 joint angles of each arm (left then right) and a
  grasp bit per hand (1 while the fingers are commanded closed).
* Union space (12 numbers), per hand (left then right): the distance from its fingertips
  to its cloth point (the point it is to pinch, holds or has let go; an idle hand's is
  the nearest point of the cloth), the gripper's orientation relative to the cloth (a
  unit quaternion x, y, z, w of the gripper frame in the garment's frame, w >= 0) and
  the grasp status (1 while it holds cloth).
"""

import numpy as np
import shapely

from .scene import ARMS, FINGERTIP_M

ACTUATOR_NAMES = tuple([f"{arm}_joint{j}" for arm in ARMS for j in range(1, 8)]
                       + [f"{arm}_grasp_bit" for arm in ARMS])
UNION_NAMES = tuple(n for arm in ARMS for n in (
    f"{arm}_distance", f"{arm}_qx", f"{arm}_qy", f"{arm}_qz", f"{arm}_qw", f"{arm}_grasped"))


def actuator_vector(joints, closed):
    """16 numbers from ``{arm: 7 joints}`` and ``{arm: fingers closed}``."""
    return np.concatenate([np.asarray(joints[a], float) for a in ARMS]
                          + [np.array([1.0 if closed.get(a) else 0.0 for a in ARMS])])


def _quaternion(rot):
    from scipy.spatial.transform import Rotation

    q = Rotation.from_matrix(rot).as_quat()       # x, y, z, w
    return -q if q[3] < 0 else q


def cloth_rotation(frame_angle):
    c, s = np.cos(frame_angle), np.sin(frame_angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def union_vector(frames, points, frame_angle, grasped):
    """12 numbers from the grasp frames ``{arm: (position, rotation)}``, the cloth points
    (``({arm: xyz}, outline)``: an arm without a point measures to the outline), the
    garment's angle on the table and ``{arm: holds cloth}``."""
    by_arm, outline = points
    rc = cloth_rotation(frame_angle)
    out = []
    for arm in ARMS:
        pos, rot = frames[arm]
        tip = np.asarray(pos, float) + FINGERTIP_M * np.asarray(rot)[:, 2]
        if arm in by_arm:
            d = float(np.linalg.norm(tip - by_arm[arm]))
        else:
            flat = float(outline.distance(shapely.Point(tip[0], tip[1])))
            d = float(np.hypot(flat, tip[2]))
        out += [d, *_quaternion(rc.T @ np.asarray(rot)), 1.0 if grasped.get(arm) else 0.0]
    return np.array(out)
