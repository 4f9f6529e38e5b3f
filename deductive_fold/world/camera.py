"""A virtual RGB-D camera over the table: pinhole intrinsics, a Kinect-like pose and a
seeded noise model. Frames are written in the recording format of ``recording.py``, so
``deductive-fold extract`` reads a simulated demonstration exactly like a real one.

Rendering is a vectorised numpy ray caster: each pixel's ray is intersected with the
table, the floor, and the cloth's height field (the stack of layers, rasterised with
OpenCV at millimetre resolution, plus a smooth random wrinkle field). Depth is the
camera-frame z in metres, as a Kinect reports it.
"""

import math
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..artifacts import atomic_directory, check_output_dir, read_json, write_json
from ..errors import DataError
from ..recording import MAX_RECORDING_FRAMES, Intrinsics, write_rgbd_frame
from .folding import stack_height

# The bundled real cloud (kinect_cloth.pcd) puts the cloth 1.04 m from the camera, the
# table normal 63 degrees off the optical axis: a Kinect on a stand, looking across.
KINECT_DISTANCE_M = 1.04
KINECT_TILT_DEG = 63.0
# Poses the Kinect-on-a-stand model is meant for: a Kinect v2 measures from about 0.5 m to
# 4.5 m (the cloth is nearer than the table's far edge), and beyond 75 degrees it would
# see the table at a grazing angle.
KINECT_DISTANCE_RANGE_M = (0.3, 4.0)
KINECT_TILT_RANGE_DEG = (0.0, 75.0)
SIMULATION_SCHEMA = "deductive-fold/simulated-recording"


@dataclass(frozen=True)
class CameraPose:
    """Camera-to-table transform: ``rotation`` columns are the camera's x (right), y (down)
    and z (forward) axes in the table frame; ``position`` is the optical centre."""

    rotation: tuple
    position: tuple

    @classmethod
    def looking_at(cls, eye, target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0)):
        eye, target, up = (np.asarray(v, float) for v in (eye, target, up))
        z = target - eye
        z /= np.linalg.norm(z)
        x = np.cross(z, up)
        if np.linalg.norm(x) < 1e-9:
            raise DataError("camera 'up' direction is parallel to its viewing direction")
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        r = np.column_stack([x, y, z])
        return cls(tuple(map(tuple, r)), tuple(eye))

    @classmethod
    def kinect_over_table(cls, distance=KINECT_DISTANCE_M, tilt_deg=KINECT_TILT_DEG,
                          target=(0.0, 0.0)):
        """On a stand at the near (bottom) edge of the table, ``distance`` metres from
        ``target`` and tilted ``tilt_deg`` from looking straight down; image up is away.
        Both must lie in ``KINECT_DISTANCE_RANGE_M`` and ``KINECT_TILT_RANGE_DEG``."""
        (dlo, dhi), (tlo, thi) = KINECT_DISTANCE_RANGE_M, KINECT_TILT_RANGE_DEG
        if not (dlo <= distance <= dhi and tlo <= tilt_deg <= thi):
            raise DataError(f"camera distance {distance} m / tilt {tilt_deg} deg out of range "
                            f"({dlo:g}-{dhi:g} m, {tlo:g}-{thi:g} deg)")
        t = math.radians(tilt_deg)
        eye = (target[0], target[1] - distance * math.sin(t), distance * math.cos(t))
        return cls.looking_at(eye, (target[0], target[1], 0.0), up=(0.0, 1.0, 0.0))

    @property
    def R(self):
        return np.asarray(self.rotation, float)

    @property
    def C(self):
        return np.asarray(self.position, float)

    def project(self, xyz, intrinsics):
        """Table-frame points -> pixel coordinates (u, v) and depth z."""
        p = (np.atleast_2d(np.asarray(xyz, float)) - self.C) @ self.R
        z = p[:, 2]
        return (p[:, 0] / z * intrinsics.fx + intrinsics.cx,
                p[:, 1] / z * intrinsics.fy + intrinsics.cy, z)

    def to_dict(self):
        return {"rotation": [list(r) for r in self.rotation], "position": list(self.position)}


@dataclass(frozen=True)
class NoiseModel:
    """What makes a frame look recorded rather than drawn. Every part can be switched off
    (set to 0) and all of it is drawn from the seed given to ``render``."""

    depth_sigma_m: float = 0.0015      # axial noise at 1 m (Kinect v2: about 1.5 mm) ...
    depth_sigma_power: float = 1.0     # ... growing as depth ** power
    dropout: float = 0.003             # share of pixels with no reading
    max_range_m: float = 4.5           # nothing is measured beyond
    wrinkle_amplitude_m: float = 0.004  # cloth loft: smooth bumps above the flat stack
    wrinkle_scale_m: float = 0.04      # their spatial size
    color_sigma: float = 3.0           # 8-bit colour noise
    light_gradient: float = 0.15       # brightness falls off across the table by this share

    @classmethod
    def none(cls):
        """A perfect sensor and perfectly flat cloth (for tests of geometry)."""
        return cls(depth_sigma_m=0.0, dropout=0.0, wrinkle_amplitude_m=0.0, color_sigma=0.0,
                   light_gradient=0.0)


@dataclass(frozen=True)
class TableScene:
    """The table top (z = 0) and the floor below it. The default table reaches under the
    camera stand at its near end, so the table fills the lower part of the view, as in a
    Kinect recording made from the end of a table."""

    size: tuple = (2.0, 1.8)               # metres, x by y
    centre: tuple = (0.0, -0.1)            # of the table top, metres
    table_height: float = 0.75             # table top above the floor
    table_color: tuple = (176, 146, 112)   # RGB: light wood
    floor_color: tuple = (90, 90, 96)


@dataclass(frozen=True)
class RGBDFrame:
    depth: np.ndarray      # (H, W) metres, 0 = no reading
    color: np.ndarray      # (H, W, 3) uint8 BGR (OpenCV order, as written to PNG); float
                           # RGB in an exact scene before ``sense``
    cloth_mask: np.ndarray  # (H, W) bool: pixels that see cloth (ground truth)


def _smooth_field(shape, cells, rng):
    """Unit-variance smooth random field with correlation length ``cells`` grid cells."""
    import cv2

    white = rng.standard_normal(shape).astype(np.float32)
    if cells >= 0.5:
        k = int(2 * round(3 * cells) + 1)
        white = cv2.GaussianBlur(white, (k, k), cells, borderType=cv2.BORDER_REFLECT)
    sd = float(white.std())
    return white / sd if sd > 0 else white


def _fold_to_angle(fold, angle_deg):
    """Affine map of the moving side seen from above while its flap is turned up by
    ``angle_deg`` about the fold line (0: flat, 180: folded over)."""
    c = math.cos(math.radians(angle_deg))
    n = np.asarray(fold.normal)
    m = np.eye(2) - (1.0 - c) * np.outer(n, n)
    t = (1.0 - c) * (np.asarray(fold.point) @ n) * n
    return [m[0, 0], m[0, 1], m[1, 0], m[1, 1], t[0], t[1]]


class _Grid:
    """A table-frame grid of cells ``resolution`` metres apart from ``origin`` (cell (0, 0)'s
    centre), ``ny`` by ``nx``; rasterises polygons with OpenCV at 1/16-cell precision."""

    SHIFT = 4      # fillPoly's fractional bits: vertices at 1/16 of a cell

    def __init__(self, bounds, resolution, margin):
        x0, y0, x1, y1 = bounds
        x0, y0, x1, y1 = x0 - margin, y0 - margin, x1 + margin, y1 + margin
        self.origin = (x0, y0)
        self.resolution = resolution
        self.nx = int(math.ceil((x1 - x0) / resolution)) + 1
        self.ny = int(math.ceil((y1 - y0) / resolution)) + 1

    def _ring(self, coords):
        c = np.asarray(coords)[:, :2]
        scale = (1 << self.SHIFT) / self.resolution
        return np.round(np.column_stack([(c[:, 0] - self.origin[0]) * scale,
                                         (c[:, 1] - self.origin[1]) * scale])).astype(np.int32)

    def raster(self, geom):
        """(ny, nx) bool: the cells inside the polygon(s) of ``geom``."""
        import cv2
        import shapely

        mask = np.zeros((self.ny, self.nx), np.uint8)
        for poly in shapely.get_parts(geom):
            if not isinstance(poly, shapely.Polygon):
                continue
            cv2.fillPoly(mask, [self._ring(poly.exterior.coords)], 1, cv2.LINE_8, self.SHIFT)
            holes = [self._ring(r.coords) for r in poly.interiors]
            if holes:
                cv2.fillPoly(mask, holes, 0, cv2.LINE_8, self.SHIFT)
        return mask.astype(bool)

    def centres(self):
        """(ny, nx, 2) table coordinates of the cell centres."""
        yy, xx = np.mgrid[0:self.ny, 0:self.nx]
        return np.stack([self.origin[0] + xx * self.resolution,
                         self.origin[1] + yy * self.resolution], -1)


def _split_at_fold(cloth, lift):
    """The layers' parts that lie still, as [(layer index, shape)], and the flap of a fold
    in motion, as [(layer index, its moving part turned up to the angle, seen from above)]."""
    from shapely import affinity

    layers = list(enumerate(cloth.layers))
    if lift is None:
        return [(i, layer.shape) for i, layer in layers], []
    fold, angle = lift
    stay_side, move_side = fold.half_plane(False), fold.half_plane(True)
    m = _fold_to_angle(fold, angle)
    still, flap = [], []
    for i, layer in layers:
        a = layer.shape.intersection(stay_side)
        b = layer.shape.intersection(move_side)
        if not a.is_empty:
            still.append((i, a))
        if not b.is_empty and b.area > 1e-8:
            flap.append((i, affinity.affine_transform(b, m)))
    return still, flap


def _stack(cloth, items, grid):
    """Height, top layer and its face over the grid of the layers ``items`` (bottom to top):
    the cloth's ``stack_height`` per cell, each layer pressed by the ones above it."""
    g = cloth.garment
    top = np.full((grid.ny, grid.nx), -1, np.int32)
    face = np.ones((grid.ny, grid.nx), bool)
    masks = [grid.raster(geom) for _, geom in items]
    for (i, _), msk in zip(items, masks):
        top[msk] = i
        face[msk] = cloth.layers[i].face_up
    thick = [np.float32(cloth.layers[i].thickness) * msk.astype(np.float32)
             for (i, _), msk in zip(items, masks)]
    height = stack_height(thick, g.compressed, g.compression_depth)
    return np.zeros((grid.ny, grid.nx), np.float32) + height, top, face


def _with_flap(cloth, grid, lift, flap, height, top, face):
    """The height field with the flap of a fold in motion on it: the flap's own stack on a
    plate rising from the fold line at the fold's angle, wherever that is above the cloth
    that lies still. Past upright one sees the flap's underside: its lowest layer, turned
    over."""
    fold, angle = lift
    fh, ftop, fface = _stack(cloth, flap, grid)
    s_dist = (grid.centres() - np.asarray(fold.point)) @ np.asarray(fold.normal)
    plate = np.clip(s_dist * math.tan(math.radians(angle)), 0.0, None)
    lifted = (plate + fh).astype(np.float32)
    show = (ftop >= 0) & (lifted >= height)
    if angle > 90:
        fface = np.ones((grid.ny, grid.nx), bool)
        for i, geom in reversed(flap):
            fface[grid.raster(geom)] = not cloth.layers[i].face_up
    return (np.where(show, lifted, height), np.where(show, ftop, top),
            np.where(show, fface, face))


@dataclass
class HeightField:
    """The cloth rasterised on a table grid: height of its top, and which face shows."""

    origin: tuple          # (x, y) of cell (0, 0)'s centre
    resolution: float      # metres per cell
    height: np.ndarray     # (ny, nx) metres above the table
    top: np.ndarray        # (ny, nx) index of the top layer, -1 where there is no cloth
    face_up: np.ndarray = None   # (ny, nx) bool: the garment's outer face is what one sees

    @classmethod
    def of(cls, cloth, resolution=0.0015, margin=0.02, lift=None):
        """``lift=(fold, angle_deg)``: the cloth in the middle of ``fold``, its flap turned
        up by the angle about the line (a frame of the fold in motion)."""
        import shapely

        still, flap = _split_at_fold(cloth, lift)
        bounds = shapely.unary_union([g for _, g in still + flap]).bounds
        grid = _Grid(bounds, resolution, margin)
        height, top, face = _stack(cloth, still, grid)
        if flap:
            height, top, face = _with_flap(cloth, grid, lift, flap, height, top, face)
        return cls(grid.origin, resolution, height, top, face)

    def lookup(self, x, y):
        """Nearest-cell (height, top) at table points; (0, -1) off the grid."""
        i = np.round((y - self.origin[1]) / self.resolution).astype(np.int64)
        j = np.round((x - self.origin[0]) / self.resolution).astype(np.int64)
        ny, nx = self.height.shape
        ok = (i >= 0) & (i < ny) & (j >= 0) & (j < nx)
        h = np.zeros(np.shape(x), np.float32)
        t = np.full(np.shape(x), -1, np.int32)
        h[ok] = self.height[i[ok], j[ok]]
        t[ok] = self.top[i[ok], j[ok]]
        return h, t

    @property
    def bounds(self):
        ny, nx = self.height.shape
        return (self.origin[0], self.origin[1], self.origin[0] + (nx - 1) * self.resolution,
                self.origin[1] + (ny - 1) * self.resolution)


@lru_cache(maxsize=4)
def _background(camera):
    """What the camera sees without cloth (rays, table, floor, light): it never changes
    between frames of a recording, so it is computed once per camera. The wood grain is
    part of the table, seeded by nothing but the camera."""
    nm, sc = camera.noise, camera.scene
    d = camera.rays()
    C = camera.pose.C
    dz = d[..., 2]
    depth = np.zeros(dz.shape)
    color = np.zeros(dz.shape + (3,))
    down = dz < -1e-9
    safe_dz = np.where(down, dz, -1.0)
    t_table = np.where(down, -C[2] / safe_dz, 0.0)
    hit = C[None, None, :2] + t_table[..., None] * d[..., :2]
    on_table = down & (np.abs(hit[..., 0] - sc.centre[0]) <= sc.size[0] / 2) \
        & (np.abs(hit[..., 1] - sc.centre[1]) <= sc.size[1] / 2)
    t_floor = np.where(down, (-sc.table_height - C[2]) / safe_dz, 0.0)
    on_floor = down & ~on_table
    depth[on_table] = t_table[on_table]
    depth[on_floor] = t_floor[on_floor]
    light = 1.0 - nm.light_gradient * np.clip(
        (hit[..., 1] - sc.centre[1] + sc.size[1] / 2) / sc.size[1], 0, 1)
    color[on_table] = np.asarray(sc.table_color, float)
    color[on_floor] = np.asarray(sc.floor_color, float)
    if nm.color_sigma > 0:      # wood grain: a smooth texture on the table
        grain = _smooth_field(dz.shape, 2.0, np.random.default_rng(0))
        color[on_table] *= (1.0 + 0.04 * grain[on_table])[:, None]
    out = {"rays": d, "down": down, "safe_dz": safe_dz, "hit": hit, "depth": depth,
           "color": color, "light": light}
    for v in out.values():
        v.setflags(write=False)
    return out


# Ray-marching the cloth's height field: steps of at most 1 mm, at least 4 and at most 60
# steps over the cloth's height (a tall lifted flap is marched coarser), then bisection
# between the last sample above the cloth and the first below it.
MARCH_STEP_M = 0.001
MARCH_STEPS = (4, 60)
BISECTIONS = 6

# Shading of the cloth: Lambert with an ambient floor, lit from above (60 degrees up) and a
# little from +x and the near edge; a flat, face-up ply comes out at exactly its colour.
LIGHT = np.array([0.3, -0.4, 0.866])     # unit vector toward the light
AMBIENT, DIFFUSE = 0.35, 0.65            # shade = AMBIENT + DIFFUSE * cos / cos(flat)
SHADE_RANGE = (0.2, 1.1)                 # slopes away from the light never go black
INSIDE_SHADE = 0.82                      # the garment's inside face is a little darker


def _cast_on_cloth(hf, C, bg):
    """Where the camera's rays hit the cloth: (flat pixel indices, ray parameter t of each
    hit, their ray directions). Only rays passing over the cloth's box below its highest
    point are marched down its height field."""
    d, down, safe_dz, hit = bg["rays"], bg["down"], bg["safe_dz"], bg["hit"]
    hmax = float(hf.height.max())
    bx0, by0, bx1, by1 = hf.bounds
    t_top = np.where(down, (hmax - C[2]) / safe_dz, 0.0)
    p_top = C[None, None, :2] + t_top[..., None] * d[..., :2]
    lo, hi = np.minimum(p_top, hit), np.maximum(p_top, hit)
    cand = down & (hi[..., 0] >= bx0) & (lo[..., 0] <= bx1) & (hi[..., 1] >= by0) \
        & (lo[..., 1] <= by1)
    idx = np.flatnonzero(cand)
    dc = d.reshape(-1, 3)[idx]
    step = max(min(MARCH_STEP_M, hmax / MARCH_STEPS[0]), hmax / MARCH_STEPS[1])
    found = np.zeros(len(idx), bool)
    t_above = np.zeros(len(idx))
    t_below = np.zeros(len(idx))
    prev_t = np.zeros(len(idx))
    for z in np.arange(hmax + step, 0.0, -step):
        li = np.flatnonzero(~found)
        if not len(li):
            break
        t = (z - C[2]) / dc[li, 2]
        h, _ = hf.lookup(C[0] + t * dc[li, 0], C[1] + t * dc[li, 1])
        now = z <= h                      # the ray is inside the cloth
        j = li[now]
        t_above[j] = prev_t[j]
        t_below[j] = t[now]
        found[j] = True
        prev_t[li] = t
    hits = np.flatnonzero(found)
    for _ in range(BISECTIONS):
        tm = 0.5 * (t_above[hits] + t_below[hits])
        zm = C[2] + tm * dc[hits, 2]
        h, _ = hf.lookup(C[0] + tm * dc[hits, 0], C[1] + tm * dc[hits, 1])
        inside = zm <= h
        t_below[hits[inside]] = tm[inside]
        t_above[hits[~inside]] = tm[~inside]
    return idx[found], t_below[found], dc[found]


def _cloth_colour(cloth, hf, C, dc, t_hit):
    """RGB of each cloth hit: the garment's colour, darker on its inside face, shaded by
    the height field's slope there (fold edges and wrinkles show)."""
    base = np.asarray(cloth.garment.color, float)
    px = C[0] + t_hit * dc[:, 0]
    py = C[1] + t_hit * dc[:, 1]
    ii = np.clip(np.round((py - hf.origin[1]) / hf.resolution).astype(int), 0,
                 hf.height.shape[0] - 1)
    jj = np.clip(np.round((px - hf.origin[0]) / hf.resolution).astype(int), 0,
                 hf.height.shape[1] - 1)
    face = np.where(hf.face_up[ii, jj], 1.0, INSIDE_SHADE)
    gy, gx = np.gradient(hf.height.astype(float), hf.resolution)
    nrm = np.stack([-gx[ii, jj], -gy[ii, jj], np.ones(len(ii))], -1)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    lamb = nrm @ LIGHT
    shade = np.clip(AMBIENT + DIFFUSE * lamb / LIGHT[2], *SHADE_RANGE)
    return base[None, :] * (face * shade)[:, None]


@dataclass(frozen=True)
class VirtualCamera:
    """Pinhole RGB-D camera at ``pose`` over a ``scene``, with a ``noise`` model."""

    intrinsics: Intrinsics = field(default_factory=Intrinsics.kinect_v2_depth)
    pose: CameraPose = field(default_factory=CameraPose.kinect_over_table)
    noise: NoiseModel = field(default_factory=NoiseModel)
    scene: TableScene = field(default_factory=TableScene)
    resolution: float = 0.0015     # metres per cell of the cloth height field

    def rays(self):
        """Table-frame ray directions scaled so that their camera z component is 1."""
        k = self.intrinsics
        u = (np.arange(k.width) - k.cx) / k.fx
        v = (np.arange(k.height) - k.cy) / k.fy
        d_cam = np.stack(np.broadcast_arrays(u[None, :], v[:, None], np.ones((1, 1))), -1)
        return d_cam @ self.pose.R.T

    def render(self, cloth, seed=0) -> RGBDFrame:
        """Depth and colour of the table with ``cloth`` on it; wrinkles and sensor noise
        drawn from ``seed``."""
        rng = np.random.default_rng(seed)
        return self.sense(self.render_scene(cloth, rng), rng)

    def render_scene(self, cloth, seed=0, lift=None) -> RGBDFrame:
        """The exact depth and colour of the scene (wrinkles drawn from ``seed``, no sensor
        noise yet). Frames of a cloth at rest share it; ``sense`` adds each frame's noise.
        ``lift=(fold, angle_deg)`` shows the cloth in the middle of that fold."""
        rng = np.random.default_rng(seed)
        nm = self.noise
        bg = _background(self)
        depth = bg["depth"].copy()
        color = bg["color"].copy()
        hf = HeightField.of(cloth, self.resolution, lift=lift)
        if nm.wrinkle_amplitude_m > 0:
            wr = _smooth_field(hf.height.shape, nm.wrinkle_scale_m / hf.resolution, rng)
            hf.height = np.where(hf.top >= 0, hf.height + nm.wrinkle_amplitude_m
                                 * np.abs(wr).astype(np.float32), 0.0).astype(np.float32)
        cloth_mask = np.zeros(depth.shape, bool)
        if float(hf.height.max()) > 0:
            flat, t_hit, dc = _cast_on_cloth(hf, self.pose.C, bg)
            depth.reshape(-1)[flat] = t_hit
            cloth_mask.reshape(-1)[flat] = True
            color.reshape(-1, 3)[flat] = _cloth_colour(cloth, hf, self.pose.C, dc, t_hit)
        color *= bg["light"][..., None]
        return RGBDFrame(depth, color, cloth_mask)

    def sense(self, scene: RGBDFrame, seed=0) -> RGBDFrame:
        """What the sensor reports of an exact ``scene``: depth noise, lost pixels, range
        limit, colour noise, 8-bit colour (BGR)."""
        rng = np.random.default_rng(seed)
        nm = self.noise
        depth = np.array(scene.depth, dtype=float)
        color = np.array(scene.color, dtype=float)
        if nm.depth_sigma_m > 0:
            valid = depth > 0
            z = depth[valid]
            depth[valid] = z + rng.standard_normal(len(z)) * nm.depth_sigma_m \
                * z ** nm.depth_sigma_power
        depth[(depth > nm.max_range_m) | (depth < 0)] = 0.0
        if nm.dropout > 0:
            depth[rng.random(depth.shape) < nm.dropout] = 0.0
        if nm.color_sigma > 0:
            color += rng.normal(0.0, nm.color_sigma, color.shape)
        rgb = np.clip(np.round(color), 0, 255).astype(np.uint8)
        return RGBDFrame(depth.astype(np.float32), np.ascontiguousarray(rgb[..., ::-1]),
                         scene.cloth_mask)

    def to_dict(self):
        return {"intrinsics": asdict(self.intrinsics), "pose": self.pose.to_dict(),
                "noise": asdict(self.noise), "scene": asdict(self.scene),
                "resolution": self.resolution}


@dataclass(frozen=True)
class FrameSpec:
    """One frame to render: a resting state (``state`` = its index) or the cloth in the
    middle of a fold (``lift`` = (fold, angle_deg), ``state`` None)."""

    cloth: object
    state: int = None
    lift: tuple = None


# A recording holds each state at rest for this many frames (enough for extract's key-frame
# detector, which wants 5 still frames) and shows each fold in motion this many times.
RECORDING_STILL_FRAMES = 8
RECORDING_MOTION_FRAMES = 2


def state_frames(cloths, still_frames=1, folds=None, motion_frames=0):
    """Frame specs of a sequence of states: each state held for ``still_frames`` frames,
    and between states ``motion_frames`` frames of each fold in ``folds[i]`` (the folds
    that turn state i into state i + 1) with its flap turned up part way."""
    if int(still_frames) < 1 or int(motion_frames) < 0:
        raise DataError(f"need at least 1 still frame per state and no negative number of "
                        f"motion frames (got {still_frames}, {motion_frames})")
    n_folds = sum(len(f) for f in folds[:len(cloths) - 1]) if folds is not None else 0
    _check_frame_count(len(cloths) * int(still_frames) + n_folds * int(motion_frames))
    angles = np.linspace(0.0, 180.0, int(motion_frames) + 2)[1:-1]
    angles = np.where(np.abs(angles - 90.0) < 5.0, angles + 10.0, angles)   # never upright
    specs = []
    for i, cloth in enumerate(cloths):
        if i and motion_frames and folds is not None:
            c = cloths[i - 1]
            for f in folds[i - 1]:
                specs += [FrameSpec(c, None, (f, float(a))) for a in angles]
                c = c.fold(f)
        specs += [FrameSpec(cloth, i)] * int(still_frames)
    return specs


def write_recording(directory, frames, camera=None, seed=0, metadata=None, overwrite=False,
                    progress=None):
    """Render ``frames`` (FrameSpecs, or plain cloth states: one frame each) and write a
    recording directory: ``frame_NNNNNN_{depth,color}.png``, ``intrinsics.json`` and
    ``simulation.json`` (the camera, ``metadata``, and which frames show which state).

    Consecutive frames of one state share the scene (the cloth at rest, same wrinkles)
    and differ in sensor noise. With several still frames per state and motion frames in
    between, the key-frame detector of ``deductive-fold extract`` finds the states; with
    one frame per state, frame i is state i (extract with ``--keyframes all``).

    Everything is written into a temporary directory beside ``directory`` and renamed into
    place at the end, so an interrupted run leaves no half recording. An existing non-empty
    ``directory`` is replaced only with ``overwrite``.
    """
    camera = camera or VirtualCamera()
    frames = [f if isinstance(f, FrameSpec) else FrameSpec(f, i) for i, f in enumerate(frames)]
    if not frames:
        raise DataError("a recording needs at least one frame")
    _check_frame_count(len(frames))
    directory = check_output_dir(directory, replace=True)
    if directory.is_dir() and any(directory.iterdir()) and not overwrite:
        raise DataError("output directory exists and is not empty (choose another, or "
                        "overwrite it: --overwrite)", directory)
    with atomic_directory(directory) as tmp:
        camera.intrinsics.save(tmp / "intrinsics.json")
        seeds = np.random.SeedSequence(seed).spawn(2 * len(frames))
        states, motion, scene, last = {}, [], None, None
        for index, spec in enumerate(frames):
            key = ("state", spec.state) if spec.state is not None else ("motion", index)
            if key != last:      # a new scene: the cloth moved (or a new fold angle)
                scene = camera.render_scene(spec.cloth, np.random.default_rng(seeds[2 * index]),
                                            spec.lift)
                last = key
            frame = camera.sense(scene, np.random.default_rng(seeds[2 * index + 1]))
            write_rgbd_frame(tmp, index, frame.depth, frame.color,
                             camera.intrinsics.depth_scale)
            if spec.state is None:
                motion.append(index)
            elif spec.state in states:
                states[spec.state]["frames"][1] = index
            else:
                states[spec.state] = {"state": spec.state, "frames": [index, index],
                                      "cloth_pixels": int(scene.cloth_mask.sum()),
                                      **spec.cloth.summary()}
            if progress is not None:
                progress(index)
        for st in states.values():
            a, b = st["frames"]
            st["keyframe"] = (a + b) // 2
        write_json(tmp / "simulation.json", {"camera": camera.to_dict(), "seed": seed,
                                             "n_frames": len(frames),
                                             "states": list(states.values()),
                                             "motion_frames": motion, **(metadata or {})},
                   SIMULATION_SCHEMA, 1)
    return directory


def _check_frame_count(n):
    if n > MAX_RECORDING_FRAMES:
        raise DataError(f"{n} frames exceed the limit of {MAX_RECORDING_FRAMES} frames a "
                        "recording may have (fewer still or motion frames per state)")


def read_simulation(directory):
    """The ``simulation.json`` of a recording ``write_recording`` made, schema-checked: the
    camera, the seed, per state its first and last frame and its key frame (the middle
    one), and the motion frames."""
    return read_json(Path(directory) / "simulation.json", SIMULATION_SCHEMA)
