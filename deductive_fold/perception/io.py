"""Reading what the camera saw: point clouds (PCD/PLY) and RGB-D frames.

Both become an :class:`Observation`: points in the camera frame (metres), optional
colours, and for RGB-D frames the organised depth image, so that segmentation can work on
the pixel grid (connected components) instead of searching neighbours in 3-D.

Every failure names the file: a missing or unreadable file, an empty cloud, a cloud whose
points are all NaN, a depth image without a single reading, intrinsics that do not fit
the image.
"""

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..errors import DataError
from ..recording import Intrinsics
from .cloud_files import check_cloud_file

CLOUD_SUFFIXES = (".pcd", ".ply")


@dataclass
class Observation:
    """One observed state of the scene (a cloud, or an RGB-D frame)."""

    source: str
    points: np.ndarray = None          # (N, 3) camera frame, metres (clouds)
    colors: np.ndarray = None          # (N, 3) RGB in [0, 1] (clouds), or None
    depth: np.ndarray = None           # (H, W) metres, NaN where no reading (frames)
    color_image: np.ndarray = None     # (H, W, 3) uint8 as stored (BGR for OpenCV), or None
    intrinsics: Intrinsics = None      # frames only

    @property
    def organised(self):
        return self.depth is not None

    def __post_init__(self):
        if self.organised:
            self.depth = np.asarray(self.depth, dtype=np.float32)
            if self.depth.ndim != 2:
                raise DataError(f"depth must be a 2-D image, got shape {self.depth.shape}",
                                self.source)
            if self.intrinsics is None:
                raise DataError("an RGB-D frame needs camera intrinsics", self.source)
            self.intrinsics.validate(self.source)
            h, w = self.depth.shape
            if (self.intrinsics.width, self.intrinsics.height) != (w, h):
                raise DataError(f"depth image is {w}x{h} but the intrinsics are for "
                                f"{self.intrinsics.width}x{self.intrinsics.height}",
                                self.source)
            d = self.depth
            bad = ~np.isfinite(d) | (d <= 0)
            if bad.all():
                raise DataError("depth image has no valid reading (every pixel is 0 or NaN)",
                                self.source)
            if bad.any():
                self.depth = np.where(bad, np.float32(np.nan), d)
            if self.color_image is not None:
                c = np.asarray(self.color_image)
                if c.ndim != 3 or c.shape[:2] != (h, w) or c.shape[2] < 3:
                    raise DataError(f"colour image of shape {c.shape} does not match the "
                                    f"{w}x{h} depth image", self.source)
                self.color_image = np.ascontiguousarray(c[:, :, :3], dtype=np.uint8)
        else:
            if self.points is None:
                raise DataError("an observation needs points or a depth image", self.source)
            p = np.asarray(self.points, dtype=float)
            if p.ndim != 2 or p.shape[1] != 3:
                raise DataError(f"points must be (N, 3), got shape {p.shape}", self.source)
            if len(p) == 0:
                raise DataError("empty point cloud (no points)", self.source)
            finite = np.isfinite(p).all(axis=1)
            if not finite.any():
                raise DataError(f"all {len(p)} points of the cloud are NaN or infinite",
                                self.source)
            self.points = p if finite.all() else p[finite]
            if self.colors is not None:
                c = np.asarray(self.colors, dtype=float)
                if c.shape[0] != finite.shape[0]:
                    raise DataError("colours and points differ in number", self.source)
                self.colors = c if finite.all() else c[finite]


# --- point clouds -------------------------------------------------------------------------

def _quiet_open3d():
    import open3d as o3d
    # open3d prints its read warnings on stdout; our own errors say what went wrong
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    return o3d


def _check_readable(path):
    path = Path(path)
    if not path.exists():
        raise DataError("file not found", path)
    if path.is_dir():
        raise DataError("is a directory, not a file", path)
    try:
        with open(path, "rb") as fh:
            fh.read(1)
    except OSError as exc:
        raise DataError(f"cannot read: {exc.strerror or exc}", path) from None
    return path


def read_cloud(path) -> Observation:
    """A PCD or PLY point cloud (camera frame, metres) read with open3d."""
    path = _check_readable(path)
    if path.suffix.lower() not in CLOUD_SUFFIXES:
        raise DataError(f"not a point cloud file (expected {' or '.join(CLOUD_SUFFIXES)})",
                        path)
    try:
        check_cloud_file(path)         # open3d pads a short file with zeros; check first
    except OSError as exc:
        raise DataError(f"cannot read: {exc.strerror or exc}", path) from None
    o3d = _quiet_open3d()
    cloud = o3d.io.read_point_cloud(str(path), remove_nan_points=False,
                                    remove_infinite_points=False)
    points = np.asarray(cloud.points)
    if len(points) == 0:
        raise DataError("unreadable point cloud: open3d could not parse it as "
                        f"{path.suffix[1:].upper()}", path)
    colors = np.asarray(cloud.colors) if cloud.has_colors() else None
    return Observation(str(path), points=points, colors=colors)


# --- RGB-D frames -------------------------------------------------------------------------

def _read_png(path, flags):
    import cv2

    path = _check_readable(path)
    data = np.fromfile(path, dtype=np.uint8)
    img = cv2.imdecode(data, flags) if len(data) else None
    if img is None:
        raise DataError("unreadable image (OpenCV could not decode it)", path)
    return img


def find_intrinsics(frame_path):
    """``intrinsics.json`` next to a frame (the recording layout), or None."""
    p = Path(frame_path).parent / "intrinsics.json"
    return p if p.exists() else None


def color_path_for(depth_path):
    """``frame_N_color.png`` beside ``frame_N_depth.png``, if it exists."""
    p = Path(depth_path)
    if p.name.endswith("_depth.png"):
        c = p.with_name(p.name[: -len("_depth.png")] + "_color.png")
        if c.exists():
            return c
    return None


def read_rgbd_frame(depth_path, color_path=None, intrinsics=None) -> Observation:
    """A 16-bit depth PNG (``depth_scale`` units per metre), optional colour PNG, intrinsics.

    ``intrinsics`` may be an :class:`Intrinsics`, a path to its JSON, or None to use the
    ``intrinsics.json`` beside the depth image.
    """
    import cv2

    depth_path = Path(depth_path)
    if intrinsics is None:
        ipath = find_intrinsics(depth_path)
        if ipath is None:
            raise DataError("no camera intrinsics: put intrinsics.json beside the frame or "
                            "pass them explicitly", depth_path)
        intrinsics = ipath
    if not isinstance(intrinsics, Intrinsics):
        intrinsics = Intrinsics.load(intrinsics)
    raw = _read_png(depth_path, cv2.IMREAD_UNCHANGED)
    if raw.ndim != 2 or raw.dtype != np.uint16:
        raise DataError(f"depth PNG must be single-channel 16-bit, got {raw.dtype} with shape "
                        f"{raw.shape}", depth_path)
    depth = raw.astype(np.float32) * np.float32(1.0 / intrinsics.depth_scale)
    depth[raw == 0] = np.nan
    color = None
    if color_path is not None:
        color = _read_png(color_path, cv2.IMREAD_COLOR)
        if color.shape[:2] != raw.shape:
            raise DataError(f"colour image is {color.shape[1]}x{color.shape[0]} but the depth "
                            f"image is {raw.shape[1]}x{raw.shape[0]}", color_path)
    return Observation(str(depth_path), depth=depth, color_image=color, intrinsics=intrinsics)


def read_observation(path, intrinsics=None) -> Observation:
    """A cloud (``.pcd``/``.ply``) or an RGB-D frame (its depth ``.png``)."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix in CLOUD_SUFFIXES:
        return read_cloud(p)
    if suffix == ".png":
        if p.name.endswith("_color.png"):
            raise DataError("give the depth image of a frame (..._depth.png), not its colour "
                            "image", p)
        return read_rgbd_frame(p, color_path_for(p), intrinsics)
    _check_readable(p)
    raise DataError("unknown input type (expected a .pcd/.ply cloud, a depth .png or a "
                    "recording directory)", p)


@lru_cache(maxsize=8)
def pixel_rays(intrinsics: Intrinsics):
    """Per-pixel ray directions (x/z, y/z) of the pinhole camera, float32, cached."""
    u = (np.arange(intrinsics.width, dtype=np.float32) - np.float32(intrinsics.cx)) \
        / np.float32(intrinsics.fx)
    v = (np.arange(intrinsics.height, dtype=np.float32) - np.float32(intrinsics.cy)) \
        / np.float32(intrinsics.fy)
    rx = np.broadcast_to(u[None, :], (intrinsics.height, intrinsics.width))
    ry = np.broadcast_to(v[:, None], (intrinsics.height, intrinsics.width))
    return rx, ry


def backproject(depth, intrinsics, flat_index):
    """Camera-frame points of the pixels ``flat_index`` of a depth image (metres)."""
    rx, ry = pixel_rays(intrinsics)
    z = depth.reshape(-1)[flat_index].astype(float)
    return np.column_stack([rx.reshape(-1)[flat_index] * z, ry.reshape(-1)[flat_index] * z, z])


def depth_from_points(points, intrinsics):
    """Render camera-frame points to a depth image (nearest point per pixel); for tests
    and synthetic frames."""
    p = np.asarray(points, float)
    p = p[p[:, 2] > 0]
    u = np.round(p[:, 0] / p[:, 2] * intrinsics.fx + intrinsics.cx).astype(int)
    v = np.round(p[:, 1] / p[:, 2] * intrinsics.fy + intrinsics.cy).astype(int)
    ok = (u >= 0) & (u < intrinsics.width) & (v >= 0) & (v < intrinsics.height)
    u, v, z = u[ok], v[ok], p[ok, 2]
    depth = np.full((intrinsics.height, intrinsics.width), np.inf)
    np.minimum.at(depth, (v, u), z)
    depth[~np.isfinite(depth)] = np.nan
    return depth
