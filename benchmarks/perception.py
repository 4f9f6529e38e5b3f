"""Per-frame time of the perception pipeline, on one core.

    .venv/bin/python benchmarks/perception.py [--repeat 50]

Cases: the bundled real Kinect cloud (already segmented, 9034 points) and a full
512x424 synthetic depth frame built in code (table, floor, T-shaped cloth, 1 mm depth
noise, tilted Kinect v2 camera), as an organised RGB-D frame and as an unorganised cloud.
Reading files is timed apart from measuring. The last rows time open3d's RANSAC and
DBSCAN on all points, the direct approach the pipeline speeds up (RANSAC on a subsample
plus a least-squares refit; DBSCAN on voxel centres, or connected components on the
pixel grid for frames). Target: <= 33 ms a frame (camera rate); aim: <= 10 ms.
"""

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"          # one core, set before numpy / open3d / OpenCV load

import argparse  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from deductive_fold.datasets import bundled_path  # noqa: E402
from deductive_fold.perception import (  # noqa: E402
    ClothSegmenter,
    FluentExtractor,
    Observation,
    read_cloud,
    read_rgbd_frame,
)
from deductive_fold.perception.io import _quiet_open3d  # noqa: E402
from deductive_fold.perception.synthetic import SyntheticScene, t_shape  # noqa: E402
from deductive_fold.recording import Intrinsics, write_rgbd_frame  # noqa: E402
from deductive_fold.text import format_table  # noqa: E402


def timed(fn, repeat):
    for _ in range(3):
        fn()
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t) * 1e3)
    return np.array(out)


def pipeline_row(name, extractor, obs, repeat, n_points):
    steps = {k: [] for k in ("segment", "align", "mask", "fluents")}

    def run():
        st = extractor.measure(obs)
        for k in steps:
            steps[k].append(st.timings[k])

    t = timed(run, repeat)
    med = {k: float(np.median(v[3:])) for k, v in steps.items()}
    verdict = "aim" if np.median(t) <= 10 else "target" if np.median(t) <= 33 else "SLOW"
    return [name, n_points, float(np.median(t)), float(t.min()), float(np.percentile(t, 90)),
            med["segment"], med["align"], med["mask"], med["fluents"], verdict]


def plain_row(name, fn, repeat, n_points):
    t = timed(fn, repeat)
    return [name, n_points, float(np.median(t)), float(t.min()), float(np.percentile(t, 90)),
            "", "", "", "", ""]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=50)
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)
    o3d = _quiet_open3d()
    r = args.repeat

    kinect_path = bundled_path("kinect_cloth.pcd")
    kinect = read_cloud(kinect_path)
    intr = Intrinsics.kinect_v2_depth()
    scene = SyntheticScene(t_shape(0.80, 0.16, 0.36, 0.55), rotation=0.5, noise=0.001)
    depth, color, _ = scene.render(intr)
    frame = Observation("synthetic", depth=depth, color_image=color, intrinsics=intr)
    pts, rgb = scene.cloud(intr)
    frame_cloud = Observation("synthetic cloud", points=pts, colors=rgb)
    n_frame = int(np.isfinite(depth).sum())

    paper, full = FluentExtractor("paper"), FluentExtractor("all")
    grid = FluentExtractor("paper", ClothSegmenter(cluster="grid"))
    colour = FluentExtractor("paper", ClothSegmenter(colour=True))
    rows = [
        pipeline_row("kinect cloud, 12 paper fluents (DBSCAN)", paper, kinect, r,
                     len(kinect.points)),
        pipeline_row("kinect cloud, all 26 fluents (DBSCAN)", full, kinect, r,
                     len(kinect.points)),
        pipeline_row("kinect cloud, 12 fluents, voxel-grid clusters", grid, kinect, r,
                     len(kinect.points)),
        pipeline_row("512x424 depth frame, 12 paper fluents", paper, frame, r, n_frame),
        pipeline_row("512x424 depth frame, all 26 fluents", full, frame, r, n_frame),
        pipeline_row("512x424 depth frame, 12 fluents + colour", colour, frame, r, n_frame),
        pipeline_row("512x424 frame as unorganised cloud, 12 fluents", paper, frame_cloud,
                     max(5, r // 5), len(pts)),
    ]
    with tempfile.TemporaryDirectory() as tmp:
        intr.save(Path(tmp) / "intrinsics.json")
        write_rgbd_frame(tmp, 0, depth, color)
        dpath = Path(tmp) / "frame_000000_depth.png"
        cpath = Path(tmp) / "frame_000000_color.png"
        rows.append(plain_row("read: kinect_cloth.pcd (ASCII PCD)",
                              lambda: read_cloud(kinect_path), max(5, r // 5),
                              len(kinect.points)))
        rows.append(plain_row("read: 16-bit depth PNG + colour PNG",
                              lambda: read_rgbd_frame(dpath, cpath, intr), r, n_frame))
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(kinect.points))
    o3d.utility.random.seed(0)
    rows.append(plain_row("direct: open3d segment_plane, all kinect points",
                          lambda: pc.segment_plane(0.005, 3, 100), r, len(kinect.points)))
    rows.append(plain_row("direct: open3d cluster_dbscan, all kinect points",
                          lambda: pc.cluster_dbscan(0.02, 10), max(5, r // 5),
                          len(kinect.points)))
    big = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    rows.append(plain_row("direct: open3d segment_plane, all frame points",
                          lambda: big.segment_plane(0.005, 3, 100), max(3, r // 10), len(pts)))

    print(f"perception per-frame time, one core (OMP_NUM_THREADS=1), {r} repeats, "
          "milliseconds")
    print(format_table(["case", "points", "median", "min", "p90", "segment", "align", "mask",
                        "fluents", "meets"], rows, floatfmt="{:.2f}"))
    print("segment .. fluents: median ms of each step; meets: aim = median <= 10 ms, "
          "target = <= 33 ms (camera rate)")
    print(f"load average when done: {', '.join(f'{x:.2f}' for x in os.getloadavg())} on "
          f"{os.cpu_count()} cores (other work inflates median and p90; min is the "
          "uncontended cost)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
