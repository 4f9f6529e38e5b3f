"""Synthetic scenes of known geometry: a table, a floor below it and a flat cloth shape
on the table, seen by a tilted pinhole depth camera. For tests and benchmarks: the true
width, height, thickness and symmetries are known, so the extractor can be checked.

The cloth is a slab whose top is at ``cloth_height`` above the table (``height_fn`` may
vary it over the cloth, e.g. a folded part with two layers). Each pixel's ray is cut
with the slab's top, then the table, then the floor (vectorised over the image); depth
noise is Gaussian along the optical axis.
"""

from dataclasses import dataclass

import numpy as np

from ..recording import Intrinsics


def rectangle(width, height):
    """Corners of a width x height rectangle centred at the origin (x along width)."""
    w, h = width / 2, height / 2
    return np.array([[-w, -h], [w, -h], [w, h], [-w, h]], float)


def t_shape(span=0.70, sleeve=0.16, body_width=0.36, length=0.60):
    """A t-shirt-like T: sleeves ``span`` wide and ``sleeve`` deep along the top of a body
    ``body_width`` wide; ``length`` from collar to hem. Symmetric about the y axis,
    centred on its bounding box."""
    s, b, top, bottom = span / 2, body_width / 2, length / 2, -length / 2
    return np.array([[-b, bottom], [b, bottom], [b, top - sleeve], [s, top - sleeve],
                     [s, top], [-s, top], [-s, top - sleeve], [-b, top - sleeve]], float)


def _inside(polygon, x, y):
    from matplotlib.path import Path

    pts = np.column_stack([np.ravel(x), np.ravel(y)])
    return Path(polygon).contains_points(pts).reshape(np.shape(x))


@dataclass
class SyntheticScene:
    shape: np.ndarray                  # (K, 2) cloth polygon in its own frame, metres
    cloth_height: float = 0.010        # top of the cloth above the table, metres
    rotation: float = 0.4              # cloth rotation on the table, radians
    offset: tuple = (0.03, -0.02)      # cloth centre on the table, metres
    table_size: tuple = (1.4, 1.0)
    floor_depth: float = 0.75          # floor below the table top, metres
    camera_height: float = 1.1         # camera above the table, metres
    tilt: float = 0.35                 # camera pitch from looking straight down, radians
    noise: float = 0.001               # depth noise (std), metres
    height_fn: object = None           # f(x, y) in the cloth frame -> height, or None
    seed: int = 0

    def cloth_polygon_on_table(self):
        c, s = np.cos(self.rotation), np.sin(self.rotation)
        return self.shape @ np.array([[c, s], [-s, c]]) + np.asarray(self.offset)

    def camera(self):
        """(centre, R) with p_world = centre + R @ p_camera (OpenCV camera axes)."""
        a = self.tilt
        target = np.array([0.0, 0.0, 0.0])
        centre = np.array([0.0, -np.tan(a) * self.camera_height, self.camera_height])
        f = target - centre
        f /= np.linalg.norm(f)
        right = np.cross(f, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        down = np.cross(f, right)
        return centre, np.column_stack([right, down, f])

    def table_plane_camera(self):
        """(normal, offset) of the table in the camera frame, normal towards the camera."""
        centre, R = self.camera()
        n_cam = R.T @ np.array([0.0, 0.0, 1.0])
        # world z = n_w . (C + R p) -> height = n_cam . p + C_z
        return n_cam, float(centre[2])

    def render(self, intrinsics=None):
        """(depth in metres with NaN for no reading, BGR colour, cloth pixel mask)."""
        intr = intrinsics or Intrinsics.kinect_v2_depth()
        centre, R = self.camera()
        u = (np.arange(intr.width) - intr.cx) / intr.fx
        v = (np.arange(intr.height) - intr.cy) / intr.fy
        du, dv = np.meshgrid(u, v)
        d = np.stack([du, dv, np.ones_like(du)], axis=-1) @ R.T      # world ray per pixel
        dz = d[..., 2]

        def hit(z):
            with np.errstate(divide="ignore", invalid="ignore"):
                s = (z - centre[2]) / dz
            return s, centre[0] + s * d[..., 0], centre[1] + s * d[..., 1]

        poly = self.cloth_polygon_on_table()
        # cloth top: with a varying height, cut with the highest top, then look it up
        s_top, xt, yt = hit(self.cloth_height)
        cloth = (s_top > 0) & _inside(poly, xt, yt)
        depth = np.full(dz.shape, np.nan)
        if self.height_fn is not None:
            c, s_ = np.cos(self.rotation), np.sin(self.rotation)
            lx = (xt - self.offset[0]) * c + (yt - self.offset[1]) * s_
            ly = -(xt - self.offset[0]) * s_ + (yt - self.offset[1]) * c
            top = np.asarray(self.height_fn(lx, ly), float)
            s_var, _, _ = hit(top)
            depth[cloth] = s_var[cloth]
        else:
            depth[cloth] = s_top[cloth]
        s_tab, xb, yb = hit(0.0)
        tw, th = self.table_size
        table = ~cloth & (s_tab > 0) & (np.abs(xb) <= tw / 2) & (np.abs(yb) <= th / 2)
        depth[table] = s_tab[table]
        s_fl, _, _ = hit(-self.floor_depth)
        floor = ~cloth & ~table & (s_fl > 0)
        depth[floor] = s_fl[floor]
        rng = np.random.default_rng(self.seed)
        depth = depth + rng.normal(0.0, self.noise, depth.shape)
        color = np.zeros(dz.shape + (3,), np.uint8)
        color[table] = (120, 120, 120)
        color[floor] = (40, 50, 60)
        color[cloth] = (170, 70, 30)
        noise = rng.integers(-6, 7, color.shape)
        color = np.clip(color.astype(int) + noise, 0, 255).astype(np.uint8)
        return depth, color, cloth

    def cloud(self, intrinsics=None, cloth_only=False):
        """The rendered frame as an unorganised cloud (camera frame), with RGB colours."""
        from .io import backproject

        intr = intrinsics or Intrinsics.kinect_v2_depth()
        depth, color, cloth = self.render(intr)
        keep = np.isfinite(depth) & (cloth if cloth_only else True)
        idx = np.flatnonzero(keep.reshape(-1))
        pts = backproject(depth.astype(np.float32), intr, idx)
        rgb = color.reshape(-1, 3)[idx][:, ::-1] / 255.0
        return pts, rgb
