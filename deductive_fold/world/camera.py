"""A virtual RGB-D camera over the table: pinhole intrinsics, a Kinect-like pose and a
seeded noise model. Frames are written in the recording format of ``recording.py``, so
``deductive-fold extract`` reads a simulated demonstration exactly like a real one.

Rendering is a vectorised numpy ray caster: each pixel's ray is intersected with the
table, the floor, and the cloth's height field (the stack of layers, rasterised with
OpenCV at millimetre resolution, plus a smooth random wrinkle field). Depth is the
camera-frame z in metres, as a Kinect reports it.
"""

import math
import os
import shutil
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..artifacts import write_json
from ..errors import DataError
from ..recording import Intrinsics, write_rgbd_frame

# The bundled real cloud (kinect_cloth.pcd) puts the cloth 1.04 m from the camera, the
# table normal 63 degrees off the optical axis: a Kinect on a stand, looking across.
KINECT_DISTANCE_M = 1.04
KINECT_TILT_DEG = 63.0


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
        ``target`` and tilted ``tilt_deg`` from looking straight down; image up is away."""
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


@dataclass
class HeightField:
    """The cloth rasterised on a table grid: stack height, top layer and its face."""

    origin: tuple          # (x, y) of cell (0, 0)'s centre
    resolution: float      # metres per cell
    height: np.ndarray     # (ny, nx) metres above the table
    top: np.ndarray        # (ny, nx) index of the top layer, -1 where there is no cloth

    @classmethod
    def of(cls, cloth, resolution=0.0015, margin=0.02):
        import cv2

        x0, y0, x1, y1 = cloth.outline.bounds
        x0, y0, x1, y1 = x0 - margin, y0 - margin, x1 + margin, y1 + margin
        nx = int(math.ceil((x1 - x0) / resolution)) + 1
        ny = int(math.ceil((y1 - y0) / resolution)) + 1
        height = np.zeros((ny, nx), np.float32)
        top = np.full((ny, nx), -1, np.int32)
        shift = 4
        scale = (1 << shift) / resolution

        def ring(coords):
            c = np.asarray(coords)[:, :2]
            return np.round(np.column_stack([(c[:, 0] - x0) * scale,
                                             (c[:, 1] - y0) * scale])).astype(np.int32)

        import shapely

        masks = []
        for i, layer in enumerate(cloth.layers):
            mask = np.zeros((ny, nx), np.uint8)
            for poly in shapely.get_parts(layer.shape):
                cv2.fillPoly(mask, [ring(poly.exterior.coords)], 1, cv2.LINE_8, shift)
                holes = [ring(r.coords) for r in poly.interiors]
                if holes:
                    cv2.fillPoly(mask, holes, 0, cv2.LINE_8, shift)
            m = mask.astype(bool)
            top[m] = i
            masks.append(m)
        # Top down: each layer is pressed by the loose cloth above it (folding.stack_height).
        g = cloth.garment
        load = np.zeros((ny, nx), np.float32)
        for layer, m in zip(reversed(cloth.layers), reversed(masks)):
            keep = g.compressed + (1.0 - g.compressed) * np.exp(-load[m] / g.compression_depth)
            height[m] += (layer.thickness * keep).astype(np.float32)
            load[m] += layer.thickness
        return cls((x0, y0), resolution, height, top)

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

    def render_scene(self, cloth, seed=0) -> RGBDFrame:
        """The exact depth and colour of the scene (wrinkles drawn from ``seed``, no sensor
        noise yet). Frames of a cloth at rest share it; ``sense`` adds each frame's noise."""
        rng = np.random.default_rng(seed)
        nm, sc = self.noise, self.scene
        d = self.rays()
        C = self.pose.C
        dz = d[..., 2]
        depth = np.zeros(dz.shape)
        color = np.zeros(dz.shape + (3,))
        down = dz < -1e-9
        # Table top and floor.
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
            grain = _smooth_field(dz.shape, 2.0, rng)
            color[on_table] *= (1.0 + 0.04 * grain[on_table])[:, None]
        # The cloth: ray-march its height field from above its highest point down to the table.
        hf = HeightField.of(cloth, self.resolution)
        if nm.wrinkle_amplitude_m > 0:
            wr = _smooth_field(hf.height.shape, nm.wrinkle_scale_m / hf.resolution, rng)
            hf.height = np.where(hf.top >= 0, hf.height + nm.wrinkle_amplitude_m
                                 * np.abs(wr).astype(np.float32), 0.0).astype(np.float32)
        cloth_mask = np.zeros(dz.shape, bool)
        hmax = float(hf.height.max())
        if hmax > 0:
            bx0, by0, bx1, by1 = hf.bounds
            # Only rays that pass over the cloth's box below hmax can hit it.
            t_top = np.where(down, (hmax - C[2]) / safe_dz, 0.0)
            p_top = C[None, None, :2] + t_top[..., None] * d[..., :2]
            lo, hi = np.minimum(p_top, hit), np.maximum(p_top, hit)
            cand = down & (hi[..., 0] >= bx0) & (lo[..., 0] <= bx1) & (hi[..., 1] >= by0) \
                & (lo[..., 1] <= by1)
            idx = np.flatnonzero(cand)
            dc = d.reshape(-1, 3)[idx]
            step = min(0.001, hmax / 4)
            levels = np.arange(hmax + step, 0.0, -step)
            found = np.full(len(idx), -1, np.int64)
            t_hit = np.zeros(len(idx))
            top_hit = np.full(len(idx), -1, np.int32)
            prev_gap = np.full(len(idx), np.nan)
            prev_t = np.zeros(len(idx))
            for z in levels:
                live = found < 0
                if not live.any():
                    break
                t = (z - C[2]) / dc[live, 2]
                x, y = C[0] + t * dc[live, 0], C[1] + t * dc[live, 1]
                h, top = hf.lookup(x, y)
                gap = z - h                       # ray above the cloth while positive
                li = np.flatnonzero(live)
                now = gap <= 0
                if now.any():
                    j = li[now]
                    g0, g1 = prev_gap[j], gap[now]
                    # Linear refinement between the last sample above and this one.
                    w = np.where(np.isfinite(g0) & (g0 > g1), g0 / (g0 - g1), 1.0)
                    t_hit[j] = prev_t[j] + w * (t[now] - prev_t[j])
                    top_hit[j] = top[now]
                    found[j] = 1
                prev_gap[li] = gap
                prev_t[li] = t
            ok = found > 0
            flat = idx[ok]
            depth.reshape(-1)[flat] = t_hit[ok]
            cloth_mask.reshape(-1)[flat] = True
            # Colour: the garment's outer face, its inside a little darker; shading from the
            # height field's slope (fold edges and wrinkles show).
            base = np.asarray(cloth.garment.color, float)
            face = np.array([1.0 if cloth.layers[i].face_up else 0.82 for i in top_hit[ok]])
            gy, gx = np.gradient(hf.height.astype(float), hf.resolution)
            px = C[0] + t_hit[ok] * dc[ok, 0]
            py = C[1] + t_hit[ok] * dc[ok, 1]
            ii = np.clip(np.round((py - hf.origin[1]) / hf.resolution).astype(int), 0,
                         hf.height.shape[0] - 1)
            jj = np.clip(np.round((px - hf.origin[0]) / hf.resolution).astype(int), 0,
                         hf.height.shape[1] - 1)
            nrm = np.stack([-gx[ii, jj], -gy[ii, jj], np.ones(len(ii))], -1)
            nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
            lamb = nrm @ np.array([0.3, -0.4, 0.866])
            shade = np.clip(0.35 + 0.65 * lamb / 0.866, 0.2, 1.1)
            color.reshape(-1, 3)[flat] = base[None, :] * (face * shade)[:, None]
        color *= light[..., None]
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


def write_recording(directory, cloths, camera=None, seed=0, metadata=None, overwrite=False,
                    frames_per_state=1, progress=None):
    """Render the cloth states and write a recording directory: frames, ``intrinsics.json``
    and ``simulation.json`` (``metadata``, the camera, and per frame its state).

    Each state is seen for ``frames_per_state`` consecutive frames (the cloth at rest, new
    sensor noise each frame), so that the key-frame detector of ``deductive-fold extract``
    finds settled states; with 1, frame i is state i (extract with ``--keyframes all``).

    Everything is written into a temporary directory beside ``directory`` and renamed into
    place at the end, so an interrupted run leaves no half recording. An existing non-empty
    ``directory`` is replaced only with ``overwrite``.
    """
    camera = camera or VirtualCamera()
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise DataError("output exists and is not a directory", directory)
    if directory.is_dir() and any(directory.iterdir()) and not overwrite:
        raise DataError("output directory exists and is not empty (choose another, or "
                        "overwrite it: --overwrite)", directory)
    directory.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{directory.name}.", suffix=".tmp",
                                dir=directory.parent))
    try:
        camera.intrinsics.save(tmp / "intrinsics.json")
        if int(frames_per_state) < 1:
            raise DataError(f"frames per state must be at least 1, got {frames_per_state}")
        n = int(frames_per_state)
        seeds = np.random.SeedSequence(seed).spawn(len(cloths))
        states, index = [], 0
        for i, cloth in enumerate(cloths):
            scene_seed, *frame_seeds = seeds[i].spawn(n + 1)
            scene = camera.render_scene(cloth, np.random.default_rng(scene_seed))
            first = index
            for fs in frame_seeds:
                frame = camera.sense(scene, np.random.default_rng(fs))
                write_rgbd_frame(tmp, index, frame.depth, frame.color,
                                 camera.intrinsics.depth_scale)
                index += 1
            states.append({"state": i, "frames": [first, index - 1],
                           "keyframe": first + (n - 1) // 2,
                           "cloth_pixels": int(scene.cloth_mask.sum()), **cloth.summary()})
            if progress is not None:
                progress(i)
        write_json(tmp / "simulation.json", {"camera": camera.to_dict(), "seed": seed,
                                             "frames_per_state": n, "states": states,
                                             **(metadata or {})},
                   "deductive-fold/simulated-recording", 1)
        if directory.exists():
            old = directory.with_name(f".{directory.name}.old")
            if old.exists():
                shutil.rmtree(old)
            os.replace(directory, old)
            os.replace(tmp, directory)
            shutil.rmtree(old)
        else:
            os.replace(tmp, directory)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return directory
