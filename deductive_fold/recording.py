"""The recording format shared by the virtual camera (writer) and perception (reader).

A recording is one demonstration video: a directory of frames in time order.

    RECORDING_DIR/
        intrinsics.json               pinhole camera (schema deductive-fold/camera-intrinsics)
        frame_000000_color.png        8-bit BGR/RGB colour (optional)
        frame_000000_depth.png        16-bit depth in millimetres (0 = no reading)
        frame_000001_depth.png ...
        frame_000002.pcd | .ply       or a point cloud per frame instead of RGB-D

Frame index = the integer in the file name; frames are read in index order. A frame
is either RGB-D (depth, with optional colour) or a point cloud, not both; RGB-D frames
need ``intrinsics.json``. ``deductive-fold extract RECORDING_DIR`` reads the directory as
one video (see ``deductive_fold.perception``).
"""

import re
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .artifacts import atomic_file, atomic_write_bytes, read_json, write_json
from .errors import DataError, SchemaError

INTRINSICS_SCHEMA = "deductive-fold/camera-intrinsics"
# Most frames a written recording may have: the virtual camera renders about 5 frames/s
# on 2 cores, so 2000 frames (a minute of Kinect video at 30 fps) take about 7 minutes.
MAX_RECORDING_FRAMES = 2000
MAX_IMAGE_SIDE = 16384   # widest or tallest frame (a Kinect v2 colour frame is 1920 wide)
_FRAME = re.compile(r"^frame_(\d+)(?:_(color|depth))?\.(png|pcd|ply)$")


@dataclass(frozen=True)
class Intrinsics:
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    depth_scale: float = 1000.0   # depth PNG units per metre (1000: millimetres)

    def validate(self, source=None):
        ok = (0 < self.width <= MAX_IMAGE_SIDE and 0 < self.height <= MAX_IMAGE_SIDE
              and self.fx > 0 and self.fy > 0
              and 0 <= self.cx <= self.width and 0 <= self.cy <= self.height
              and self.depth_scale > 0
              and all(np.isfinite([self.fx, self.fy, self.cx, self.cy, self.depth_scale])))
        if not ok:
            raise DataError(f"implausible camera intrinsics {asdict(self)} (need a size of 1 "
                            f"to {MAX_IMAGE_SIDE} pixels, positive focal lengths, principal "
                            "point inside the image)", source)
        return self

    @classmethod
    def kinect_v2_depth(cls):
        """Nominal Kinect v2 depth camera: 512 x 424, about 70 x 60 degrees."""
        return cls(512, 424, 365.0, 365.0, 256.0, 212.0)

    def save(self, path):
        return write_json(path, asdict(self), INTRINSICS_SCHEMA, 1)

    @classmethod
    def load(cls, path):
        doc = read_json(path, INTRINSICS_SCHEMA, (1,))
        try:
            size = [doc["width"], doc["height"]]
            if any(isinstance(v, bool) or float(v) != int(float(v)) for v in size):
                raise ValueError(f"image size {size} is not whole pixels")
            intr = cls(int(doc["width"]), int(doc["height"]), float(doc["fx"]), float(doc["fy"]),
                       float(doc["cx"]), float(doc["cy"]), float(doc.get("depth_scale", 1000.0)))
        except (KeyError, TypeError, ValueError) as exc:
            raise SchemaError(f"malformed intrinsics ({type(exc).__name__}: {exc})", path) from None
        return intr.validate(path)


def frame_paths(directory):
    """Map frame index -> dict of kind ('color', 'depth', 'cloud') -> path, in index order."""
    directory = Path(directory)
    if not directory.is_dir():
        raise DataError("not a recording directory", directory)
    frames = {}
    for p in directory.iterdir():
        m = _FRAME.match(p.name)
        if not m:
            continue
        kind = m.group(2) or "cloud"
        slot = frames.setdefault(int(m.group(1)), {})
        if kind in slot:  # e.g. frame_1_depth.png beside frame_000001_depth.png
            raise DataError(f"two {kind} files for frame {int(m.group(1))}: "
                            f"{slot[kind].name} and {p.name}", directory)
        slot[kind] = p
    if not frames:
        raise DataError("no frame_NNNNNN_{color,depth}.png or frame_NNNNNN.{pcd,ply} files",
                        directory)
    return dict(sorted(frames.items()))


def write_rgbd_frame(directory, index, depth_m, color=None, depth_scale=1000.0):
    """Write one RGB-D frame: depth in metres -> 16-bit PNG; colour as 8-bit PNG."""
    import cv2

    directory = Path(directory)
    depth = np.nan_to_num(np.asarray(depth_m, float), nan=0.0, posinf=0.0, neginf=0.0)
    d16 = np.clip(np.round(depth * depth_scale), 0, 65535).astype(np.uint16)
    ok, buf = cv2.imencode(".png", d16)
    if not ok:
        raise DataError("could not encode depth PNG", directory)
    atomic_write_bytes(directory / f"frame_{index:06d}_depth.png", buf.tobytes(), sweep=False)
    if color is not None:
        ok, buf = cv2.imencode(".png", np.asarray(color, np.uint8))
        if not ok:
            raise DataError("could not encode colour PNG", directory)
        atomic_write_bytes(directory / f"frame_{index:06d}_color.png", buf.tobytes(),
                           sweep=False)


def write_cloud_frame(directory, index, points, colors=None, binary=True):
    """Write one frame as a point cloud ``frame_NNNNNN.pcd`` (camera frame, metres).

    ``colors``: (N, 3) RGB in [0, 1], or None. Written through a temporary file and
    renamed, like the other writers.
    """
    import open3d as o3d

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    pts = np.asarray(points, float)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
        raise DataError(f"a cloud frame needs (N, 3) points, N > 0; got shape {pts.shape}",
                        directory)
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    if colors is not None:
        pc.colors = o3d.utility.Vector3dVector(np.clip(np.asarray(colors, float), 0, 1))
    target = directory / f"frame_{index:06d}.pcd"
    with atomic_file(target, ".pcd") as tmp:
        if not o3d.io.write_point_cloud(tmp, pc, write_ascii=not binary):
            raise DataError("could not write the point cloud", target)
    return target
