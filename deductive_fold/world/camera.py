"""A virtual RGB-D camera over the table: pinhole intrinsics, a Kinect-like pose and a
seeded noise model. Frames are written in the recording format of ``recording.py``, so
``deductive-fold extract`` reads a simulated demonstration exactly like a real one.

Rendering is a vectorised numpy ray caster: each pixel's ray is intersected with the
table, the floor, and the cloth's height field (the stack of layers, rasterised with
OpenCV at millimetre resolution, plus a smooth random wrinkle field). Depth is the
camera-frame z in metres, as a Kinect reports it.
"""

from dataclasses import asdict, dataclass, field
import math
import os
from pathlib import Path
import shutil
import tempfile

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

    depth_sigma_m: float = 0.0015      # axial noise at 1 m; grows with depth squared (Kinect)
    dropout: float = 0.003             # share of pixels with no reading
    max_range_m: float = 4.5           # nothing is measured beyond
    wrinkle_amplitude_m: float = 0.004  # cloth loft: smooth bumps above the flat stack
    wrinkle_scale_m: float = 0.04      # their spatial size
    color_sigma: float = 3.0           # 8-bit colour noise
    light_gradient: float = 0.15       # brightness falls off across the table by this share

    @classmethod
    def none(cls):
        """A perfect sensor and perfectly flat cloth (for tests of geometry)."""
        return cls(0.0, 0.0, 4.5, 0.0, 0.04, 0.0, 0.0)


@dataclass(frozen=True)
class TableScene:
    """The table top (z = 0, centred at the origin) and the floor below it."""

    size: tuple = (1.6, 1.0)               # metres, x by y
    table_height: float = 0.75             # table top above the floor
    table_color: tuple = (176, 146, 112)   # RGB: light wood
    floor_color: tuple = (90, 90, 96)


@dataclass(frozen=True)
class RGBDFrame:
    depth: np.ndarray      # (H, W) metres, 0 = no reading
    color: np.ndarray      # (H, W, 3) uint8, BGR (OpenCV order, as written to PNG)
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
        nx, ny = int(math.ceil((x1 - x0) / resolution)) + 1, int(math.ceil((y1 - y0) / resolution)) + 1
        height = np.zeros((ny, nx), np.float32)
        top = np.full((ny, nx), -1, np.int32)
        shift = 4
        scale = (1 << shift) / resolution

        def ring(coords):
            c = np.asarray(coords)[:, :2]
            return np.round(np.column_stack([(c[:, 0] - x0) * scale,
                                             (c[:, 1] - y0) * scale])).astype(np.int32)

        mask = np.zeros((ny, nx), np.uint8)
        import shapely
        for i, layer in enumerate(cloth.layers):
            mask[:] = 0
            for poly in shapely.get_parts(layer.shape):
                cv2.fillPoly(mask, [ring(poly.exterior.coords)], 1, cv2.LINE_8, shift)
                holes = [ring(r.coords) for r in poly.interiors]
                if holes:
                    cv2.fillPoly(mask, holes, 0, cv2.LINE_8, shift)
            m = mask.astype(bool)
            height[m] += layer.thickness
            top[m] = i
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
        """Depth and colour of the table with ``cloth`` on it; noise drawn from ``seed``."""
        rng = np.random.default_rng(seed)
        k, nm, sc = self.intrinsics, self.noise, self.scene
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
        on_table = down & (np.abs(hit[..., 0]) <= sc.size[0] / 2) \
            & (np.abs(hit[..., 1]) <= sc.size[1] / 2)
        t_floor = np.where(down, (-sc.table_height - C[2]) / safe_dz, 0.0)
        on_floor = down & ~on_table
        depth[on_table] = t_table[on_table]
        depth[on_floor] = t_floor[on_floor]
        light = 1.0 - nm.light_gradient * np.clip((hit[..., 1] + sc.size[1] / 2) / sc.size[1],
                                                  0, 1)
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
        # Sensor noise.
        if nm.depth_sigma_m > 0:
            valid = depth > 0
            depth[valid] += rng.normal(0.0, 1.0, int(valid.sum())) * nm.depth_sigma_m \
                * depth[valid] ** 2
        depth[(depth > nm.max_range_m) | (depth < 0)] = 0.0
        if nm.dropout > 0:
            depth[rng.random(depth.shape) < nm.dropout] = 0.0
        if nm.color_sigma > 0:
            color += rng.normal(0.0, nm.color_sigma, color.shape)
        rgb = np.clip(np.round(color), 0, 255).astype(np.uint8)
        return RGBDFrame(depth.astype(np.float32), np.ascontiguousarray(rgb[..., ::-1]),
                         cloth_mask)

    def to_dict(self):
        return {"intrinsics": asdict(self.intrinsics), "pose": self.pose.to_dict(),
                "noise": asdict(self.noise), "scene": asdict(self.scene),
                "resolution": self.resolution}


def write_recording(directory, cloths, camera=None, seed=0, metadata=None, overwrite=False,
                    progress=None):
    """Render each cloth state as one frame (index = position in ``cloths``) and write a
    recording directory: frames, ``intrinsics.json`` and ``simulation.json`` (``metadata``).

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
        seeds = np.random.SeedSequence(seed).spawn(len(cloths))
        frames = []
        for i, cloth in enumerate(cloths):
            frame = camera.render(cloth, seed=np.random.default_rng(seeds[i]))
            write_rgbd_frame(tmp, i, frame.depth, frame.color, camera.intrinsics.depth_scale)
            frames.append({"index": i, "cloth_pixels": int(frame.cloth_mask.sum()),
                           **cloth.summary()})
            if progress is not None:
                progress(i)
        write_json(tmp / "simulation.json", {"camera": camera.to_dict(), "seed": seed,
                                             "frames": frames, **(metadata or {})},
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
